//! colour-hdri-compatible merge: `colour_hdri.generation.image_stack_to_HDRI` (0.2.6),
//! after Banterle et al. 2011, value for value. For frame `i` of `n` (darkest first) and
//! each channel value `x` (decoded by the stack's decoding curve, if any):
//!
//! ```text
//! d = clip(x, ε, 1)                      ε = 2.220446049250313e-16 (float64 eps)
//! w = clip(weighting(d), ε, 1)           Debevec 1997 normalised by its max over the frame
//! w = 1 where d ≥ 0.5 for i = 0          (darkest frame covers the highlights)
//! w = 1 where d ≤ 0.5 for i = n − 1      (brightest frame covers the shadows)
//! d = crf(d)                             only for camera response functions
//! HDR = Σ w · d / L_i / Σ w              L_i = 1 / average_luminance(N, t, S)
//! ```

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use super::{code_count, saturation_threshold, Frame, MergeError, MergeOptions, ModeOutput, Response};
use crate::raw::ldr::StoredPixels;

/// Float64 machine epsilon, colour's `EPSILON`.
pub const EPSILON: f64 = f64::EPSILON;

/// Rows per parallel work item.
const ROW_BLOCK: usize = 2;

/// Weight and contribution `w · d / L` of one channel value, per colour-hdri.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contribution {
    /// Weight `w`.
    pub weight: f64,
    /// `w · d / L`.
    pub weighted_value: f64,
}

/// The colour-hdri per-value rule for one channel value of frame `index` of `count`.
/// `normaliser` is the frame's Debevec normaliser (see [`super::Weighting::normaliser`]),
/// `l` = `1 / average_luminance`.
#[allow(clippy::too_many_arguments)]
pub fn contribution(
    encoded: f64,
    channel: usize,
    index: usize,
    count: usize,
    opts: &MergeOptions,
    normaliser: f64,
    l: f64,
) -> Contribution {
    let decoded = if opts.response.is_decoding_curve() { opts.response.apply(channel, encoded) } else { encoded };
    let d = decoded.clamp(EPSILON, 1.0);
    let mut w = opts.weighting.weight(d, normaliser).clamp(EPSILON, 1.0);
    if index == 0 && d >= 0.5 {
        w = 1.0;
    }
    if index == count - 1 && d <= 0.5 {
        w = 1.0;
    }
    let value = if opts.response.is_decoding_curve() { d } else { opts.response.apply(channel, d) };
    Contribution { weight: w, weighted_value: w * value / l }
}

/// Clipped, decoded value whose raw weight enters the Debevec normaliser.
fn clipped_decoded(encoded: f64, channel: usize, response: &Response) -> f64 {
    let decoded = if response.is_decoding_curve() { response.apply(channel, encoded) } else { encoded };
    decoded.clamp(EPSILON, 1.0)
}

/// Which integer codes occur in the frame, per channel (for normalisers without a float pass).
fn codes_present(pixels: &StoredPixels, codes: usize) -> Vec<[bool; 3]> {
    fn mark<T: Copy + Into<u32> + Sync>(v: &[T], codes: usize) -> Vec<[bool; 3]> {
        const CHUNK: usize = 3 * 65536;
        v.par_chunks(CHUNK)
            .map(|chunk| {
                let mut acc = vec![[false; 3]; codes];
                for px in chunk.chunks_exact(3) {
                    for c in 0..3 {
                        acc[px[c].into() as usize][c] = true;
                    }
                }
                acc
            })
            .reduce(
                || vec![[false; 3]; codes],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        for c in 0..3 {
                            x[c] |= y[c];
                        }
                    }
                    a
                },
            )
    }
    match pixels {
        StoredPixels::U8(v) => mark(v, codes),
        StoredPixels::U16(v) => mark(v, codes),
        StoredPixels::F32(_) => vec![],
    }
}

/// The Debevec normaliser of a frame: max raw weight over all its clipped, decoded values.
pub(crate) fn frame_normaliser(pixels: &StoredPixels, opts: &MergeOptions, present: Option<&[[bool; 3]]>) -> f64 {
    if opts.weighting != super::Weighting::Debevec1997 {
        return 1.0;
    }
    match code_count(pixels) {
        Some(codes) => {
            let present = present.expect("codes present of an integer frame");
            let max = (codes - 1) as f64;
            let mut values = Vec::new();
            for (code, p) in present.iter().enumerate() {
                for (c, &is) in p.iter().enumerate() {
                    if is {
                        values.push(clipped_decoded(code as f64 / max, c, &opts.response));
                    }
                }
            }
            opts.weighting.normaliser(values)
        }
        None => {
            let StoredPixels::F32(v) = pixels else { unreachable!() };
            v.par_chunks(3 * 4096)
                .map(|chunk| {
                    opts.weighting.normaliser(chunk.iter().enumerate().map(|(i, &x)| clipped_decoded(x as f64, i % 3, &opts.response)))
                })
                .reduce(|| f64::NEG_INFINITY, f64::max)
        }
    }
}

/// Per-frame evaluator: a lookup table over integer codes, or the rule itself for floats.
pub(crate) enum FrameEval<'a> {
    Table(Vec<[Contribution; 3]>),
    Direct { index: usize, count: usize, opts: &'a MergeOptions, normaliser: f64, l: f64 },
}

impl FrameEval<'_> {
    #[inline]
    pub(crate) fn eval(&self, pixels: &StoredPixels, i: usize) -> Contribution {
        match (self, pixels) {
            (FrameEval::Table(t), StoredPixels::U8(v)) => t[v[i] as usize][i % 3],
            (FrameEval::Table(t), StoredPixels::U16(v)) => t[v[i] as usize][i % 3],
            (FrameEval::Direct { index, count, opts, normaliser, l }, p) => {
                contribution(p.value(i), i % 3, *index, *count, opts, *normaliser, *l)
            }
            _ => unreachable!("lookup tables are built for integer frames only"),
        }
    }
}

/// colour-hdri only takes camera responses as tables sampled on `linspace(0, 1, n)` and
/// interpolated linearly; a polynomial (hdrgen) response is sampled that way for compat mode,
/// with one level per code of the frames (256 for 8-bit), or 4096 levels for float frames.
fn as_colour_hdri_table(response: &Response, frames: &[&Frame]) -> Response {
    match response {
        Response::Hdrgen(r) => {
            let n = code_count(&frames[0].stored.pixels).unwrap_or(4096);
            let values = super::weighting::linspace01(n).iter().map(|&z| [0, 1, 2].map(|c| r.evaluate(c, z))).collect();
            Response::Table(super::ResponseTable { values })
        }
        other => other.clone(),
    }
}

/// Merges frames sorted darkest first, as colour-hdri does.
pub(crate) fn merge(frames: &[&Frame], opts: &MergeOptions) -> Result<ModeOutput, MergeError> {
    let table_opts = MergeOptions { response: as_colour_hdri_table(&opts.response, frames), ..opts.clone() };
    let opts = &table_opts;
    let (w, h) = (frames[0].stored.width, frames[0].stored.height);
    let count = frames.len();
    let mut warnings = Vec::new();
    let mut evals = Vec::with_capacity(count);
    for (index, f) in frames.iter().enumerate() {
        let present = code_count(&f.stored.pixels).map(|codes| codes_present(&f.stored.pixels, codes));
        let normaliser = frame_normaliser(&f.stored.pixels, opts, present.as_deref());
        if !(normaliser > 0.0) {
            return Err(MergeError::NoUsablePixels { path: f.stored.path.clone() });
        }
        let l = 1.0 / f.exposure.average_luminance();
        let eval = match code_count(&f.stored.pixels) {
            Some(codes) => {
                let max = (codes - 1) as f64;
                FrameEval::Table(
                    (0..codes)
                        .map(|code| [0, 1, 2].map(|c| contribution(code as f64 / max, c, index, count, opts, normaliser, l)))
                        .collect(),
                )
            }
            None => FrameEval::Direct { index, count, opts, normaliser, l },
        };
        evals.push(eval);
        if has_non_positive(&f.stored.pixels, &opts.response, present.as_deref()) {
            warnings.push(format!(
                "{}: some channel values are ≤ 0 after decoding; they were clipped to ε as colour-hdri does",
                f.stored.path.display()
            ));
        }
    }
    let thresholds: Vec<f64> = frames.iter().map(|f| saturation_threshold(&f.stored.pixels, opts.white_level)).collect();

    let mut out = vec![0f32; w * h * 3];
    let mut clipped = vec![false; w * h];
    out.par_chunks_mut(ROW_BLOCK * w * 3)
        .zip(clipped.par_chunks_mut(ROW_BLOCK * w))
        .enumerate()
        .for_each(|(block, (rows, clip_rows))| {
            let start = block * ROW_BLOCK * w * 3;
            let len = rows.len();
            // Frame-outer accumulation (cache friendly); each sample still sums its frames in
            // stack order, so the result is the same as colour-hdri's frame-by-frame loop.
            let mut num = vec![0.0f64; len];
            let mut den = vec![0.0f64; len];
            let mut sat_frames = vec![0u32; clip_rows.len()];
            for ((f, e), &t) in frames.iter().zip(&evals).zip(&thresholds) {
                accumulate(e, &f.stored.pixels, start, &mut num, &mut den);
                count_saturated(&f.stored.pixels, start, len, t, &mut sat_frames);
                if let Some(mask) = &f.stored.saturated {
                    // A pixel the raw mask calls saturated counts once even if its values are below 1.
                    let px0 = start / 3;
                    for (k, c) in sat_frames.iter_mut().enumerate() {
                        if mask[px0 + k] && !pixel_at_threshold(&f.stored.pixels, start + 3 * k, t) {
                            *c += 1;
                        }
                    }
                }
            }
            for ((v, n), d) in rows.iter_mut().zip(&num).zip(&den) {
                *v = (n / d) as f32;
            }
            for (cl, &c) in clip_rows.iter_mut().zip(&sat_frames) {
                *cl = c as usize == frames.len();
            }
        });
    Ok(ModeOutput {
        pixels: Array3::from_shape_vec((h, w, 3), out).expect("shape"),
        clipped_map: Array2::from_shape_vec((h, w), clipped).expect("shape"),
        ghost_rejections: Array2::zeros((h, w)),
        warnings,
    })
}

fn pixel_at_threshold(pixels: &StoredPixels, i: usize, threshold: f64) -> bool {
    (0..3).any(|c| pixels.value(i + c) >= threshold)
}

/// Adds 1 to `counts[k]` for each pixel `k` (from sample `start`) with any channel saturated.
fn count_saturated(pixels: &StoredPixels, start: usize, len: usize, threshold: f64, counts: &mut [u32]) {
    match pixels {
        StoredPixels::U8(v) => {
            for (px, c) in v[start..start + len].chunks_exact(3).zip(counts.iter_mut()) {
                *c += px.contains(&u8::MAX) as u32;
            }
        }
        StoredPixels::U16(v) => {
            for (px, c) in v[start..start + len].chunks_exact(3).zip(counts.iter_mut()) {
                *c += px.contains(&u16::MAX) as u32;
            }
        }
        StoredPixels::F32(v) => {
            for (px, c) in v[start..start + len].chunks_exact(3).zip(counts.iter_mut()) {
                *c += px.iter().any(|&x| x as f64 >= threshold) as u32;
            }
        }
    }
}

/// Adds one frame's weights and weighted values for samples `start ..` to the accumulators.
fn accumulate(eval: &FrameEval<'_>, pixels: &StoredPixels, start: usize, num: &mut [f64], den: &mut [f64]) {
    let len = num.len();
    match (eval, pixels) {
        // `start` is a multiple of 3 (whole pixels), so chunks of 3 are R, G, B.
        (FrameEval::Table(t), StoredPixels::U8(v)) => {
            for ((px, n), d) in v[start..start + len].chunks_exact(3).zip(num.chunks_exact_mut(3)).zip(den.chunks_exact_mut(3)) {
                for c in 0..3 {
                    let e = t[px[c] as usize][c];
                    n[c] += e.weighted_value;
                    d[c] += e.weight;
                }
            }
        }
        (FrameEval::Table(t), StoredPixels::U16(v)) => {
            for ((px, n), d) in v[start..start + len].chunks_exact(3).zip(num.chunks_exact_mut(3)).zip(den.chunks_exact_mut(3)) {
                for c in 0..3 {
                    let e = t[px[c] as usize][c];
                    n[c] += e.weighted_value;
                    d[c] += e.weight;
                }
            }
        }
        _ => {
            for k in 0..len {
                let c = eval.eval(pixels, start + k);
                num[k] += c.weighted_value;
                den[k] += c.weight;
            }
        }
    }
}

fn has_non_positive(pixels: &StoredPixels, response: &Response, present: Option<&[[bool; 3]]>) -> bool {
    let decode = |x: f64, c: usize| if response.is_decoding_curve() { response.apply(c, x) } else { x };
    match code_count(pixels) {
        // Integer frames: decode each code that occurs once, not every sample.
        Some(codes) => {
            let max = (codes - 1) as f64;
            present
                .expect("codes present of an integer frame")
                .iter()
                .enumerate()
                .any(|(code, p)| (0..3).any(|c| p[c] && decode(code as f64 / max, c) <= 0.0))
        }
        None => {
            let StoredPixels::F32(v) = pixels else { unreachable!() };
            v.par_iter().enumerate().any(|(i, &x)| decode(x as f64, i % 3) <= 0.0)
        }
    }
}
