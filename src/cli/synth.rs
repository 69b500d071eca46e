//! `luxcheck synth`: write a synthetic capture folder (scene.exr, frames/*.dng, capture.toml,
//! truth.json) with exactly known illuminance and recorded faults.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;

use super::synth_faults::FaultArgs;
use super::synth_frames::FrameArgs;
use super::synth_scene::SceneArgs;
use super::{Global, Outcome};
use crate::synth::{write_capture, SceneSource, SynthSpec};

/// Arguments of `luxcheck synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Capture id (default: synthetic-<scene>).
    #[arg(long)]
    pub id: Option<String>,
    /// Panorama height in rows (width = 2 × height).
    #[arg(long, default_value_t = 1024)]
    pub height: usize,
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub frames: FrameArgs,
    #[command(flatten)]
    pub faults: FaultArgs,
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

/// Builds the spec from the arguments.
pub fn spec_from_args(args: &Args) -> anyhow::Result<SynthSpec> {
    let source = args.scene.source()?;
    let id = args.id.clone().unwrap_or_else(|| match &source {
        SceneSource::Analytic(s) => format!("synthetic-{}", s.name()),
        SceneSource::Hdri { .. } => "synthetic-hdri".into(),
    });
    let mut spec = SynthSpec::new(id, source);
    spec.panorama_height = args.height;
    args.frames.apply(&mut spec)?;
    args.faults.apply(&mut spec);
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
