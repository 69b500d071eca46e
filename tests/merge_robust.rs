//! Robust merge on synthetic brackets with a known scene (the ground truth is the scene
//! itself, not luxcheck output): exact recovery, ghost rejection with its count map,
//! clipped-in-every-frame detection, and the variance benefit of noise-optimal weights.

use std::path::PathBuf;

use luxcheck::merge::{merge_frames, Frame, FrameExposure, MergeMode, MergeOptions, NoiseModel, Response, Weighting};
use luxcheck::raw::ldr::{StoredFrame, StoredPixels};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

const W: usize = 64;
const H: usize = 48;
const N: f64 = 4.0;
const ISO: f64 = 100.0;
const TIMES: [f64; 5] = [1.0 / 1000.0, 1.0 / 250.0, 1.0 / 60.0, 1.0 / 15.0, 0.25];

fn average_luminance(t: f64) -> f64 {
    N * N / t / ISO * 12.5
}

/// Scene values in colour-hdri units (linear value × average luminance), log-spaced.
fn scene() -> Vec<f64> {
    (0..W * H * 3).map(|i| 10f64.powf(0.5 + 2.5 * ((i / 3) as f64 / (W * H) as f64)) * (1.0 + 0.1 * (i % 3) as f64)).collect()
}

/// Linear frames (1.0 = white level, clipped there), optionally noisy, optionally edited.
fn frames(scene: &[f64], noise: Option<(NoiseModel, u64)>, edit: impl Fn(usize, usize, f64) -> f64) -> Vec<Frame> {
    TIMES
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(noise.map(|n| n.1).unwrap_or(0) + j as u64);
            let a = average_luminance(t);
            let data: Vec<f32> = scene
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    let mut y = edit(j, i / 3, x) / a;
                    if let Some((nm, _)) = noise {
                        let sd = (nm.shot_gain * y.min(1.0) + nm.read_noise * nm.read_noise).sqrt();
                        y += Normal::new(0.0, sd).unwrap().sample(&mut rng);
                    }
                    y.clamp(0.0, 1.0) as f32
                })
                .collect();
            Frame {
                stored: StoredFrame { path: PathBuf::from(format!("frame{j}.exr")), width: W, height: H, pixels: StoredPixels::F32(data), saturated: None },
                exposure: FrameExposure { f_number: N, exposure_time: t, iso: ISO },
            }
        })
        .collect()
}

fn robust() -> MergeOptions {
    MergeOptions { mode: MergeMode::Robust, response: Response::Linear, ..MergeOptions::default() }
}

fn max_rel_err(got: impl Iterator<Item = f32>, want: &[f64]) -> f64 {
    got.zip(want).map(|(g, w)| (g as f64 - w).abs() / w).fold(0.0, f64::max)
}

/// Without noise every unsaturated frame gives the scene exactly, so the merge must too
/// (f32 storage of frames and output: 1e-6 relative).
#[test]
fn noiseless_bracket_is_recovered_exactly() {
    let s = scene();
    let r = merge_frames(&frames(&s, None, |_, _, x| x), &robust()).unwrap();
    let err = max_rel_err(r.image.pixels.iter().copied(), &s);
    assert!(err < 1e-6, "max relative error {err}");
    assert_eq!(r.clipped_in_all_frames, 0);
    assert_eq!(r.ghost_pixels, 0);
    // Frames are reported darkest first.
    assert!(r.frames.windows(2).all(|w| w[0].exposure.exposure_time < w[1].exposure.exposure_time));
}

/// A ghost (something dark moved through one frame) is rejected: the patch comes back
/// at the scene value, and the count map marks exactly the ghost's pixels.
#[test]
fn ghost_is_rejected_and_counted() {
    let s = scene();
    let in_patch = |p: usize| (10..20).contains(&(p % W)) && (30..40).contains(&(p / W));
    let ghosted = frames(&s, None, |j, p, x| if j == 2 && in_patch(p) { x * 0.3 } else { x });
    let r = merge_frames(&ghosted, &robust()).unwrap();
    let patch: Vec<usize> = (0..W * H).filter(|&p| in_patch(p)).collect();
    // The ghost frame counts as a rejection only where it is not saturated anyway.
    let ghost_usable = |p: usize| (0..3).all(|c| s[3 * p + c] * 0.3 / average_luminance(TIMES[2]) < 1.0);
    let mut flagged = 0;
    for &p in &patch {
        let want = ghost_usable(p) as u8;
        flagged += want as usize;
        assert_eq!(r.ghost_rejections[[p / W, p % W]], want, "pixel {p}");
        for c in 0..3 {
            let got = r.image.pixels[[p / W, p % W, c]] as f64;
            assert!((got / s[3 * p + c] - 1.0).abs() < 1e-6, "pixel {p}: {got} vs {}", s[3 * p + c]);
        }
    }
    assert!(flagged > patch.len() / 2, "test scene should make most of the ghost usable");
    assert_eq!(r.ghost_pixels, flagged, "only the patch may be flagged");
    assert!(r.warnings.iter().any(|w| w.contains("rejected")), "{:?}", r.warnings);
    // The compat merge (colour-hdri) averages the ghost in: biased well beyond 5 % somewhere.
    let compat = merge_frames(&ghosted, &MergeOptions { mode: MergeMode::Compat, ..robust() }).unwrap();
    let worst = patch.iter().map(|&p| (compat.image.pixels[[p / W, p % W, 1]] as f64 / s[3 * p + 1] - 1.0).abs()).fold(0.0, f64::max);
    assert!(worst > 0.05, "compat bias in the ghost patch only {worst}");
}

/// A "sun" saturating even the shortest exposure is counted exactly, kept at the shortest
/// frame's clipped value (a lower bound) and reported with its share of the energy.
#[test]
fn pixels_clipped_in_every_frame_are_reported() {
    let s = scene();
    let sun = |p: usize| p == 5 * W + 7 || p == 5 * W + 8;
    let bright = frames(&s, None, |_, p, x| if sun(p) { 1e7 } else { x });
    for mode in [MergeMode::Robust, MergeMode::Compat] {
        let r = merge_frames(&bright, &MergeOptions { mode, ..robust() }).unwrap();
        assert_eq!(r.clipped_in_all_frames, 2, "{mode:?}");
        assert!(r.clipped_map[[5, 7]] && r.clipped_map[[5, 8]] && !r.clipped_map[[5, 9]]);
        let w = r.warnings.iter().find(|w| w.contains("saturated in every frame")).expect("warning");
        assert!(w.contains("2 pixel(s)"), "{w}");
        assert!(r.clipped_luminance_fraction > 0.0 && r.clipped_luminance_fraction < 1.0);
        if mode == MergeMode::Robust {
            // Lower bound: white level × the shortest frame's average luminance.
            let floor = average_luminance(TIMES[0]);
            assert!((r.image.pixels[[5, 7, 1]] as f64 / floor - 1.0).abs() < 1e-6);
        }
    }
}

/// With shot + read noise, the robust estimate must reach the inverse-variance optimum:
/// for every sample, σ_opt² = 1 / Σ_i 1/Var_i over the frames unsaturated at that pixel, with
/// Var_i = A_i² (g y_i + r²) from the true scene; the mean of ((estimate − truth)/σ_opt)² is
/// then 1 (χ²/n; its sampling sd is √(2/n) ≈ 0.015 for n = 9216). Bound [0.85, 1.2] allows for
/// weights evaluated at the estimate and the ghost test's truncation. colour-hdri's Debevec
/// weights cannot beat the optimum: its mean must be at least the robust one.
#[test]
fn noise_optimal_weights_reach_the_inverse_variance_bound() {
    let s = scene();
    let nm = NoiseModel { shot_gain: 1.0 / 2000.0, read_noise: 0.002 };
    let noisy = frames(&s, Some((nm, 7)), |_, _, x| x);
    let sigma_opt: Vec<f64> = (0..s.len())
        .map(|i| {
            let p = i / 3;
            let inv: f64 = TIMES
                .iter()
                .map(|&t| average_luminance(t))
                .filter(|a| (0..3).all(|c| s[3 * p + c] / a < 1.0))
                .map(|a| {
                    let y = s[i] / a;
                    1.0 / (a * a * (nm.shot_gain * y + nm.read_noise * nm.read_noise))
                })
                .sum();
            (1.0 / inv).sqrt()
        })
        .collect();
    let chi2 = |mode: MergeMode| {
        let opts = MergeOptions { mode, noise: nm, ghost_sigma: 6.0, weighting: Weighting::Debevec1997, ..robust() };
        let r = merge_frames(&noisy, &opts).unwrap();
        r.image.pixels.iter().zip(&s).zip(&sigma_opt).map(|((&g, &w), &sd)| ((g as f64 - w) / sd).powi(2)).sum::<f64>() / s.len() as f64
    };
    let (robust_chi2, compat_chi2) = (chi2(MergeMode::Robust), chi2(MergeMode::Compat));
    eprintln!("mean ((est - truth)/sigma_opt)^2: robust {robust_chi2:.4}, compat {compat_chi2:.4}");
    assert!((0.85..1.2).contains(&robust_chi2), "robust {robust_chi2}");
    assert!(compat_chi2 >= robust_chi2, "compat {compat_chi2} < robust {robust_chi2}");
}
