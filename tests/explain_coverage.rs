//! Coverage of the uncertainty budget: in 200 seeded synthetic trials whose true inputs are
//! drawn within the stated uncertainties (and nothing else is wrong), the measured clipped
//! ratio must fall inside the budget's 95 % interval in at least 95 % of the trials.
//!
//! Each trial images a small in-memory sky twice through `CameraExposure::luminance_gain`
//! (ISO 12232): once as the camera really exposed it (true lux, true shutter time and
//! f-number, true lens factors; 1.5 % pixel noise; clipped at saturation; normalised by a
//! possibly wrong white level) and once as luxcheck predicts it (metered lux, EXIF settings, ISO
//! default lens factors, a calibration inflated by a clipped HDRI plateau). The true values are
//! drawn by this test from the physical description of each input (a meter within its class
//! bound, a shutter between its marked and exact third-stop time, …), not through the budget's
//! factor formulas, and the ratio is measured with `compare::compare_frames`, the harness's own
//! metric. Frames are 64×48 pixels so 200 trials take about a second.

use luxcheck::compare::{compare_frames, CompareOptions};
use luxcheck::explain::budget::{budget_inputs, run_budget, BudgetInputs, ClippedRatio};
use luxcheck::photometry::{CameraExposure, LensParameters};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const TRIALS: usize = 200;

fn uniform_between(rng: &mut impl Rng, a: f64, b: f64) -> f64 {
    let (lo, hi) = (a.min(b), a.max(b));
    lo + (hi - lo) * rng.gen::<f64>()
}

/// One trial: returns (measured ratio, budget low, budget high).
fn trial(seed: u64) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // What the capture states.
    let meter_bound = [None, Some(0.03), Some(0.05), Some(0.10), Some(0.20)][rng.gen_range(0..5)];
    let shutter: f64 = [1.0 / 125.0, 1.0 / 60.0, 1.0 / 250.0, 1.0 / 97.0, 1.0 / 30.0][rng.gen_range(0..5)];
    let aperture: f64 = [4.0, 5.6, 8.0, 11.0, 16.0][rng.gen_range(0..5)];
    let lens_defaults = [rng.gen_bool(0.7), rng.gen_bool(0.7), rng.gen_bool(0.7)];
    let white_level_guessed = rng.gen_bool(0.3);
    let plateau_share = rng.gen_bool(0.2).then(|| rng.gen_range(0.02..0.15));
    let measured_lens = LensParameters { transmission: 0.88, vignetting: 0.97, off_axis_deg: 8.0 };
    let defaults = LensParameters::default();
    let stated_lens = LensParameters {
        transmission: if lens_defaults[0] { defaults.transmission } else { measured_lens.transmission },
        vignetting: if lens_defaults[1] { defaults.vignetting } else { measured_lens.vignetting },
        off_axis_deg: if lens_defaults[2] { defaults.off_axis_deg } else { measured_lens.off_axis_deg },
    };

    // The truth, drawn from the physical description of each input.
    let meter_error = meter_bound.map_or(0.0, |b| uniform_between(&mut rng, -b, b));
    let marked_shutters = [1.0 / 125.0, 1.0 / 60.0, 1.0 / 250.0, 1.0 / 30.0];
    let true_shutter = if marked_shutters.contains(&shutter) {
        let exact = 2f64.powf(-(-3.0 * shutter.log2()).round() / 3.0);
        uniform_between(&mut rng, shutter, exact)
    } else {
        shutter
    };
    let true_aperture = uniform_between(&mut rng, aperture, 2f64.powf((6.0 * aperture.log2()).round() / 6.0));
    let true_lens = LensParameters {
        transmission: if lens_defaults[0] { uniform_between(&mut rng, 0.85, 0.95) } else { measured_lens.transmission },
        vignetting: if lens_defaults[1] { uniform_between(&mut rng, 0.95, 1.0) } else { measured_lens.vignetting },
        off_axis_deg: if lens_defaults[2] { uniform_between(&mut rng, 5.0, 15.0) } else { measured_lens.off_axis_deg },
    };
    // A guessed white level off by up to ±3 %: raw values scale by 1 / (1 + δ).
    let white_error = if white_level_guessed { uniform_between(&mut rng, -0.03, 0.03) } else { 0.0 };
    // A clipped plateau whose source was m ∈ [1, 10] times brighter (log-uniform): the HDRI's
    // E_v misses (m − 1) p of the true E_v, so calibration to the meter inflates the sky.
    let calibration_inflation = plateau_share.map_or(1.0, |p| {
        let m = (rng.gen::<f64>() * 10f64.ln()).exp();
        1.0 + (m - 1.0) * p
    });

    let nominal = CameraExposure { lens: stated_lens, ..CameraExposure::with_defaults(aperture, shutter, 100.0) };
    let truth = CameraExposure { lens: true_lens, ..CameraExposure::with_defaults(true_aperture, true_shutter, 100.0) };
    // The scene (cd/m²): a sky gradient with texture; scaled so the brightest raw pixel sits near
    // 0.7–1.1 of saturation (some trials clip).
    let (h, w) = (48usize, 64usize);
    let target = rng.gen_range(0.7..1.1);
    let shape = Array2::from_shape_fn((h, w), |(y, x)| 0.3 + 0.6 * (1.0 - y as f64 / h as f64) + 0.1 * (x as f64 / 5.0).sin());
    let peak = shape.iter().fold(0.0f64, |a, &b| a.max(b));
    let scene = shape.mapv(|v| v / peak * target / truth.luminance_gain());
    let noise = Normal::new(0.0, 0.015).unwrap();
    let raw = scene.mapv(|l| (truth.luminance_gain() * l * (1.0 + noise.sample(&mut rng))).min(1.0) / (1.0 + white_error));
    let pred = scene.mapv(|l| (nominal.luminance_gain() * l * (1.0 + meter_error) * calibration_inflation).min(1.0));
    let valid = Array2::from_elem((h, w), true);
    let pred_sat = pred.mapv(|v| v >= 1.0);
    let raw_sat = raw.mapv(|v| v >= 1.0 / (1.0 + white_error) - 1e-12);
    let opts = CompareOptions { bootstrap_samples: 200, tile: 8, seed, noise_floor: 1e-4 };
    let m = compare_frames(pred.view(), raw.view(), valid.view(), pred_sat.view(), raw_sat.view(), &opts).unwrap();

    let inputs = budget_inputs(&BudgetInputs {
        meter_bound,
        exposure_time: shutter,
        f_number: aperture,
        lens_defaults,
        white_level_guessed,
        hdri_plateau_share: plateau_share,
        bootstrap_ci: Some((m.ci_low, m.ci_high)),
    });
    let b = run_budget(&inputs, &ClippedRatio::new(pred.iter().copied()), 1000, seed ^ 0x5eed);
    (m.clipped_ratio, b.low, b.high)
}

#[test]
fn budget_intervals_cover_the_truth_in_at_least_95_percent_of_200_trials() {
    let results: Vec<(f64, f64, f64)> = (0..TRIALS as u64).map(trial).collect();
    let covered = results.iter().filter(|(r, lo, hi)| lo <= r && r <= hi).count();
    let coverage = covered as f64 / TRIALS as f64;
    let misses: Vec<String> = results.iter().filter(|(r, lo, hi)| !(lo <= r && r <= hi)).map(|(r, lo, hi)| format!("{r:.4} ∉ [{lo:.4}, {hi:.4}]")).collect();
    println!("budget coverage: {covered}/{TRIALS} = {:.1} %; misses: {misses:?}", 100.0 * coverage);
    assert!(coverage >= 0.95, "coverage {:.1} % < 95 %: {misses:?}", 100.0 * coverage);
    // The intervals must not be trivially wide: the median width stays under 30 %.
    let mut widths: Vec<f64> = results.iter().map(|(_, lo, hi)| hi / lo - 1.0).collect();
    widths.sort_by(|a, b| a.total_cmp(b));
    assert!(widths[TRIALS / 2] < 0.30, "median relative width {}", widths[TRIALS / 2]);
}
