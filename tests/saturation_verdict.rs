//! Verdicts that clipping cannot hide (issue #16): the tier is the worse of the clipped ratio's
//! and the scale over pixels unsaturated in both frames (`scale_unclipped`), and a frame with
//! nothing unsaturated is `inconclusive` (exit code 4), never a pass.
//!
//! The reference numbers of `bias-1.14-saturated` come from `truth_independent.json`, written by
//! `scripts/crosscheck_saturated_bias.py`: a numpy forward model of the capture (analytic
//! gradient sky, ISO 12232 exposure, per-site clipping of an RGGB sensor), not luxcheck's code.

mod common;

use std::path::{Path, PathBuf};

use common::{root, run_luxcheck};
use luxcheck::compare::Tier;
use serde_json::Value;

fn capture() -> PathBuf {
    root().join("datasets/default/bias-1.14-saturated")
}

fn independent_truth() -> Value {
    let p = capture().join("truth_independent.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn run(out: &Path, inputs: &[&Path], extra: &[&str]) -> (i32, Value, String) {
    let mut args: Vec<String> = vec!["run".into(), "--quiet".into(), "--no-plots".into(), "--bootstrap".into(), "200".into(), "-o".into(), out.display().to_string()];
    args.extend(inputs.iter().map(|p| p.display().to_string()));
    args.extend(extra.iter().map(|s| s.to_string()));
    let (code, stdout, stderr) = run_luxcheck(&args);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap_or_else(|e| panic!("no summary.json ({e}): {stdout}{stderr}"));
    (code, serde_json::from_str(&text).unwrap(), stderr)
}

fn flags(row: &Value) -> Vec<String> {
    row["flags"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap().to_string()).collect()
}

fn num(row: &Value, key: &str) -> f64 {
    row[key].as_f64().unwrap_or_else(|| panic!("{key} missing in {row}"))
}

#[test]
fn the_saturated_bias_capture_fails_tier_b_with_saturation_masks_error() {
    let truth = independent_truth();
    let out = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run(out.path(), &[&capture()], &["--require-tier", "B", "--method", "exact"]);
    assert_eq!(code, 1, "the capture must fail --require-tier B: {stderr}");
    let rows = s["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        let frame = r["frame"].as_u64().unwrap() as usize;
        let t = &truth["frames"][frame];
        let clipped = num(r, "clipped_ratio");
        // Clipped ratio vs the forward model within 0.3 %: shot noise (σ ≈ 0.6 % per site near
        // full well) moves which sites clip; the model is noise-free.
        assert!((clipped / num(t, "clipped_ratio") - 1.0).abs() < 0.003, "frame {frame}: clipped {clipped} vs {}", t["clipped_ratio"]);
        // On its own the clipped ratio would pass tier B: that is what the rule must not allow.
        assert!(Tier::of_ratio(clipped) <= Tier::B, "frame {frame}: {clipped}");
        // More than 40 % of the compared pixels saturate in the prediction (truth ± 0.01:
        // noise at the saturation boundary).
        for key in ["frac_sat_pred", "frac_sat_raw"] {
            assert!((num(r, key) - num(t, key)).abs() < 0.01, "frame {frame} {key}: {} vs {}", r[key], t[key]);
        }
        assert!(num(r, "frac_sat_pred") > 0.4);
        // The unclipped scale (the tile median, as under --no-explain below) is the injected 1.14
        // within 0.5 % (noise of the tile ratios; measured 1.13968 / 1.13972, −0.03 %), inside
        // its own 95 % CI. The CI is a tile-bootstrap sampling interval (half-width ≈ 1e-4 here)
        // and does not cover the injected 1.14: the −0.03 % is the frame's own systematic
        // offset (DN quantisation and the superpixel's sites), the same that the unsaturated
        // bias-1.14 capture's clipped ratio shows (1.1398), not sampling error. M0's wider SE
        // covered it until issue 23 made the tile median the one estimator.
        let scale = num(r, "scale_unclipped");
        let want = num(t, "scale_unclipped");
        assert!((want - 1.14).abs() < 1e-12);
        assert!((scale / want - 1.0).abs() < 0.005, "frame {frame}: scale_unclipped {scale}");
        let (lo, hi) = (num(r, "scale_unclipped_ci_low"), num(r, "scale_unclipped_ci_high"));
        assert!(lo <= scale && scale <= hi && hi / lo - 1.0 < 0.005, "frame {frame}: CI {lo}–{hi} around {scale}");
        assert_eq!(r["scale_unclipped_method"], "tile_median");
        assert_eq!(r["tier"], "C");
        assert_eq!(r["verdict"], "fail");
        let f = flags(r);
        assert!(f.contains(&"saturation_masks_error".to_string()), "{f:?}");
        let evidence = r["flags"].as_array().unwrap().iter().find(|f| f["kind"] == "saturation_masks_error").unwrap()["evidence"].as_str().unwrap().to_string();
        assert!(evidence.contains(&format!("{clipped:.4}")) && evidence.contains(&format!("{scale:.4}")) && evidence.contains("ND filter"), "{evidence}");
        // within_uncertainty: the clipped ratio lies inside the budget's interval (clipping
        // squeezed it there), the unclipped scale outside the factor's interval, so no flag.
        let budget = &r["explain"]["budget"];
        assert!(num(budget, "low") <= clipped && clipped <= num(budget, "high"), "{budget}");
        assert!(scale > num(budget, "unclipped_high"), "{budget}");
        assert!(!f.contains(&"within_uncertainty".to_string()), "{f:?}");
    }
}

#[test]
fn without_the_explanation_stage_the_tile_median_finds_the_same_bias() {
    let out = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run(out.path(), &[&capture()], &["--no-explain", "--method", "exact"]);
    assert_eq!(code, 1, "{stderr}");
    for r in s["rows"].as_array().unwrap() {
        assert_eq!(r["scale_unclipped_method"], "tile_median");
        let scale = num(r, "scale_unclipped");
        // 0.5 %, as above: the robust ratio of the same unsaturated pixels.
        assert!((scale / 1.14 - 1.0).abs() < 0.005, "{scale}");
        assert_eq!(r["verdict"], "fail");
        assert!(flags(r).contains(&"saturation_masks_error".to_string()));
    }
    let csv = std::fs::read_to_string(out.path().join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in ["scale_unclipped", "scale_unclipped_ci_low", "scale_unclipped_ci_high", "scale_unclipped_method"] {
        assert!(header.contains(&col), "results.csv lacks {col}");
    }
}

#[test]
fn a_capture_saturated_everywhere_is_inconclusive_and_exits_4() {
    // A uniform 4000 cd/m² sky exposed for 1 s at f/8, ISO 100 (≈ 50× saturation): every pixel of
    // prediction and raw frame saturates, so the clipped ratio is exactly 1 and says nothing.
    let input = tempfile::tempdir().unwrap();
    let dir = input.path().join("all-saturated");
    let (code, _, stderr) = run_luxcheck([
        "synth", "--quiet", "--scene", "uniform", "--luminance", "4000", "--height", "64", "--frame-size", "60,40", "--view", "0,20,0",
        "--exposure-time", "1", "--seed", "3", "--id", "all-saturated", "-o", dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let out = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run(out.path(), &[&dir], &["--method", "exact", "--require-tier", "C"]);
    assert_eq!(code, 4, "an inconclusive run exits 4: {stderr}");
    assert_eq!(s["counts"]["inconclusive"], 1);
    let r = &s["rows"][0];
    assert_eq!(num(r, "clipped_ratio"), 1.0);
    assert!((num(r, "frac_sat_pred") - 1.0).abs() < 1e-12 && (num(r, "frac_sat_raw") - 1.0).abs() < 1e-12, "{r}");
    assert!(r["scale_unclipped"].is_null(), "{r}");
    assert_eq!(r["tier"], "inconclusive");
    assert_eq!(r["verdict"], "inconclusive");
    assert!(r["error"].is_null());
    let f = flags(r);
    assert!(f.contains(&"saturation_masks_error".to_string()) && !f.contains(&"within_uncertainty".to_string()), "{f:?}");

    // With a capture that fails in the same run, the failure's exit code 1 wins.
    let out = tempfile::tempdir().unwrap();
    let (code, _, stderr) = run(out.path(), &[&dir, &capture()], &["--method", "exact"]);
    assert_eq!(code, 1, "{stderr}");
}
