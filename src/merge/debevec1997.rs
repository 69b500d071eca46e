//! Camera response recovery: Debevec & Malik 1997 `g_solve`, Grossberg & Nayar 2003
//! histogram sample selection, and colour-hdri's `camera_response_functions_Debevec1997`
//! (colour-hdri 0.2.6, `colour_hdri.calibration.debevec1997`, `colour_hdri.sampling`).

use super::linalg;
use super::response::ResponseTable;
use super::weighting::{linspace01, Weighting};

/// Errors of the response recovery.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    /// Input shapes disagree.
    #[error("response recovery: {0}")]
    Shape(String),
    /// The least-squares system is singular (e.g. every sample has zero weight).
    #[error("response recovery: the least-squares system is singular ({0}); use more frames or other samples")]
    Singular(String),
}

/// Recovered log response `g` (length `n`, `g(z) = ln E + ln Δt`) and log exposures `lE`
/// of the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct GSolve {
    /// `g[z]` for the integer pixel values `z = 0 … n−1`.
    pub g: Vec<f64>,
    /// `lE[i]`: log irradiance of sample `i`.
    pub log_exposure: Vec<f64>,
}

/// Debevec & Malik 1997 `gsolve` (SIGGRAPH 97, Appendix A), as colour-hdri's `g_solve`:
/// minimises `Σ w(Z_ij)² (g(Z_ij) − lE_i − B_j)² + Σ (λ w(z) g''(z))²` with `g(n/2) = 0`.
///
/// - `samples[i][j]`: integer pixel value (0 … n−1) of sample `i` in frame `j`;
/// - `log_exposures[j]`: `B_j = ln(t S / (12.5 N²))` of frame `j`;
/// - `smoothing` λ (colour-hdri: 30), `weighting` evaluated on `linspace(0, 1, n)`.
///
/// Solved by eliminating the (diagonal) `lE` block of the normal equations (Schur complement),
/// a Cholesky factorisation of the `n × n` remainder, and iterative refinement on the
/// original residual, which reaches the least-squares solution to rounding. Samples with zero
/// weight in every frame get `lE = 0`, the minimum-norm choice `numpy.linalg.lstsq` makes.
pub fn g_solve(
    samples: &[Vec<usize>],
    log_exposures: &[f64],
    smoothing: f64,
    weighting: Weighting,
    n: usize,
) -> Result<GSolve, CalibrationError> {
    let frames = log_exposures.len();
    if n < 3 {
        return Err(CalibrationError::Shape(format!("n = {n} levels, expected at least 3")));
    }
    for (i, s) in samples.iter().enumerate() {
        if s.len() != frames {
            return Err(CalibrationError::Shape(format!("sample {i} has {} values, expected one per frame ({frames})", s.len())));
        }
        if let Some(z) = s.iter().find(|&&z| z >= n) {
            return Err(CalibrationError::Shape(format!("sample {i} has value {z}, expected 0 … {}", n - 1)));
        }
    }
    let w = weighting.weights_of_linspace(n);
    let p = samples.len();
    let mid = n / 2;

    // Normal-equation blocks: G (n×n dense), C (n×p, sparse per sample), D (p diagonal).
    let mut gm = vec![0.0; n * n];
    let mut d = vec![0.0; p];
    let mut rhs_g = vec![0.0; n];
    let mut rhs_l = vec![0.0; p];
    for (i, s) in samples.iter().enumerate() {
        for (j, &z) in s.iter().enumerate() {
            let w2 = w[z] * w[z];
            gm[z * n + z] += w2;
            d[i] += w2;
            rhs_g[z] += w2 * log_exposures[j];
            rhs_l[i] -= w2 * log_exposures[j];
        }
    }
    gm[mid * n + mid] += 1.0;
    for k in 1..n - 1 {
        let a = smoothing * w[k];
        let row = [(k - 1, a), (k, -2.0 * a), (k + 1, a)];
        for &(r, vr) in &row {
            for &(c, vc) in &row {
                gm[r * n + c] += vr * vc;
            }
        }
    }
    // C entries of sample i: for each frame, -w² at row z (merged per distinct z).
    let c_entries: Vec<Vec<(usize, f64)>> = samples
        .iter()
        .map(|s| {
            let mut e: Vec<(usize, f64)> = Vec::new();
            for &z in s {
                let v = -w[z] * w[z];
                match e.iter_mut().find(|(r, _)| *r == z) {
                    Some(x) => x.1 += v,
                    None => e.push((z, v)),
                }
            }
            e
        })
        .collect();
    // Schur complement S = G − C D⁻¹ Cᵀ.
    let mut schur = gm;
    for (i, e) in c_entries.iter().enumerate() {
        if d[i] == 0.0 {
            continue;
        }
        for &(r, vr) in e {
            for &(c, vc) in e {
                schur[r * n + c] -= vr * vc / d[i];
            }
        }
    }
    // Levels no row touches (weight 0 in data and smoothness, e.g. z ≤ 2 and z ≥ 253 for
    // Debevec weights at n = 256) are zero columns of A: numpy's minimum-norm lstsq sets them
    // to 0, which a unit diagonal with zero right-hand side reproduces.
    let untouched: Vec<bool> = (0..n).map(|z| schur[z * n + z] == 0.0).collect();
    for z in 0..n {
        if untouched[z] {
            schur[z * n + z] = 1.0;
        }
    }
    let l = linalg::cholesky(&schur, n).ok_or_else(|| CalibrationError::Singular("response block not positive definite".into()))?;

    // Solves the full normal equations M x = r for x = (g, lE) with the factorisation.
    let solve_normal = |r_g: &[f64], r_l: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut reduced = r_g.to_vec();
        for (i, e) in c_entries.iter().enumerate() {
            if d[i] == 0.0 {
                continue;
            }
            for &(r, v) in e {
                reduced[r] -= v * r_l[i] / d[i];
            }
        }
        for z in 0..n {
            if untouched[z] {
                reduced[z] = 0.0;
            }
        }
        let g = linalg::cholesky_solve(&l, n, &reduced);
        let le = (0..p)
            .map(|i| {
                if d[i] == 0.0 {
                    0.0
                } else {
                    (r_l[i] - c_entries[i].iter().map(|&(r, v)| v * g[r]).sum::<f64>()) / d[i]
                }
            })
            .collect();
        (g, le)
    };
    let (mut g, mut le) = solve_normal(&rhs_g, &rhs_l);

    // Iterative refinement: residual of the original system, Aᵀ r, correction.
    for _ in 0..4 {
        let mut at_r_g = vec![0.0; n];
        let mut at_r_l = vec![0.0; p];
        for (i, s) in samples.iter().enumerate() {
            for (j, &z) in s.iter().enumerate() {
                let wz = w[z];
                let r = wz * log_exposures[j] - (wz * g[z] - wz * le[i]);
                at_r_g[z] += wz * r;
                at_r_l[i] -= wz * r;
            }
        }
        at_r_g[mid] -= g[mid];
        for k in 1..n - 1 {
            let a = smoothing * w[k];
            let r = -(a * g[k - 1] - 2.0 * a * g[k] + a * g[k + 1]);
            at_r_g[k - 1] += a * r;
            at_r_g[k] -= 2.0 * a * r;
            at_r_g[k + 1] += a * r;
        }
        let (dg, dl) = solve_normal(&at_r_g, &at_r_l);
        let step = dg.iter().chain(&dl).fold(0.0f64, |m, v| m.max(v.abs()));
        g.iter_mut().zip(&dg).for_each(|(a, b)| *a += b);
        le.iter_mut().zip(&dl).for_each(|(a, b)| *a += b);
        if step < 1e-15 {
            break;
        }
    }
    Ok(GSolve { g, log_exposure: le })
}

/// Bin of `v` in `numpy.histogram(…, bins, range=(0, 1))`, or `None` outside [0, 1].
fn histogram_bin(v: f64, bins: usize, edges: &[f64]) -> Option<usize> {
    if !(0.0..=1.0).contains(&v) {
        return None;
    }
    let mut i = ((v * bins as f64) as usize).min(bins - 1);
    if v < edges[i] {
        i -= 1;
    } else if i != bins - 1 && v >= edges[i + 1] {
        i += 1;
    }
    Some(i)
}

/// Grossberg & Nayar 2003 sample selection (colour-hdri `samples_Grossberg2003`): for each
/// frame and channel, the `n`-bin histogram's normalised CDF; sample `k` of `samples` is, per
/// frame, the bin whose CDF is nearest `k / (samples − 1)` (first one on ties).
///
/// `frames[j]` yields channel values `[r, g, b]` in [0, 1] for every pixel of frame `j`.
/// Returns `out[k][c][j]`: the pixel value index of sample `k`, channel `c`, frame `j`.
pub fn samples_grossberg2003<F, I>(frames: &[F], samples: usize, n: usize) -> Vec<[Vec<usize>; 3]>
where
    F: Fn() -> I,
    I: Iterator<Item = [f64; 3]>,
{
    let edges = linspace01(n + 1);
    // cdf[j][c][bin]
    let cdfs: Vec<[Vec<f64>; 3]> = frames
        .iter()
        .map(|pixels| {
            let mut hist = [vec![0u64; n], vec![0u64; n], vec![0u64; n]];
            for px in pixels() {
                for c in 0..3 {
                    if let Some(b) = histogram_bin(px[c], n, &edges) {
                        hist[c][b] += 1;
                    }
                }
            }
            hist.map(|h| {
                let mut acc = 0u64;
                let cum: Vec<u64> = h.iter().map(|&x| { acc += x; acc }).collect();
                let max = *cum.iter().max().unwrap_or(&0) as f64;
                cum.iter().map(|&x| x as f64 / max).collect()
            })
        })
        .collect();
    let u = linspace01(samples);
    u.iter()
        .map(|&ui| {
            let per_channel = |c: usize| -> Vec<usize> {
                cdfs.iter()
                    .map(|cdf| {
                        let mut best = 0;
                        let mut best_d = f64::INFINITY;
                        for (b, &v) in cdf[c].iter().enumerate() {
                            let dist = (v - ui).abs();
                            if dist < best_d {
                                best_d = dist;
                                best = b;
                            }
                        }
                        best
                    })
                    .collect()
            };
            [per_channel(0), per_channel(1), per_channel(2)]
        })
        .collect()
}

/// colour-hdri `camera_response_functions_Debevec1997`: `g_solve` per channel on the given
/// samples (`samples[k][c][j]`), `exp(g)`, the values where the weighting is zero replaced by a
/// degree-7 polynomial fitted to the others (`extrapolating_function_polynomial`), and each
/// channel divided by its maximum.
pub fn camera_response_functions_debevec1997(
    samples: &[[Vec<usize>; 3]],
    log_exposures: &[f64],
    smoothing: f64,
    weighting: Weighting,
    n: usize,
) -> Result<ResponseTable, CalibrationError> {
    let mut crfs = vec![[0.0f64; 3]; n];
    for c in 0..3 {
        let z: Vec<Vec<usize>> = samples.iter().map(|s| s[c].clone()).collect();
        let solved = g_solve(&z, log_exposures, smoothing, weighting, n)?;
        for (i, g) in solved.g.iter().enumerate() {
            crfs[i][c] = g.exp();
        }
    }
    let x = linspace01(n);
    let w = weighting.weights_of_linspace(n);
    let (xs, keep): (Vec<f64>, Vec<usize>) = x.iter().enumerate().filter(|(i, _)| w[*i] != 0.0).map(|(i, &v)| (v, i)).unzip();
    if xs.len() < 8 {
        return Err(CalibrationError::Singular("fewer than 8 weighted levels for the degree-7 extrapolation".into()));
    }
    for c in 0..3 {
        let ys: Vec<f64> = keep.iter().map(|&i| crfs[i][c]).collect();
        let coef = linalg::polyfit(&xs, &ys, 7);
        for i in 0..n {
            if w[i] == 0.0 {
                crfs[i][c] = linalg::polyval(&coef, x[i]);
            }
        }
    }
    for c in 0..3 {
        let max = crfs.iter().map(|v| v[c]).fold(f64::NEG_INFINITY, f64::max);
        crfs.iter_mut().for_each(|v| v[c] /= max);
    }
    Ok(ResponseTable { values: crfs })
}

/// `B_j = ln(t S / (12.5 N²))`, the log exposure colour-hdri gives `g_solve`
/// (`np.log(1 / average_luminance(N, t, S))`).
pub fn log_exposure(f_number: f64, exposure_time: f64, iso: f64) -> f64 {
    (1.0 / crate::photometry::exposure::average_luminance(f_number, exposure_time, iso, 12.5)).ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic camera with a known response: g_solve must recover ln of it (up to the
    /// additive constant fixed by g(128) = 0) where the data constrain it.
    #[test]
    fn recovers_a_known_response() {
        let n = 256;
        let times = [1.0 / 64.0, 1.0 / 16.0, 0.25, 1.0, 4.0];
        // Response z = (E t)^(1/2.2) clipped, i.e. g(z) = 2.2 ln z.
        let radiances: Vec<f64> = (0..200).map(|i| 0.02 * 1.035f64.powi(i)).collect();
        let samples: Vec<Vec<usize>> = radiances
            .iter()
            .map(|e| times.iter().map(|t| (((e * t).powf(1.0 / 2.2)).min(1.0) * 255.0).round() as usize).collect())
            .collect();
        let b: Vec<f64> = times.iter().map(|t: &f64| t.ln()).collect();
        let s = g_solve(&samples, &b, 1.0, Weighting::Debevec1997, n).unwrap();
        let g128 = 2.2 * (128.0f64 / 255.0).ln();
        // Quantisation to 8 bits and the smoothness term bias g slightly; 0.05 in ln (5 %)
        // over the well-exposed range is a tight bound for this data.
        for z in 20..240 {
            let want = 2.2 * (z as f64 / 255.0).ln() - g128;
            assert!((s.g[z] - want).abs() < 0.05, "z = {z}: {} vs {want}", s.g[z]);
        }
        assert!(s.g[128].abs() < 1e-12);
    }

    #[test]
    fn zero_weight_samples_get_zero_log_exposure() {
        let samples = vec![vec![0usize, 255], vec![100, 200], vec![50, 150]];
        let s = g_solve(&samples, &[0.0, 1.0], 30.0, Weighting::Debevec1997, 256).unwrap();
        assert_eq!(s.log_exposure[0], 0.0);
    }

    #[test]
    fn histogram_bins_match_numpy_for_8_bit_values() {
        let edges = linspace01(257);
        for k in 0..=255u32 {
            assert_eq!(histogram_bin(k as f64 / 255.0, 256, &edges), Some(k.min(255) as usize));
        }
        assert_eq!(histogram_bin(1.5, 256, &edges), None);
    }
}
