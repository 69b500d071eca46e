//! `luxcheck fisheye-illuminance FILE`: vertical illuminance of an equidistant fisheye
//! luminance image (evalglare `-V` style: ∫ L cos θ dω over the view).

use std::path::PathBuf;

use anyhow::Context;

use super::{Global, Outcome};
use crate::merge::fisheye::{equidistant_pixel_weights, evalglare_pixel_weights, radiance_half_step, RADIANCE_EFFICACY, RADIANCE_WEIGHTS};

/// Arguments of `luxcheck fisheye-illuminance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Fisheye image (Radiance .hdr or EXR), the image circle inscribed and centred.
    pub file: PathBuf,
    /// Full view angle of the circle in degrees (Radiance `-vta -vv/-vh`).
    #[arg(long, default_value_t = 180.0)]
    pub view_angle: f64,
    /// How RGB becomes luminance: `radiance` = 179·(0.265R + 0.670G + 0.065B) (evalglare),
    /// or `colourspace` = the file colourspace's own weights, values already in cd/m².
    #[arg(long, default_value = "radiance", value_parser = ["radiance", "colourspace"])]
    pub luminance: String,
    /// `exact`: ∫ cos θ dω over each pixel's true footprint (supersampled, clipped at the view
    /// edge); `evalglare`: evalglare's great-circle pixel solid angles × cos θ of the centre.
    #[arg(long, default_value = "exact", value_parser = ["exact", "evalglare"])]
    pub method: String,
    /// Radiance RGBE files: `radiance` decodes like Radiance/evalglare (`(m + 0.5)·2^(e−136)`),
    /// `plain` as stored (`m·2^(e−136)`, imageio/colour-science). Ignored for other formats.
    #[arg(long, default_value = "radiance", value_parser = ["radiance", "plain"])]
    pub rgbe_decoding: String,
    /// Sub-samples per pixel side for the pixel weights (edge pixels are partly outside the view).
    #[arg(long, default_value_t = 4)]
    pub supersample: usize,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    file: &'a PathBuf,
    projection: &'static str,
    method: String,
    rgbe_half_step: bool,
    width: usize,
    height: usize,
    view_angle_deg: f64,
    luminance: String,
    vertical_illuminance_lx: f64,
    supersample: usize,
}

/// Runs `luxcheck fisheye-illuminance`.
pub fn run(args: &Args, _global: Global) -> anyhow::Result<Outcome> {
    anyhow::ensure!(
        args.view_angle > 0.0 && args.view_angle <= 360.0,
        "--view-angle {}: expected degrees in (0, 360]",
        args.view_angle
    );
    anyhow::ensure!((1..=64).contains(&args.supersample), "--supersample {}: expected 1 … 64", args.supersample);
    let mut image = crate::image::read_image(&args.file)?;
    let is_rgbe = image.attributes.get(crate::image::FORMAT_ATTRIBUTE).is_some_and(|f| f == "Radiance RGBE");
    let half_step = is_rgbe && args.rgbe_decoding == "radiance";
    if half_step {
        for mut px in image.pixels.rows_mut() {
            let v = radiance_half_step([px[0], px[1], px[2]]);
            px.assign(&ndarray::arr1(&v));
        }
    }
    let (h, w) = (image.height(), image.width());
    anyhow::ensure!(w > 0 && h > 0, "{}: empty image", args.file.display());
    if w != h {
        eprintln!("note: {} is {w}×{h}; the fisheye circle is taken as inscribed in the shorter side, centred", args.file.display());
    }
    let (scale, weights, luminance) = if args.luminance == "radiance" {
        (RADIANCE_EFFICACY, RADIANCE_WEIGHTS, format!("radiance: {RADIANCE_EFFICACY}·(0.265R + 0.670G + 0.065B)"))
    } else {
        let wts = image.colourspace.luminance_weights();
        (1.0, wts, format!("{} weights {:?}", image.colourspace.name(), wts))
    };
    let px = &image.pixels;
    let pixel_weights = if args.method == "evalglare" {
        evalglare_pixel_weights(w, h, args.view_angle)
    } else {
        equidistant_pixel_weights(w, h, args.view_angle, args.supersample)
    };
    let e: f64 = pixel_weights
        .iter()
        .enumerate()
        .filter(|(_, &pw)| pw > 0.0)
        .map(|(i, &pw)| {
            let (y, x) = (i / w, i % w);
            pw * scale * (weights[0] * px[[y, x, 0]] as f64 + weights[1] * px[[y, x, 1]] as f64 + weights[2] * px[[y, x, 2]] as f64)
        })
        .sum();
    anyhow::ensure!(e.is_finite(), "{}: the illuminance is not finite", args.file.display());
    let report = Report {
        file: &args.file,
        projection: "equidistant",
        method: args.method.clone(),
        rgbe_half_step: half_step,
        width: w,
        height: h,
        view_angle_deg: args.view_angle,
        luminance,
        vertical_illuminance_lx: e,
        supersample: args.supersample,
    };
    let human = format!("{}: vertical illuminance {:.3} lx (equidistant fisheye {}°, {w}×{h})", args.file.display(), e, args.view_angle);
    Outcome::ok(&report, human).context("report")
}
