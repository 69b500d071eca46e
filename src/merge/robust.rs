//! Robust merge (beyond colour-hdri):
//!
//! 1. **Saturation from the white level**: a frame is unusable at a pixel when any channel is at
//!    the top code (integer frames) or at/above the white level (linear frames, 1.0 = white
//!    level from the raw development), instead of colour-hdri's `z ≥ 0.99` after a curve.
//!    Pixels black in all channels (code 0) are censored likewise.
//! 2. **Noise-optimal weights** (Granados et al. 2010, *Optimal HDR reconstruction with linear
//!    digital cameras*): frame `i` estimates `X_i = y_i · A_i` (`A_i = 12.5 N²/(t S)`) with
//!    variance `A_i² (g y + r² + Δy²/12)` — shot noise `g y`, read noise `r`, quantisation of the
//!    code step `Δy`; the estimate is the inverse-variance weighted mean, variances evaluated at
//!    the robust estimate's signal (not at each noisy sample, which would bias low).
//! 3. **Ghost rejection**: the robust start is the inverse-variance weighted median of the
//!    frames' channel-mean estimates; a frame farther than `k σ` from it (σ including a relative
//!    model error for response/EXIF inaccuracy) is dropped at that pixel for all channels, and
//!    the per-pixel count of dropped frames is returned.
//! 4. **Clipped everywhere**: pixels saturated even in the shortest exposure keep that frame's
//!    (clipped, lower-bound) value and are mapped and counted.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use super::{code_count, saturation_threshold, Frame, MergeError, MergeOptions, ModeOutput};
use crate::raw::ldr::StoredPixels;

const ROW_BLOCK: usize = 2;

/// Linear value, quantisation variance, saturated and black flags of one stored value.
#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    linear: f64,
    quantisation_variance: f64,
    saturated: bool,
    black: bool,
}

enum Eval {
    Table(Vec<[Sample; 3]>),
    Direct { threshold: f64 },
}

fn build_eval(f: &Frame, opts: &MergeOptions) -> Eval {
    match code_count(&f.stored.pixels) {
        Some(codes) => {
            let max = (codes - 1) as f64;
            let lin = |code: isize, c: usize| opts.response.apply(c, (code.clamp(0, codes as isize - 1)) as f64 / max);
            Eval::Table(
                (0..codes)
                    .map(|code| {
                        [0, 1, 2].map(|c| {
                            let k = code as isize;
                            let step = (lin(k + 1, c) - lin(k - 1, c)) / if k == 0 || k == codes as isize - 1 { 1.0 } else { 2.0 };
                            Sample {
                                linear: lin(k, c),
                                quantisation_variance: step * step / 12.0,
                                saturated: code == codes - 1,
                                black: code == 0,
                            }
                        })
                    })
                    .collect(),
            )
        }
        None => Eval::Direct { threshold: saturation_threshold(&f.stored.pixels, opts.white_level) },
    }
}

impl Eval {
    #[inline]
    fn sample(&self, pixels: &StoredPixels, i: usize, opts: &MergeOptions) -> Sample {
        match (self, pixels) {
            (Eval::Table(t), StoredPixels::U8(v)) => t[v[i] as usize][i % 3],
            (Eval::Table(t), StoredPixels::U16(v)) => t[v[i] as usize][i % 3],
            (Eval::Direct { threshold }, p) => {
                let x = p.value(i);
                let y = opts.response.apply(i % 3, x);
                Sample { linear: y, quantisation_variance: 0.0, saturated: x >= *threshold, black: y <= 0.0 }
            }
            _ => unreachable!("lookup tables are built for integer frames only"),
        }
    }
}

/// Per-frame data at one pixel.
#[derive(Clone, Copy, Default)]
struct FramePixel {
    rgb: [f64; 3],
    /// Channel-mean estimate of the scene value.
    estimate: f64,
    quantisation_variance: f64,
    saturated: bool,
    black: bool,
}

/// Fills `out[k * stride + offset]` for the pixels `px0 ..` of one frame.
#[allow(clippy::too_many_arguments)]
fn gather(eval: &Eval, pixels: &StoredPixels, px0: usize, gain: f64, opts: &MergeOptions, out: &mut [FramePixel], stride: usize, offset: usize) {
    let npx = out.len() / stride;
    let build = |s: [Sample; 3]| {
        let rgb = [s[0].linear * gain, s[1].linear * gain, s[2].linear * gain];
        FramePixel {
            rgb,
            estimate: (rgb[0] + rgb[1] + rgb[2]) / 3.0,
            quantisation_variance: (s[0].quantisation_variance + s[1].quantisation_variance + s[2].quantisation_variance) / 3.0,
            saturated: s[0].saturated || s[1].saturated || s[2].saturated,
            black: s[0].black && s[1].black && s[2].black,
        }
    };
    match (eval, pixels) {
        (Eval::Table(t), StoredPixels::U8(v)) => {
            for k in 0..npx {
                let i = 3 * (px0 + k);
                out[k * stride + offset] = build([t[v[i] as usize][0], t[v[i + 1] as usize][1], t[v[i + 2] as usize][2]]);
            }
        }
        (Eval::Table(t), StoredPixels::U16(v)) => {
            for k in 0..npx {
                let i = 3 * (px0 + k);
                out[k * stride + offset] = build([t[v[i] as usize][0], t[v[i + 1] as usize][1], t[v[i + 2] as usize][2]]);
            }
        }
        _ => {
            for k in 0..npx {
                let i = 3 * (px0 + k);
                out[k * stride + offset] = build([0, 1, 2].map(|c| eval.sample(pixels, i + c, opts)));
            }
        }
    }
}

/// Variance of frame `i`'s channel-mean estimate at scene signal `m`.
#[inline]
fn variance(m: f64, a: f64, q: f64, opts: &MergeOptions) -> f64 {
    let y = (m / a).max(0.0);
    let var_y = opts.noise.shot_gain * y + opts.noise.read_noise * opts.noise.read_noise + q;
    a * a * var_y / 3.0
}

/// Pixels processed per inner chunk: the per-frame gather buffer (`CHUNK × frames × 48 B`,
/// 86 KiB for 7 frames) stays in L2 between the gather and the per-pixel pass.
const CHUNK: usize = 256;

/// Key that orders like `f64::total_cmp` (the same bit trick as the standard library): equal
/// keys mean identical bits, so any sort of the keys yields the same median value.
#[inline]
fn total_order_key(v: f64) -> i64 {
    let bits = v.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

/// Lower median (index `(c - 1) / 2` of the sorted values) of `values`, ordered by
/// `f64::total_cmp`: what [`weighted_median`](crate::numeric::weighted_median) returns with unit weights, without a sort
/// allocation. Insertion sort on the keys: brackets have ≤ ~20 frames.
#[inline]
fn lower_median(values: &mut [f64]) -> f64 {
    for i in 1..values.len() {
        let v = values[i];
        let key = total_order_key(v);
        let mut j = i;
        while j > 0 && total_order_key(values[j - 1]) > key {
            values[j] = values[j - 1];
            j -= 1;
        }
        values[j] = v;
    }
    values[(values.len() - 1) / 2]
}

pub(crate) fn merge(frames: &[&Frame], opts: &MergeOptions) -> Result<ModeOutput, MergeError> {
    let (w, h) = (frames[0].stored.width, frames[0].stored.height);
    let evals: Vec<Eval> = frames.iter().map(|f| build_eval(f, opts)).collect();
    let gains: Vec<f64> = frames.iter().map(|f| f.exposure.average_luminance()).collect();
    let n = frames.len();
    let mut out = vec![0f32; w * h * 3];
    let mut clipped = vec![false; w * h];
    let mut rejected = vec![0u8; w * h];
    out.par_chunks_mut(ROW_BLOCK * w * 3)
        .zip(clipped.par_chunks_mut(ROW_BLOCK * w))
        .zip(rejected.par_chunks_mut(ROW_BLOCK * w))
        .enumerate()
        .for_each(|(block, ((rows, clip_rows), rej_rows))| {
            let block_px0 = block * ROW_BLOCK * w;
            // Reused per chunk: all[k * n + j] = frame j at pixel k; `estimates` holds the
            // usable frames' estimates of one pixel for the median.
            let mut all = vec![FramePixel::default(); CHUNK.min(clip_rows.len()) * n];
            let mut estimates = vec![0f64; n];
            for chunk_start in (0..clip_rows.len()).step_by(CHUNK) {
                let npx = CHUNK.min(clip_rows.len() - chunk_start);
                let px0 = block_px0 + chunk_start;
                let all = &mut all[..npx * n];
                // Gather frame by frame (cache friendly).
                for (j, (f, e)) in frames.iter().zip(&evals).enumerate() {
                    gather(e, &f.stored.pixels, px0, gains[j], opts, all, n, j);
                    if let Some(mask) = &f.stored.saturated {
                        for k in 0..npx {
                            all[k * n + j].saturated |= mask[px0 + k];
                        }
                    }
                }
                for k in 0..npx {
                    let fp = &all[k * n..(k + 1) * n];
                    let result = merge_pixel(fp, &gains, opts, &mut estimates, &mut clip_rows[chunk_start + k], &mut rej_rows[chunk_start + k]);
                    for c in 0..3 {
                        rows[3 * (chunk_start + k) + c] = result[c] as f32;
                    }
                }
            }
        });
    Ok(ModeOutput {
        pixels: Array3::from_shape_vec((h, w, 3), out).expect("shape"),
        clipped_map: Array2::from_shape_vec((h, w), clipped).expect("shape"),
        ghost_rejections: Array2::from_shape_vec((h, w), rejected).expect("shape"),
        warnings: Vec::new(),
    })
}

/// Merges one pixel from its frames `fp` (darkest first); sets its clipped flag and count of
/// rejected frames. `estimates` is scratch space of at least `fp.len()` values.
#[inline]
fn merge_pixel(fp: &[FramePixel], gains: &[f64], opts: &MergeOptions, estimates: &mut [f64], clipped: &mut bool, rejected: &mut u8) -> [f64; 3] {
    let n = fp.len();
    let valid = |d: &FramePixel| !d.saturated && !d.black;
    let mut count = 0;
    for d in fp.iter().filter(|d| valid(d)) {
        estimates[count] = d.estimate;
        count += 1;
    }
    if count == 0 {
        // No usable frame: clipped everywhere (keep the shortest exposure, a lower
        // bound), or black everywhere / mixed (keep the longest unsaturated one).
        if fp.iter().all(|d| d.saturated) {
            *clipped = true;
            return fp[0].rgb;
        }
        let j = (0..n).rev().find(|&j| !fp[j].saturated).unwrap_or(0);
        return fp[j].rgb;
    }
    // Robust reference: the plain median of the frames' estimates when at least
    // three frames are usable (a single ghost cannot move it, however precise
    // it is), else the more precise frame; its own variance joins the test.
    let (m0, var_ref) = if count >= 3 {
        let m = lower_median(&mut estimates[..count]);
        let j = fp.iter().position(|d| valid(d) && d.estimate == m).unwrap_or(0);
        (m, variance(m, gains[j], fp[j].quantisation_variance, opts))
    } else {
        let mut items = [(0.0, 0.0); 2];
        let mut c = 0;
        for (j, d) in fp.iter().enumerate().filter(|(_, d)| valid(d)) {
            items[c] = (d.estimate, 1.0 / variance(d.estimate, gains[j], d.quantisation_variance, opts));
            c += 1;
        }
        let median = crate::numeric::weighted_median(&mut items[..c]);
        // NaN weights: the largest estimate; none: 0.
        (median.unwrap_or_else(|| items[..c].iter().map(|x| x.0).max_by(|a, b| a.total_cmp(b)).unwrap_or(0.0)), 0.0)
    };
    let tol = opts.ghost_relative_tolerance * m0;
    let mut num = [0.0f64; 3];
    let mut den = 0.0f64;
    let mut dropped = 0u32;
    for (j, d) in fp.iter().enumerate() {
        if !valid(d) {
            continue;
        }
        let var = variance(m0, gains[j], d.quantisation_variance, opts);
        if (d.estimate - m0).abs() > opts.ghost_sigma * (var + var_ref + tol * tol).sqrt() {
            dropped += 1;
            continue;
        }
        let wt = 1.0 / var;
        for c in 0..3 {
            num[c] += wt * d.rgb[c];
        }
        den += wt;
    }
    *rejected = dropped.min(255) as u8;
    if den > 0.0 {
        num.map(|v| v / den)
    } else {
        // Every frame rejected (cannot happen for the median frame itself,
        // but guard against rounding): fall back to the median's frame.
        let j = fp.iter().position(|d| valid(d) && d.estimate == m0).unwrap_or(0);
        fp[j].rgb
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `lower_median` must return the very value (same bits) the sort-based `weighted_median`
    /// with unit weights returns — the robust merge's reference before this optimisation —
    /// including ties, signed zeros, infinities and NaN (ordered by `total_cmp`). Exact equality:
    /// both pick one of the inputs, no arithmetic is involved.
    #[test]
    fn lower_median_matches_unit_weighted_median() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2010);
        let specials = [0.0, -0.0, 1.0, 1.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN, 1e-300];
        for _ in 0..20_000 {
            let len = rng.gen_range(1..=20);
            let values: Vec<f64> = (0..len)
                .map(|_| if rng.gen_bool(0.3) { specials[rng.gen_range(0..specials.len())] } else { rng.gen_range(-2.0..2.0) })
                .collect();
            let mut items: Vec<(f64, f64)> = values.iter().map(|&v| (v, 1.0)).collect();
            let expected = crate::numeric::weighted_median(&mut items).unwrap();
            let got = lower_median(&mut values.clone());
            assert_eq!(got.to_bits(), expected.to_bits(), "{values:?}");
        }
    }
}
