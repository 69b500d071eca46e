//! The command-line front end: argument definitions (clap derive, every flag documented
//! where it is declared) and one module per subcommand. Each subcommand returns an
//! [`Outcome`]: one JSON object for `--json`, a human text otherwise, and an exit code.
//! Errors go to stderr; bad input exits with [`EXIT_BAD_INPUT`].

use clap::{Parser, Subcommand};

pub use outcome::{exit_code, run_outcome, EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INCONCLUSIVE, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK};

pub mod calibrate;
pub mod compare;
pub mod develop;
pub mod expose;
pub mod exr_output;
pub mod fisheye_illuminance;
pub mod illuminance;
pub mod inspect;
pub mod merge;
pub mod merge_results;
mod outcome;
pub mod report;
pub mod run;
pub mod sweep;
pub mod synth;
pub mod synth_faults;
pub mod synth_frames;
pub mod synth_scene;
pub mod write_test_dng;

/// luxcheck — checks whether HDR captures are photometrically honest.
#[derive(Debug, Parser)]
#[command(name = "luxcheck", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Print exactly one JSON object on stdout instead of human text.
    #[arg(long, global = true)]
    pub json: bool,
    /// Suppress progress bars and informational messages on stderr.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Upper-hemisphere illuminance of an equirectangular HDRI.
    Illuminance(illuminance::Args),
    /// Scale an HDRI to absolute luminance from a measured illuminance (Lagarde 2016).
    Calibrate(calibrate::Args),
    /// ISO 12232:2019 exposure of a luminance with given camera settings.
    Expose(expose::Args),
    /// Exposure metadata and sensor layout of a raw or LDR frame.
    Inspect(inspect::Args),
    /// Develop a raw frame to a linear EXR (1.0 = white level).
    Develop(develop::Args),
    /// Write a synthetic capture (analytic sky, simulated raw frames, manifest).
    Synth(synth::Args),
    /// Stability and speed-vs-accuracy sweeps of the illuminance methods.
    Sweep(sweep::Args),
    /// Merge an exposure bracket into an HDR image.
    Merge(merge::Args),
    /// Vertical illuminance of an equidistant fisheye luminance image.
    FisheyeIlluminance(fisheye_illuminance::Args),
    /// Check capture manifests: calibrate, expose, compare, report.
    Run(run::Args),
    /// Regression gate: compare two run folders, fail when a metric moved.
    Compare(compare::Args),
    /// Join the outputs of sharded runs into one report.
    MergeResults(merge_results::Args),
    /// Rebuild a run folder's outputs from its journal (or summary.json), without re-running.
    Report(report::Args),
    /// Wrap 16-bit samples in a DNG (for cross-checks with other raw readers).
    #[command(hide = true)]
    WriteTestDng(write_test_dng::Args),
}

/// Settings shared by every subcommand.
#[derive(Debug, Clone, Copy)]
pub struct Global {
    /// `--json` was given.
    pub json: bool,
    /// `--quiet` was given.
    pub quiet: bool,
}

/// What a subcommand produced.
#[derive(Debug)]
pub struct Outcome {
    /// The machine-readable result (printed with `--json`).
    pub json: serde_json::Value,
    /// The human-readable result (printed otherwise).
    pub human: String,
    /// Process exit code.
    pub exit_code: u8,
}

impl Outcome {
    /// A successful outcome from a serialisable report and its human rendering.
    pub fn ok<T: serde::Serialize>(report: &T, human: String) -> anyhow::Result<Self> {
        Ok(Self {
            json: serde_json::to_value(report)?,
            human,
            exit_code: EXIT_OK,
        })
    }
}

/// Runs a parsed command line; prints its outcome and returns the exit code.
pub fn run(cli: Cli) -> u8 {
    let global = Global {
        json: cli.json,
        quiet: cli.quiet,
    };
    let result = match &cli.command {
        Command::Illuminance(a) => illuminance::run(a, global),
        Command::Calibrate(a) => calibrate::run(a, global),
        Command::Expose(a) => expose::run(a, global),
        Command::Inspect(a) => inspect::run(a, global),
        Command::Develop(a) => develop::run(a, global),
        Command::Synth(a) => synth::run(a, global),
        Command::Sweep(a) => sweep::run(a, global),
        Command::Merge(a) => merge::run(a, global),
        Command::FisheyeIlluminance(a) => fisheye_illuminance::run(a, global),
        Command::Run(a) => run::run(a, global),
        Command::Compare(a) => compare::run(a, global),
        Command::MergeResults(a) => merge_results::run(a, global),
        Command::Report(a) => report::run(a, global),
        Command::WriteTestDng(a) => write_test_dng::run(a, global),
    };
    match result {
        Ok(outcome) => {
            if global.json {
                println!("{}", outcome.json);
            } else if !outcome.human.is_empty() {
                println!("{}", outcome.human.trim_end());
            }
            outcome.exit_code
        }
        Err(err) => {
            eprintln!("error: {err:#}");
            EXIT_BAD_INPUT
        }
    }
}
