//! `luxcheck expose`: the ISO 12232:2019 digital-still-camera exposure of one luminance
//! with given camera settings (see [`crate::photometry::exposure`]), and the exposure
//! multiplier (pixel = L × m) of each renderer convention at the settings' EV100, or at
//! `--ev100 E` alone (see [`crate::explain::conventions::exposure_multipliers`]).

use serde::Serialize;

use super::{Global, Outcome};
use crate::explain::conventions::{exposure_multipliers, ExposureMultiplier};
use crate::photometry::exposure::{ev100_camera_settings, image_distance, CameraExposure, ExposureSummary, LensParameters};
use crate::util::parse::{parse_exposure_time, parse_finite, parse_non_negative, parse_off_axis_angle, parse_positive, parse_unit_factor};

/// Arguments of `luxcheck expose`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene luminance L, cd/m² (optional with --ev100).
    #[arg(long, value_name = "L", value_parser = parse_non_negative, allow_negative_numbers = true, required_unless_present = "ev100")]
    pub luminance: Option<f64>,
    /// Relative aperture (f-number) A.
    #[arg(long, value_name = "N", value_parser = parse_positive, allow_negative_numbers = true, required_unless_present = "ev100", conflicts_with = "ev100")]
    pub f_number: Option<f64>,
    /// Exposure time t, seconds: a decimal (`0.004`) or a fraction (`1/250`).
    #[arg(long, value_name = "T", value_parser = parse_exposure_time, allow_hyphen_values = true, required_unless_present = "ev100", conflicts_with = "ev100")]
    pub exposure_time: Option<f64>,
    /// Arithmetic ISO speed S (saturation-based).
    #[arg(long, value_name = "S", value_parser = parse_positive, allow_negative_numbers = true, required_unless_present = "ev100", conflicts_with = "ev100")]
    pub iso: Option<f64>,
    /// A renderer's EV100 instead of f-number, exposure time and ISO (N = 1, S = 100,
    /// t = 2^−(EV100 − EC) s).
    #[arg(long, value_name = "E", value_parser = parse_finite, allow_negative_numbers = true)]
    pub ev100: Option<f64>,
    /// Exposure compensation EC in stops, with --ev100 (EV100 − EC is applied; +1 = brighter).
    #[arg(long, value_name = "EC", default_value_t = 0.0, value_parser = parse_finite, allow_negative_numbers = true, requires = "ev100")]
    pub exposure_compensation: f64,
    /// Focal length F, millimetres.
    #[arg(long, value_name = "F", default_value_t = 50.0, value_parser = parse_positive, allow_negative_numbers = true)]
    pub focal_length_mm: f64,
    /// Focus distance u, metres (thin lens: i = 1 / (1/F − 1/u)). Default 5 m.
    #[arg(long, value_name = "U", value_parser = parse_positive, allow_negative_numbers = true, conflicts_with = "image_distance_m")]
    pub focus_distance_m: Option<f64>,
    /// Image distance i, metres, given directly instead of a focus distance.
    #[arg(long, value_name = "I", value_parser = parse_positive, allow_negative_numbers = true)]
    pub image_distance_m: Option<f64>,
    /// Flare (veiling glare) focal-plane exposure H_f, lx·s.
    #[arg(long, value_name = "H_f", default_value_t = 0.0, value_parser = parse_non_negative, allow_negative_numbers = true)]
    pub flare_lx_s: f64,
    /// Lens transmission factor T, in (0, 1].
    #[arg(long, value_name = "T", default_value_t = 0.9, value_parser = parse_unit_factor, allow_negative_numbers = true)]
    pub transmission: f64,
    /// Vignetting factor f_v, in (0, 1].
    #[arg(long, value_name = "F_V", default_value_t = 0.98, value_parser = parse_unit_factor, allow_negative_numbers = true)]
    pub vignetting: f64,
    /// Angle of the image point off the optical axis θ, degrees, in (−90, 90).
    #[arg(long, value_name = "THETA", default_value_t = 10.0, value_parser = parse_off_axis_angle, allow_negative_numbers = true)]
    pub off_axis_deg: f64,
}

/// What `luxcheck expose --json` prints: the exposure's numbers and every renderer
/// convention's exposure multiplier at its EV100 (pixel = L × multiplier).
#[derive(Debug, Serialize)]
pub struct ExposeReport {
    #[serde(flatten)]
    pub exposure: ExposureSummary,
    pub conventions: Vec<ExposureMultiplier>,
}

/// Builds the camera exposure the flags describe; errors name the flag.
pub fn camera_from_args(args: &Args) -> anyhow::Result<CameraExposure> {
    // --ev100 alone: the camera N = 1, S = 100, t = 2^−(EV100 − EC) s (as a render frame's).
    let (f_number, exposure_time, iso) = match args.ev100 {
        Some(ev) => ev100_camera_settings(ev - args.exposure_compensation),
        None => (
            args.f_number.ok_or_else(|| anyhow::anyhow!("--f-number is required (or --ev100)"))?,
            args.exposure_time.ok_or_else(|| anyhow::anyhow!("--exposure-time is required (or --ev100)"))?,
            args.iso.ok_or_else(|| anyhow::anyhow!("--iso is required (or --ev100)"))?,
        ),
    };
    let focal_length = args.focal_length_mm / 1000.0;
    let image_distance = match (args.image_distance_m, args.focus_distance_m) {
        (Some(i), _) => i,
        (None, focus) => {
            let u = focus.unwrap_or(5.0);
            image_distance(focal_length, u).map_err(|_| {
                anyhow::anyhow!(
                    "--focus-distance-m {u} is invalid: expected a distance greater than the focal length \
                     ({focal_length} m from --focal-length-mm {})",
                    args.focal_length_mm
                )
            })?
        }
    };
    let lens = LensParameters { transmission: args.transmission, vignetting: args.vignetting, off_axis_deg: args.off_axis_deg };
    let camera = CameraExposure { f_number, exposure_time, iso, focal_length, image_distance, flare: args.flare_lx_s, lens };
    camera.validate()?;
    Ok(camera)
}

/// Runs `luxcheck expose`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    let camera = camera_from_args(args)?;
    let l = args.luminance;
    let focus = args.image_distance_m.is_none().then(|| args.focus_distance_m.unwrap_or(5.0));
    let s = camera.summary(l, args.ev100, args.exposure_compensation, focus);
    let ev100 = s.ev100;
    let f_over_i_sq = (camera.focal_length / camera.image_distance).powi(2);
    let report = ExposeReport { conventions: exposure_multipliers(ev100, camera.q(), f_over_i_sq), exposure: s };
    let s = &report.exposure;
    let clip = if s.normalised_exposure.is_some_and(|v| v >= 1.0) { "  (clipped)" } else { "" };
    let opt = |v: Option<f64>| v.map_or("— (give --luminance)".to_string(), |v| v.to_string());
    let mut human = format!(
        "L = {} cd/m² at f/{}, {} s, ISO {} ({} mm, i = {} m)\n\
         lens factor q                {}\n\
         focal plane exposure H       {} lx·s\n\
         normalised exposure H·S/78   {}{clip}\n\
         saturation luminance         {} cd/m²\n\
         EV100                        {}\n\
         Lagarde 2014 scale           {}\n\
         average luminance (K = 12.5) {} cd/m²\n\
         average illuminance (C = 250) {} lx\n\
         convention: {}",
        opt(l),
        camera.f_number,
        camera.exposure_time,
        camera.iso,
        args.focal_length_mm,
        s.image_distance_m,
        s.q,
        opt(s.focal_plane_exposure_lx_s),
        opt(s.normalised_exposure),
        s.saturation_luminance_cd_m2,
        s.ev100,
        s.lagarde2014_scale,
        s.average_luminance_cd_m2,
        s.average_illuminance_lx,
        s.convention
    );
    human.push_str(&format!("\nexposure multipliers at EV100 {ev100} (pixel = L × m):"));
    for c in &report.conventions {
        let pixel = l.map(|l| format!("  pixel({l}) = {:.6}", l * c.multiplier)).unwrap_or_default();
        human.push_str(&format!("\n  {:<26} m = {:.6e}  1.0 at L = {:.6} cd/m²  {}{pixel}", c.name, c.multiplier, 1.0 / c.multiplier, c.formula));
    }
    Outcome::ok(&report, human)
}
