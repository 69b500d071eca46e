//! A frame the explanatory models cannot identify (issue #24 item 2): a uniform grey sky makes
//! the prediction the same value at every pixel, so the flare term b / mean(P) is a second
//! scale. The run still writes its complete report; every model with `flare` is named not
//! identifiable, with the terms and the reason; a model without it is selected; and no standard
//! error is missing or non-finite.

mod common;

use common::run_luxcheck;
use serde_json::Value;

#[test]
fn a_uniform_sky_names_flare_not_identifiable_and_the_run_writes_its_report() {
    let input = tempfile::tempdir().unwrap();
    let dir = input.path().join("uniform");
    // 400 cd/m² at f/8, ISO 100 and the synth's automatic exposure: nothing saturates.
    let (code, _, stderr) = run_luxcheck([
        "synth", "--quiet", "--scene", "uniform", "--luminance", "400", "--height", "128", "--frame-size", "180,120", "--view", "10,20,5", "--view", "200,-10,-8", "--seed", "4", "--id",
        "uniform", "-o", dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let out = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = run_luxcheck(["run", "--quiet", "--no-plots", "--bootstrap", "50", "--method", "exact", "-o", out.path().to_str().unwrap(), dir.to_str().unwrap()]);
    assert!(code == 0 || code == 1, "exit {code}: {stdout}{stderr}");
    for f in ["results.csv", "summary.json", "report.html", "journal.jsonl"] {
        assert!(out.path().join(f).is_file(), "{f} missing: {stderr}");
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap()).unwrap();
    let rows = s["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert!(r["error"].is_null(), "{}", r["error"]);
        let ex = &r["explain"];
        let model = ex["model"].as_str().unwrap_or_else(|| panic!("no model: {ex}"));
        assert!(!model.contains("flare") && model != "M2" && model != "M3" && model != "M4", "selected {model}, which has the flare term");
        let excluded = ex["not_identifiable"].as_array().unwrap_or_else(|| panic!("no not_identifiable list: {ex}"));
        let names: Vec<&str> = excluded.iter().map(|n| n["model"].as_str().unwrap()).collect();
        // The 8 candidates with flare: M0+flare, M2, M3, M4 and the four other subsets.
        for m in ["M0+flare", "M2", "M3", "M4"] {
            assert!(names.contains(&m), "{m} not named not identifiable: {names:?}");
        }
        for n in excluded {
            let terms: Vec<&str> = n["terms"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
            assert!(terms.contains(&"flare") && terms.contains(&"scale"), "{n}");
            let reason = n["reason"].as_str().unwrap();
            assert!(reason.contains("indistinguishable on this frame") && reason.contains("nearly uniform"), "{reason}");
        }
        // Every standard error that leaves the explanation stage is a finite positive number.
        for t in ex["terms"].as_array().unwrap() {
            let se = t["se"].as_f64().unwrap_or_else(|| panic!("SE missing: {t}"));
            assert!(se.is_finite() && se > 0.0, "{t}");
        }
        assert!(ex["m0_pred_over_raw_se"].as_f64().is_some_and(|v| v.is_finite() && v > 0.0), "{ex}");
    }
}
