//! `luxcheck synth`'s frame flags: views, lens and exposure.

use anyhow::Context;

use crate::geometry::{Projection, View};
use crate::synth::{FrameSpec, SynthSpec};

/// The frames of `luxcheck synth` and their exposure.
#[derive(Debug, clap::Args)]
pub struct FrameArgs {
    /// A frame's view as YAW,PITCH,ROLL degrees; repeat for several frames
    /// (default: two rectilinear views and a zenith fisheye).
    #[arg(long = "view", value_name = "YAW,PITCH,ROLL", allow_hyphen_values = true)]
    pub views: Vec<String>,
    /// Lens projection of --view frames.
    #[arg(long, default_value = "rectilinear")]
    pub projection: Projection,
    /// Focal length of --view frames, mm.
    #[arg(long, default_value_t = 24.0)]
    pub focal_length_mm: f64,
    /// Sensor size of --view frames as W,H mm.
    #[arg(long, default_value = "36,24")]
    pub sensor_mm: String,
    /// Frame size of --view frames as W,H pixels.
    #[arg(long, default_value = "600,400")]
    pub frame_size: String,
    /// f-number of every frame.
    #[arg(long, default_value_t = 8.0)]
    pub f_number: f64,
    /// ISO speed of every frame.
    #[arg(long, default_value_t = 100.0)]
    pub iso: f64,
    /// Exposure time of every frame as seconds or 1/N (default: auto, 99th percentile at 60 %).
    #[arg(long)]
    pub exposure_time: Option<String>,
}

impl FrameArgs {
    /// Replaces the default frames by the `--view` ones (when given) and sets every frame's
    /// exposure.
    pub fn apply(&self, spec: &mut SynthSpec) -> anyhow::Result<()> {
        if !self.views.is_empty() {
            let [sw, sh] = parse_numbers::<2>("sensor-mm", &self.sensor_mm, "two numbers W,H")?;
            let [fw, fh] = parse_numbers::<2>("frame-size", &self.frame_size, "two numbers W,H")?;
            anyhow::ensure!(fw >= 1.0 && fh >= 1.0 && fw.fract() == 0.0 && fh.fract() == 0.0, "--frame-size `{}`: expected whole pixel counts W,H", self.frame_size);
            spec.frames = Vec::with_capacity(self.views.len());
            for text in &self.views {
                let [yaw, pitch, roll] = parse_numbers::<3>("view", text, "YAW,PITCH,ROLL in degrees")?;
                let mut frame = FrameSpec::rectilinear(View::new(yaw, pitch, roll), fw as usize, fh as usize);
                frame.camera.projection = self.projection;
                frame.camera.focal_length_mm = self.focal_length_mm;
                frame.camera.sensor_width_mm = sw;
                frame.camera.sensor_height_mm = sh;
                spec.frames.push(frame);
            }
        }
        let exposure_time = self.exposure_time.as_deref().map(parse_exposure_time).transpose()?;
        for f in &mut spec.frames {
            f.f_number = self.f_number;
            f.iso = self.iso;
            f.exposure_time = exposure_time;
        }
        Ok(())
    }
}

/// Parses `N` comma-separated numbers of flag `--name`, e.g. `--view 30,10,0`.
fn parse_numbers<const N: usize>(name: &str, text: &str, expected: &str) -> anyhow::Result<[f64; N]> {
    let values: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--{name} `{text}`: expected {expected}"))?;
    values.try_into().map_err(|_| anyhow::anyhow!("--{name} `{text}`: expected {expected}"))
}

/// Parses `0.004`, `1/250` or `2` into an exact rational (numerator, denominator) for the
/// DNG's EXIF ([`crate::util::parse::parse_exposure_time_fraction`] parses; integer fractions
/// stay exact, other times become microseconds).
fn parse_exposure_time(s: &str) -> anyhow::Result<(u32, u32)> {
    let f = crate::util::parse::parse_exposure_time_fraction(s).map_err(|e| anyhow::anyhow!("--exposure-time `{s}`: {e}"))?;
    let (n, d) = (f.numerator, f.denominator);
    let whole = |v: f64| v.fract() == 0.0 && v >= 1.0 && v <= f64::from(u32::MAX);
    if s.contains('/') && whole(n) && whole(d) {
        return Ok((n as u32, d as u32));
    }
    Ok((((n / d) * 1e6).round().max(1.0) as u32, 1_000_000))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_numbers_takes_exactly_n_values_and_names_the_flag_otherwise() {
        assert_eq!(parse_numbers::<3>("view", "30, -10,0", "YAW,PITCH,ROLL").unwrap(), [30.0, -10.0, 0.0]);
        let short = parse_numbers::<3>("view", "30,10", "YAW,PITCH,ROLL in degrees").unwrap_err().to_string();
        assert_eq!(short, "--view `30,10`: expected YAW,PITCH,ROLL in degrees");
        assert!(parse_numbers::<2>("frame-size", "600,x", "two numbers W,H").unwrap_err().to_string().starts_with("--frame-size `600,x`"));
    }

    #[test]
    fn exposure_time_keeps_integer_fractions_exact_and_writes_decimals_in_microseconds() {
        assert_eq!(parse_exposure_time("1/250").unwrap(), (1, 250));
        assert_eq!(parse_exposure_time("0.004").unwrap(), (4000, 1_000_000));
        assert_eq!(parse_exposure_time("2").unwrap(), (2_000_000, 1_000_000));
    }
}
