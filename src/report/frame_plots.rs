//! The plots of one checked frame (predicted vs raw side by side, the log2 ratio map and its
//! histogram, the uncertainty budget's tornado chart and the residual map after the selected
//! model), written as the harness hands each frame over ([`PlotSink`]).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use ndarray::Array2;

use super::{plots, ReportError};
use crate::harness::{FrameImages, FrameSink};
use crate::photometry::IlluminanceMethod;
use crate::util::fault::EnvFault;

/// Writes each frame's plots into `out_dir/plots/` (when `enabled`). A plot that cannot be
/// written never costs the frame its numbers: [`FrameSink::frame`] returns the files that were
/// written and the failure is recorded in [`PlotSink::failures`], which the run reads (a full
/// or read-only disk there stops the run; see [`crate::util::fault`]).
#[derive(Debug, Clone)]
pub struct PlotSink {
    /// The run folder.
    pub out_dir: PathBuf,
    /// Whether to draw per-frame plots at all (`--no-plots` turns them off).
    pub enabled: bool,
    /// Plots that could not be written, in the order they failed.
    pub failures: Arc<Mutex<Vec<PlotFailure>>>,
}

/// A frame whose plots could not all be written.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotFailure {
    /// The capture.
    pub capture_id: String,
    /// The frame index.
    pub frame: usize,
    /// What failed (names the file).
    pub message: String,
    /// Set when the cause is the machine (disk full, read-only, …), not the plot.
    pub environment: Option<EnvFault>,
}

impl PlotSink {
    /// A sink writing into `out_dir/plots/` when `enabled`, with no failures yet.
    pub fn new(out_dir: PathBuf, enabled: bool) -> Self {
        Self { out_dir, enabled, failures: Arc::default() }
    }

    /// Removes and returns the failures recorded for `capture_id`.
    pub fn take_failures(&self, capture_id: &str) -> Vec<PlotFailure> {
        let mut all = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        let (mine, rest): (Vec<_>, Vec<_>) = all.drain(..).partition(|f| f.capture_id == capture_id);
        *all = rest;
        mine
    }

    fn record(&self, im: &FrameImages<'_>, e: ReportError) {
        let environment = match &e {
            ReportError::Io { path, source } => EnvFault::of(path, source, "writing a plot"),
            _ => None,
        };
        let f = PlotFailure { capture_id: im.capture_id.to_string(), frame: im.frame, message: e.to_string(), environment };
        self.failures.lock().unwrap_or_else(|e| e.into_inner()).push(f);
    }
}

impl FrameSink for PlotSink {
    fn wants_images(&self) -> bool {
        self.enabled
    }

    fn frame(&self, im: &FrameImages<'_>) -> Result<Vec<String>, String> {
        let mut files = Vec::new();
        let mut written = write_frame_plots(&self.out_dir, im.capture_id, im.frame, im.method, im.predicted, im.raw, im.valid, im.ratio_map, &mut files);
        if let (Ok(()), Some(explain)) = (&written, im.explanation) {
            written = write_explain_plots(&self.out_dir, im.capture_id, im.frame, im.method, explain, im.residual_map, &mut files);
        }
        if let Err(e) = written {
            self.record(im, e);
        }
        Ok(files.iter().map(|p| relative_to(p, &self.out_dir)).collect())
    }
}

#[allow(clippy::too_many_arguments)]
fn write_frame_plots(out_dir: &Path, capture_id: &str, frame: usize, method: IlluminanceMethod, pred: &Array2<f64>, raw: &Array2<f64>, valid: &Array2<bool>, ratio_map: &Array2<f64>, files: &mut Vec<PathBuf>) -> Result<(), ReportError> {
    let dir = out_dir.join("plots");
    std::fs::create_dir_all(&dir).map_err(|e| ReportError::Io { path: dir.clone(), source: e })?;
    let safe: String = capture_id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let stem = |what: &str| dir.join(format!("{safe}_f{frame}_{what}"));
    let (pred_d, raw_d, valid_d) = downsample_for_display(pred, raw, valid, PLOT_MAX_WIDTH);
    files.extend(plots::side_by_side(&stem("pred_vs_raw"), pred_d.view(), raw_d.view(), valid_d.view())?);
    let title = format!("{capture_id} frame {frame}: log2(pred/raw), {}", method.name());
    files.extend(plots::render(&plots::RatioHeatMap::new(ratio_map.view(), title.clone()), &stem("ratio_map"))?);
    files.extend(plots::render(&plots::Log2Histogram::new(ratio_map.view(), title), &stem("log2_hist"))?);
    Ok(())
}

/// Widest frame (pixels) the side-by-side plot shows; larger frames are box-averaged down.
const PLOT_MAX_WIDTH: usize = 750;

/// Box means of `pred` and `raw` over f × f blocks, f = ⌈width / max_width⌉ (f = 1 returns
/// copies), for display only; a block is valid when all its pixels are.
fn downsample_for_display(pred: &Array2<f64>, raw: &Array2<f64>, valid: &Array2<bool>, max_width: usize) -> (Array2<f64>, Array2<f64>, Array2<bool>) {
    let (h, w) = raw.dim();
    let f = w.div_ceil(max_width.max(1)).max(1);
    if f == 1 {
        return (pred.clone(), raw.clone(), valid.clone());
    }
    let (dh, dw) = (h / f, w / f);
    let mut out_p = Array2::zeros((dh, dw));
    let mut out_r = Array2::zeros((dh, dw));
    let mut out_v = Array2::from_elem((dh, dw), false);
    for y in 0..dh {
        for x in 0..dw {
            let (mut sp, mut sr, mut all) = (0.0, 0.0, true);
            for yy in y * f..(y + 1) * f {
                for xx in x * f..(x + 1) * f {
                    sp += pred[(yy, xx)];
                    sr += raw[(yy, xx)];
                    all &= valid[(yy, xx)];
                }
            }
            let n = (f * f) as f64;
            out_p[(y, x)] = sp / n;
            out_r[(y, x)] = sr / n;
            out_v[(y, x)] = all;
        }
    }
    (out_p, out_r, out_v)
}

/// The tornado chart of the uncertainty budget and the residual ratio map after the selected
/// model.
#[allow(clippy::too_many_arguments)]
fn write_explain_plots(out_dir: &Path, capture_id: &str, frame: usize, method: IlluminanceMethod, explain: &crate::explain::Explanation, residual: Option<&Array2<f64>>, files: &mut Vec<PathBuf>) -> Result<(), ReportError> {
    let dir = out_dir.join("plots");
    let safe: String = capture_id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let stem = |what: &str| dir.join(format!("{safe}_f{frame}_{what}"));
    if let Some(budget) = &explain.budget {
        let title = format!("{capture_id} frame {frame}: uncertainty budget of pred/raw, {}", method.name());
        files.extend(plots::render(&plots::Tornado::new(budget, title), &stem("budget_tornado"))?);
    }
    if let (Some(res), Some(model)) = (residual, &explain.model) {
        let title = format!("{capture_id} frame {frame}: log2 residual after {model}, {}", method.name());
        files.extend(plots::render(&plots::RatioHeatMap::new(res.view(), title), &stem("residual_map"))?);
    }
    Ok(())
}

fn relative_to(p: &Path, base: &Path) -> String {
    p.strip_prefix(base).unwrap_or(p).to_string_lossy().replace('\\', "/")
}
