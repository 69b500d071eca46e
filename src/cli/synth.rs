//! `luxcheck synth`: write a synthetic capture folder (scene.exr, frames/*.dng, capture.toml,
//! truth.json) with exactly known illuminance and recorded faults.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;

use super::{Global, Outcome};
use crate::geometry::{Projection, View};
use crate::synth::scenes::{CieSky, Scene, SunDisc, SUN_RADIUS_DEG};
use crate::synth::{write_capture, FrameSpec, NdFilter, SceneSource, SynthSpec};

/// Arguments of `luxcheck synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Analytic scene: uniform, gradient, sun, cie-overcast, cie-clear.
    #[arg(long, default_value = "sun", value_parser = ["uniform", "gradient", "sun", "cie-overcast", "cie-clear"])]
    pub scene: String,
    /// Use a real equirectangular panorama as the scene instead (calibrated to --lux).
    #[arg(long, conflicts_with = "scene")]
    pub hdri: Option<PathBuf>,
    /// True illuminance of --hdri, lx.
    #[arg(long, requires = "hdri")]
    pub lux: Option<f64>,
    /// Capture id (default: synthetic-<scene>).
    #[arg(long)]
    pub id: Option<String>,
    /// Sky luminance of the uniform and sun scenes, cd/m².
    #[arg(long, default_value_t = 4000.0)]
    pub luminance: f64,
    /// Gradient sky L = a + b cos θ: a, cd/m².
    #[arg(long, default_value_t = 3000.0)]
    pub gradient_a: f64,
    /// Gradient sky: b, cd/m².
    #[arg(long, default_value_t = 2000.0)]
    pub gradient_b: f64,
    /// Sun disc luminance, cd/m² (the real sun is ~1.6e9).
    #[arg(long, default_value_t = 1.6e9)]
    pub sun_luminance: f64,
    /// Sun disc angular radius, degrees.
    #[arg(long, default_value_t = SUN_RADIUS_DEG)]
    pub sun_radius_deg: f64,
    /// Sun zenith angle, degrees (also the CIE skies' sun).
    #[arg(long, default_value_t = 40.0)]
    pub sun_zenith_deg: f64,
    /// Sun azimuth = the yaw of a camera looking at it, degrees (default: in the first
    /// default frame's view, 20° above its centre).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub sun_azimuth_deg: f64,
    /// CIE skies: zenith luminance, cd/m².
    #[arg(long, default_value_t = 6000.0)]
    pub zenith_luminance: f64,
    /// CIE skies: ground luminance below the horizon, cd/m².
    #[arg(long, default_value_t = 1000.0)]
    pub ground_luminance: f64,
    /// Panorama height in rows (width = 2 × height).
    #[arg(long, default_value_t = 1024)]
    pub height: usize,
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
    /// Fault: global signal bias (e.g. 0.877193 = 1/1.14).
    #[arg(long, default_value_t = 1.0)]
    pub bias: f64,
    /// Fault: per-pixel cos⁴ off-axis vignetting.
    #[arg(long)]
    pub vignetting: bool,
    /// Fault: flare focal-plane exposure H_f, lx·s.
    #[arg(long, default_value_t = 0.0)]
    pub flare: f64,
    /// Fault: ND filter density, stops (stated in the manifest).
    #[arg(long, default_value_t = 0.0)]
    pub nd_stops: f64,
    /// Fault: ND radial flat-field error c (transmission × (1 + c r²)).
    #[arg(long, default_value_t = 0.0)]
    pub nd_flat_field: f64,
    /// Fault: true lens transmission (the manifest keeps the ISO default 0.9).
    #[arg(long)]
    pub transmission: Option<f64>,
    /// Fault: the sensor clips at this fraction of saturation.
    #[arg(long)]
    pub early_clip: Option<f64>,
    /// Noise-free frames.
    #[arg(long)]
    pub no_noise: bool,
    /// Clip the written HDRI at this absolute luminance, cd/m².
    #[arg(long)]
    pub hdri_clip: Option<f64>,
    /// Relative meter error (metered lux = truth × (1 + error)).
    #[arg(long, default_value_t = 0.0)]
    pub meter_error: f64,
    /// DIN 5032-7 meter class for the manifest: L, A, B or C.
    #[arg(long, value_parser = ["L", "A", "B", "C"])]
    pub meter_class: Option<String>,
    /// Simulated camera supersampling (n × n samples per pixel).
    #[arg(long, default_value_t = 4)]
    pub supersample: usize,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write f_number / exposure_time / iso into the manifest (they are always in the DNG).
    #[arg(long)]
    pub exposure_in_manifest: bool,
    /// Write scene.exr as half floats (lower --hdri-scale if values exceed 65504).
    #[arg(long)]
    pub exr_half: bool,
    /// The written HDRI is absolute luminance × this factor (relative units, like a real HDRI).
    #[arg(long, default_value_t = 1e-3)]
    pub hdri_scale: f64,
}

fn parse_pair(name: &str, s: &str) -> anyhow::Result<(f64, f64)> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--{name} `{s}`: expected two numbers W,H"))?;
    anyhow::ensure!(v.len() == 2, "--{name} `{s}`: expected two numbers W,H");
    Ok((v[0], v[1]))
}

fn parse_view(s: &str) -> anyhow::Result<View> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--view `{s}`: expected YAW,PITCH,ROLL in degrees"))?;
    anyhow::ensure!(v.len() == 3, "--view `{s}`: expected YAW,PITCH,ROLL in degrees");
    Ok(View::new(v[0], v[1], v[2]))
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

/// Builds the spec from the arguments.
pub fn spec_from_args(args: &Args) -> anyhow::Result<SynthSpec> {
    let source = if let Some(path) = &args.hdri {
        let lux = args.lux.context("--hdri needs --lux (its true illuminance in lx)")?;
        SceneSource::Hdri { path: path.clone(), lux }
    } else {
        let cie = |sky_type| {
            Scene::Cie(CieSky {
                sky_type,
                zenith_luminance: args.zenith_luminance,
                sun_zenith_deg: args.sun_zenith_deg,
                sun_azimuth_deg: args.sun_azimuth_deg,
                ground_luminance: args.ground_luminance,
            })
        };
        SceneSource::Analytic(match args.scene.as_str() {
            "uniform" => Scene::Uniform { luminance: args.luminance },
            "gradient" => Scene::Gradient {
                a: args.gradient_a,
                b: args.gradient_b,
            },
            "cie-overcast" => cie(CieSky::OVERCAST),
            "cie-clear" => cie(CieSky::CLEAR),
            _ => Scene::Sun {
                sky_luminance: args.luminance,
                sun: SunDisc {
                    radius_deg: args.sun_radius_deg,
                    luminance: args.sun_luminance,
                    zenith_deg: args.sun_zenith_deg,
                    azimuth_deg: args.sun_azimuth_deg,
                },
            },
        })
    };
    let id = args.id.clone().unwrap_or_else(|| match &source {
        SceneSource::Analytic(s) => format!("synthetic-{}", s.name()),
        SceneSource::Hdri { .. } => "synthetic-hdri".into(),
    });
    let mut spec = SynthSpec::new(id, source);
    spec.panorama_height = args.height;
    if !args.views.is_empty() {
        let (sw, sh) = parse_pair("sensor-mm", &args.sensor_mm)?;
        let (fw, fh) = parse_pair("frame-size", &args.frame_size)?;
        anyhow::ensure!(fw >= 1.0 && fh >= 1.0 && fw.fract() == 0.0 && fh.fract() == 0.0, "--frame-size `{}`: expected whole pixel counts W,H", args.frame_size);
        spec.frames = args
            .views
            .iter()
            .map(|v| {
                let mut f = FrameSpec::rectilinear(parse_view(v)?, fw as usize, fh as usize);
                f.camera.projection = args.projection;
                f.camera.focal_length_mm = args.focal_length_mm;
                f.camera.sensor_width_mm = sw;
                f.camera.sensor_height_mm = sh;
                Ok(f)
            })
            .collect::<anyhow::Result<_>>()?;
    }
    let exposure_time = args.exposure_time.as_deref().map(parse_exposure_time).transpose()?;
    for f in &mut spec.frames {
        f.f_number = args.f_number;
        f.iso = args.iso;
        f.exposure_time = exposure_time;
    }
    spec.faults.bias = args.bias;
    spec.faults.cos4_vignetting = args.vignetting;
    spec.faults.flare_lux_seconds = args.flare;
    if args.nd_stops != 0.0 || args.nd_flat_field != 0.0 {
        spec.faults.nd = Some(NdFilter {
            stops: args.nd_stops,
            flat_field_c: args.nd_flat_field,
        });
    }
    spec.faults.transmission = args.transmission;
    spec.faults.early_clip = args.early_clip;
    spec.faults.noise = !args.no_noise;
    spec.hdri_clip = args.hdri_clip;
    spec.meter_error = args.meter_error;
    spec.meter_class = args.meter_class.clone();
    spec.supersample = args.supersample.max(1);
    spec.seed = args.seed;
    spec.exposure_in_manifest = args.exposure_in_manifest;
    spec.exr_half = args.exr_half;
    spec.hdri_scale = args.hdri_scale;
    Ok(spec)
}

/// Runs `luxcheck synth`.
pub fn run(args: &Args, global: Global) -> anyhow::Result<Outcome> {
    let spec = spec_from_args(args)?;
    let quiet = global.quiet;
    let progress = |msg: &str| {
        if !quiet {
            eprintln!("synth: {msg}");
        }
    };
    let truth = write_capture(&spec, &args.output, &progress)
        .with_context(|| format!("writing the synthetic capture into {}", args.output.display()))?;
    let mut human = String::new();
    let _ = writeln!(human, "wrote {} ({} frames) into {}", truth.id, truth.frames.len(), args.output.display());
    let _ = writeln!(human, "exact E = {:.6} lx ({}, ± {:.1e}); metered lux = {:.6}", truth.exact_lux, truth.exact_lux_method, truth.exact_lux_error_bound, truth.metered_lux);
    for f in &truth.frames {
        let _ = writeln!(
            human,
            "  {}  f/{} {}/{} s ISO {}  expected clipped ratio {:.5}  saturated {:.2} %",
            f.raw,
            f.f_number,
            f.exposure_time_rational.0,
            f.exposure_time_rational.1,
            f.iso,
            f.expected_clipped_ratio,
            100.0 * f.saturated_fraction
        );
    }
    Outcome::ok(&truth, human)
}
