//! `luxcheck sweep`: stability and speed-vs-accuracy sweeps of the illuminance methods on
//! analytic scenes; writes CSV, PNG + SVG charts and `findings.md` into `-o DIR`.

use std::path::PathBuf;

use anyhow::Context;
use serde::Serialize;

use super::{Global, Outcome};
use crate::report::chart::{Chart, Legend, Scale, Series};
use crate::synth::sweep::{failures_by_method, speed_accuracy_sweep, stability_sweeps, write_findings, write_sweep_csv, SpeedRow, SweepConfig, SweepRow, FAIL_THRESHOLD};

/// Arguments of `luxcheck sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(short, long, default_value = "reports/sweeps")]
    pub output: PathBuf,
    /// A small, fast sweep (for tests and smoke runs).
    #[arg(long)]
    pub quick: bool,
    /// Timed repeats per speed-vs-accuracy point (median reported).
    #[arg(long)]
    pub repeats: Option<usize>,
    /// Skip the speed-vs-accuracy sweep (timings vary between machines).
    #[arg(long)]
    pub no_timing: bool,
}

#[derive(Debug, Serialize)]
struct Report {
    output: PathBuf,
    config: SweepConfig,
    stability_rows: usize,
    failures: usize,
    failures_by_method: std::collections::BTreeMap<String, usize>,
    speed_rows: usize,
    files: Vec<String>,
    seconds: f64,
}

/// Errors smaller than this are drawn at it on log axes (exact methods reach 0).
const DISPLAY_FLOOR: f64 = 1e-16;

fn abs_err(e: f64) -> f64 {
    if e.is_finite() { e.abs().max(DISPLAY_FLOOR) } else { e }
}

/// One series per method of the selected rows, x = the swept value, y = |relative error|.
fn error_chart(title: &str, x_label: &str, rows: &[&SweepRow], x_scale: Scale, legend: Legend) -> Chart {
    let mut methods: Vec<String> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method) {
            methods.push(r.method.clone());
        }
    }
    let mut chart = Chart::new(title, x_label, "|relative error| of E")
        .x_scale(x_scale)
        .y_scale(Scale::Log10)
        .threshold(FAIL_THRESHOLD, "1 % (fail)")
        .legend(legend);
    for m in methods {
        let pts = rows.iter().filter(|r| r.method == m).map(|r| (r.value, abs_err(r.relative_error))).collect();
        chart = chart.series(Series::line(m, pts));
    }
    chart
}

/// Runs `luxcheck sweep`.
pub fn run(args: &Args, global: Global) -> anyhow::Result<Outcome> {
    let start = std::time::Instant::now();
    let mut config = if args.quick { SweepConfig::quick() } else { SweepConfig::default() };
    if let Some(r) = args.repeats {
        anyhow::ensure!(r >= 1, "--repeats {r}: expected at least 1");
        config.repeats = r;
    }
    let quiet = global.quiet;
    let progress = |m: &str| {
        if !quiet {
            eprintln!("sweep: {m}");
        }
    };
    std::fs::create_dir_all(&args.output).with_context(|| format!("creating {}", args.output.display()))?;
    let rows = stability_sweeps(&config, &progress)?;
    let speed: Vec<SpeedRow> = if args.no_timing { Vec::new() } else { speed_accuracy_sweep(&config, &progress)? };

    progress("writing CSV, charts and findings");
    let out = &args.output;
    let mut files = write_sweep_csv(out, &rows, &speed)?;

    let pick = |sweep: &str, keep: &dyn Fn(&SweepRow) -> bool| -> Vec<&SweepRow> { rows.iter().filter(|r| r.sweep == sweep && keep(r)).collect() };
    let mut charts: Vec<(String, Chart)> = Vec::new();
    let mut scenes: Vec<String> = rows.iter().filter(|r| r.sweep == "size").map(|r| r.scene.clone()).collect();
    scenes.dedup();
    for scene in scenes {
        let chart = error_chart(&format!("{scene} sky: error vs panorama height"), "panorama height (rows)", &pick("size", &|r| r.scene == scene), Scale::Log10, Legend::LowerLeft);
        charts.push((format!("error_vs_height_{}", scene.replace('-', "_")), chart));
    }
    charts.push(("error_vs_sun_size".into(), error_chart("sun + sky, h = 1024: error vs sun radius", "sun angular radius (°)", &pick("sun_size", &|_| true), Scale::Log10, Legend::LowerRight)));
    for h in [1024usize, 1025] {
        let chart = error_chart(&format!("sun + sky, h = {h}: error vs sun elevation"), "sun elevation (°)", &pick("sun_elevation", &|r| r.height == h), Scale::Linear, Legend::LowerRight);
        charts.push((format!("error_vs_sun_elevation_h{h}"), chart));
    }
    charts.push(("error_vs_noise".into(), error_chart("gradient sky, h = 256: error vs pixel noise", "relative noise σ per pixel", &pick("noise", &|_| true), Scale::Linear, Legend::LowerRight)));
    charts.push(("error_vs_clipping".into(), error_chart("sun + sky, h = 512: error vs HDRI clipping", "clip plateau (cd/m²; unclipped not drawn)", &pick("clipping", &|_| true), Scale::Log10, Legend::LowerLeft)));
    if !speed.is_empty() {
        let mut chart = Chart::new("speed vs accuracy (sun + sky; points = heights)", "median time per evaluation (s)", "|relative error| of E")
            .x_scale(Scale::Log10)
            .y_scale(Scale::Log10)
            .threshold(FAIL_THRESHOLD, "1 % (fail)")
            .legend(Legend::UpperRight);
        let mut methods: Vec<String> = speed.iter().map(|r| r.method.clone()).collect();
        methods.sort();
        methods.dedup();
        for m in methods {
            let pts = speed.iter().filter(|r| r.method == m).map(|r| (r.median_seconds, abs_err(r.abs_relative_error))).collect();
            chart = chart.series(Series::line(m, pts));
        }
        charts.push(("speed_vs_accuracy".into(), chart));
    }
    for (stem, chart) in &charts {
        chart.write(&out.join(stem))?;
        files.push(format!("{stem}.png"));
        files.push(format!("{stem}.svg"));
    }
    files.push(write_findings(out, &rows, &speed)?);
    let report = Report {
        output: out.clone(),
        config,
        stability_rows: rows.len(),
        failures: rows.iter().filter(|r| r.fails).count(),
        failures_by_method: failures_by_method(&rows),
        speed_rows: speed.len(),
        files,
        seconds: start.elapsed().as_secs_f64(),
    };
    let mut human = format!(
        "wrote {} files into {} ({} stability rows, {} failures; {:.1} s)\n",
        report.files.len(),
        out.display(),
        report.stability_rows,
        report.failures,
        report.seconds
    );
    for (m, n) in &report.failures_by_method {
        human.push_str(&format!("  {m}: fails in {n} rows\n"));
    }
    Outcome::ok(&report, human)
}
