//! `luxcheck run`: check capture manifests and write a report folder ([`crate::run`]).

use std::path::PathBuf;

use super::{Global, Outcome};
use crate::compare::{CompareOptions, Tier};
use crate::photometry::IlluminanceMethod;
use crate::run::shard::{parse_shard, resolve_shard, ShardArg};
use crate::run::{RunParameters, RunRequest};

/// Arguments of `luxcheck run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Capture manifests (`*.toml`) or folders to search for them. Default: the bundled
    /// dataset in `datasets/`.
    pub inputs: Vec<PathBuf>,
    /// Output folder (default `reports/run-<UTC timestamp>`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Calibration method(s), one result row per frame and method: `exact`, `lagarde2016`,
    /// `pixel_centre`. Repeat or separate with commas.
    #[arg(long = "method", value_delimiter = ',', default_values_t = vec![IlluminanceMethod::Exact, IlluminanceMethod::Lagarde2016])]
    pub methods: Vec<IlluminanceMethod>,
    /// Worst accuracy tier that still passes: A (≤ 5 %), B (≤ 10 %) or C (≤ 25 %).
    #[arg(long, default_value = "B", value_parser = parse_tier)]
    pub require_tier: Tier,
    /// Run only shard I of N (`I/N`, 0 ≤ I < N): captures are assigned by a hash of their id,
    /// so shards are disjoint, complete and stable. Join shard outputs with `merge-results`.
    /// `auto` takes I and N from a Slurm array task (`SLURM_ARRAY_TASK_ID`/`_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX`, N from `--shard-count`).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<ShardArg>,
    /// Shard count for `--shard auto` in a Kubernetes indexed Job (default
    /// `$LUXCHECK_SHARD_COUNT`).
    #[arg(long)]
    pub shard_count: Option<usize>,
    /// Continue the run whose journal is in the output folder: captures already in it whose
    /// inputs are unchanged (manifest content hash, input files' size and mtime) are reused.
    #[arg(long)]
    pub resume: bool,
    /// Bootstrap resamples for the ratio's 95 % CI.
    #[arg(long, default_value_t = 1000)]
    pub bootstrap: usize,
    /// Seed of every random choice (bootstrap).
    #[arg(long, default_value_t = 0x1c5_c4ec)]
    pub seed: u64,
    /// Skip per-frame plots (faster; run-level plots and the report are still written).
    #[arg(long)]
    pub no_plots: bool,
    /// Skip the explanation stage (model selection and uncertainty budget).
    #[arg(long)]
    pub no_explain: bool,
    /// Monte Carlo samples of the uncertainty budget (seeded by `--seed`).
    #[arg(long, default_value_t = crate::results::parameters::DEFAULT_MC_SAMPLES)]
    pub mc_samples: usize,
    /// The lensfun database folder for camera crop factors and lens profiles (default
    /// `$LUXCHECK_LENSFUN_DB`, else lensfun's standard folders, e.g. Debian's
    /// /usr/share/lensfun/version_1).
    #[arg(long, value_name = "DIR")]
    pub lensfun_db: Option<PathBuf>,
    /// Memory the captures in flight may use together (e.g. `4G`; K, M, G, T are 1024-based).
    /// Default: the process's cgroup limit (Slurm `--mem`, containers) or `ulimit -v`, else
    /// 80 % of physical memory. A capture estimated to need more alone is an `error` row.
    #[arg(long, value_name = "SIZE", value_parser = crate::run::memory::parse_size)]
    pub max_memory: Option<u64>,
    /// Also write the JUnit XML to FILE (the run folder always has `junit.xml`).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
}

fn parse_tier(s: &str) -> Result<Tier, String> {
    Tier::from_name(s).ok_or_else(|| format!("`{s}` is not a tier: expected A, B or C"))
}

/// Runs `luxcheck run`.
pub fn run(args: &Args, global: Global) -> anyhow::Result<Outcome> {
    if let Some(dir) = &args.lensfun_db {
        // Read once by crate::lens::shared_database, before any worker thread starts.
        std::env::set_var(crate::lens::ENV_LENSFUN_DB, dir);
    }
    let shard = resolve_shard(args.shard, args.shard_count, &|k| std::env::var(k).ok())?;
    let inputs = if args.inputs.is_empty() { vec![crate::run::default_dataset()?] } else { args.inputs.clone() };
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from("reports").join(format!("run-{}", chrono::Utc::now().format("%Y%m%dT%H%M%SZ"))));
    let parameters = RunParameters {
        methods: args.methods.clone(),
        require_tier: args.require_tier,
        compare: CompareOptions { bootstrap_samples: args.bootstrap, seed: args.seed, ..Default::default() },
        explain: !args.no_explain,
        mc_samples: args.mc_samples,
        plots: !args.no_plots,
        lensfun_db: args.lensfun_db.clone(),
    };
    let request = RunRequest { inputs, output, parameters, shard, resume: args.resume, junit: args.junit.clone(), quiet: global.quiet, max_memory: args.max_memory };
    match crate::run::run(&request) {
        Ok(outcome) => super::outcome::of_run(&outcome),
        Err(e) => super::outcome::environment_fault(e, "writing the run's outputs", &request.output, &format!("luxcheck run --resume -o {}", request.output.display())),
    }
}
