//! The explanation stage on the bundled default dataset: model selection picks the model with
//! exactly the injected fault and recovers its parameter within 2 standard errors; the clean
//! captures select M0; the uncertainty budget flags what it explains. Every expected value is
//! read from the capture's `truth.json` (what the simulated camera injected).

mod common;

use std::path::PathBuf;

use common::{root, run_luxcheck};
use serde_json::Value;

fn dataset() -> PathBuf {
    root().join("datasets").join("default")
}

fn truth(capture: &str) -> Value {
    let p = dataset().join(capture).join("truth.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn run() -> Value {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap();
    let (_, stdout, stderr) = run_luxcheck(["run", "--quiet", "--no-plots", "--method", "exact", "--bootstrap", "200", "-o", out, dataset().to_str().unwrap()]);
    serde_json::from_str(&std::fs::read_to_string(tmp.path().join("summary.json")).unwrap_or_else(|e| panic!("{e}: {stdout} {stderr}"))).unwrap()
}

fn rows<'a>(s: &'a Value, capture: &str) -> Vec<&'a Value> {
    let r: Vec<&Value> = s["rows"].as_array().unwrap().iter().filter(|r| r["capture_id"] == capture).collect();
    assert!(!r.is_empty(), "no rows for {capture}");
    r
}

fn term(row: &Value, parameter: &str) -> (f64, f64) {
    let t = row["explain"]["terms"].as_array().unwrap().iter().find(|t| t["parameter"] == parameter).unwrap_or_else(|| panic!("no {parameter} in {}", row["explain"]));
    (t["estimate"].as_f64().unwrap(), t["se"].as_f64().unwrap())
}

fn flags(row: &Value) -> Vec<String> {
    row["flags"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap().to_string()).collect()
}

/// Upper bound of a term's standard error, so that "within 2 SE" cannot pass on a blown-up
/// SE: 1 % for the scale (a 2-SE band of ±2 % is already a fifth of tier B's width), 0.02 for
/// the cos⁴ exponent (±4 % of the falloff), and a tenth of the injected effect for flare
/// (0.0154) and the radial flat-field (0.15). Measured SEs on the default dataset are 2–30×
/// below these (docs/validation/default-dataset.md: 0.0001–0.0035, 0.005, 0.0007, 0.0006).
fn max_se(parameter: &str, truth: f64) -> f64 {
    match parameter {
        "pred_over_raw" => 0.01,
        "cos4_exponent" => 0.02,
        _ => 0.1 * truth.abs(),
    }
}

/// Asserts the selected model, that `parameter`'s SE is positive and below [`max_se`], and
/// that the estimate is within 2 SE of `truth`.
fn assert_recovers(row: &Value, model: &str, parameter: &str, truth: f64) {
    let ex = &row["explain"];
    assert_eq!(ex["model"], model, "{} frame {}: {}", row["capture_id"], row["frame"], ex);
    let (est, se) = term(row, parameter);
    assert!(se > 0.0 && se <= max_se(parameter, truth), "{} frame {}: {parameter} SE {se} not in (0, {}]", row["capture_id"], row["frame"], max_se(parameter, truth));
    assert!((est - truth).abs() <= 2.0 * se, "{} frame {}: {parameter} = {est} ± {se}, truth {truth}", row["capture_id"], row["frame"]);
}

#[test]
fn model_selection_finds_each_injected_fault_within_2_bounded_se_and_the_budget_flags_what_it_explains() {
    let s = run();

    // Clean captures (analytic sky, real HDRI): M0, scale 1 within 2 SE, budget explains them.
    for capture in ["clean-overcast", "polyhaven-royal-esplanade"] {
        for r in rows(&s, capture) {
            assert_recovers(r, "M0", "pred_over_raw", 1.0);
            assert!(flags(r).contains(&"within_uncertainty".to_string()), "{capture}: {:?}", flags(r));
        }
    }
    // Global bias: M0 with pred/raw = 1 / bias.
    let bias = truth("bias-1.14")["faults"]["bias"].as_f64().unwrap();
    for r in rows(&s, "bias-1.14") {
        assert_recovers(r, "M0", "pred_over_raw", 1.0 / bias);
        // A 14 % bias is more than the stated uncertainties explain.
        assert!(!flags(r).contains(&"within_uncertainty".to_string()), "{:?}", r["explain"]["budget"]);
    }
    // Meter reading 8 % high on a real HDRI with a low sun: M0 with pred/raw = 1 + meter_error
    // within 0.5 % (not 2 SE: resampling a real panorama's sharp sun differs between the
    // simulated camera's sites and the harness's pixels by ~0.2 %, the bound the harness tests
    // use for real HDRIs); a class B meter explains it.
    let meter = truth("polyhaven-venice-sunset")["meter_error"].as_f64().unwrap();
    for r in rows(&s, "polyhaven-venice-sunset") {
        assert_eq!(r["explain"]["model"], "M0", "{}", r["explain"]);
        let (est, se) = term(r, "pred_over_raw");
        assert!((est / (1.0 + meter) - 1.0).abs() < 0.005, "meter scale {est}");
        assert!(se > 0.0 && se <= max_se("pred_over_raw", est), "meter scale SE {se}");
        assert!(flags(r).contains(&"within_uncertainty".to_string()));
        let top: Vec<&str> = r["explain"]["budget"]["contributions"].as_array().unwrap().iter().map(|c| c["input"].as_str().unwrap()).collect();
        assert_eq!(top[0], "meter", "the ±10 % class B bound is the widest input: {top:?}");
    }
    // Per-pixel cos⁴θ falloff: exactly the cos4 term (M1), exponent 1.
    assert!(truth("vignetting-cos4")["faults"]["cos4_vignetting"].as_bool().unwrap());
    for r in rows(&s, "vignetting-cos4") {
        assert_recovers(r, "M1", "cos4_exponent", 1.0);
        assert!(!flags(r).contains(&"within_uncertainty".to_string()));
    }
    // Flare H_f (lx·s): exactly the flare term, b = H_f · S / 78 in saturation units.
    let t = truth("flare");
    let h_f = t["faults"]["flare_lux_seconds"].as_f64().unwrap();
    for r in rows(&s, "flare") {
        let iso = t["frames"][r["frame"].as_u64().unwrap() as usize]["iso"].as_f64().unwrap();
        assert_recovers(r, "M0+flare", "flare", h_f * iso / 78.0);
    }
    // ND flat-field ×(1 + c ρ²): exactly the radial term, k = c.
    let c = truth("nd-flat-field")["faults"]["nd"]["flat_field_c"].as_f64().unwrap();
    for r in rows(&s, "nd-flat-field") {
        assert_recovers(r, "M0+radial", "radial_k", c);
    }
    // The clipped sun saturates the prediction: no model, but the budget's hdri_clipping input
    // is there and reaches the measured ratio.
    for r in rows(&s, "sun-clipped") {
        let ex = &r["explain"];
        assert!(ex["model"].is_null() && ex["model_error"].as_str().unwrap().contains("usable"), "{ex}");
        let inputs: Vec<&str> = ex["budget"]["contributions"].as_array().unwrap().iter().map(|c| c["input"].as_str().unwrap()).collect();
        assert!(inputs.contains(&"hdri_clipping"), "{inputs:?}");
    }
    // Every row with a model reports both criteria and all 16 candidates.
    for r in s["rows"].as_array().unwrap().iter().filter(|r| !r["explain"]["model"].is_null()) {
        assert_eq!(r["explain"]["candidates"].as_array().unwrap().len(), 16);
        assert!(r["explain"]["aic"].as_f64().unwrap().is_finite() && r["explain"]["bic"].as_f64().unwrap().is_finite());
    }
}

#[test]
fn no_explain_and_mc_samples_options() {
    let tmp = tempfile::tempdir().unwrap();
    let clean = dataset().join("clean-overcast");
    let out = tmp.path().join("a");
    let (code, _, stderr) = run_luxcheck(["run", "-q", "--no-plots", "--method", "exact", "--bootstrap", "50", "--no-explain", "-o", out.to_str().unwrap(), clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(s["rows"].as_array().unwrap().iter().all(|r| r["explain"].is_null()));
    let out = tmp.path().join("b");
    let (code, _, stderr) = run_luxcheck(["run", "-q", "--no-plots", "--method", "exact", "--bootstrap", "50", "--mc-samples", "300", "--seed", "5", "-o", out.to_str().unwrap(), clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for r in s["rows"].as_array().unwrap() {
        assert_eq!(r["explain"]["budget"]["samples"], 300);
    }
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header, luxcheck::results::columns::header(), "CSV header and the column table disagree");
    assert_eq!(&header[..3], &["capture_id", "frame", "method"], "existing columns keep their order");
    assert_eq!(header.last(), Some(&"model_error"), "model_error (why the models could not be fitted) is the last column");
}

#[test]
fn the_html_capture_section_shows_the_model_the_budget_the_tornado_and_the_residual_map() {
    let tmp = tempfile::tempdir().unwrap();
    let nd = dataset().join("nd-flat-field");
    let (code, _, stderr) = run_luxcheck(["run", "-q", "--method", "exact", "--bootstrap", "50", "-o", tmp.path().to_str().unwrap(), nd.to_str().unwrap()]);
    assert!(code == 0 || code == 1, "{stderr}");
    let html = std::fs::read_to_string(tmp.path().join("report.html")).unwrap();
    assert!(html.contains("Selected model (BIC): <b>M0+radial</b>"), "model line missing");
    assert!(html.contains("Uncertainty budget"), "budget missing");
    assert!(html.contains("within_uncertainty</b>:"), "flag explanation missing");
    for frame in 0..2 {
        for what in ["budget_tornado", "residual_map"] {
            for ext in ["png", "svg"] {
                let p = tmp.path().join("plots").join(format!("nd-flat-field_f{frame}_{what}.{ext}"));
                assert!(p.is_file(), "missing {}", p.display());
            }
            assert!(html.contains(&format!("alt=\"plots/nd-flat-field_f{frame}_{what}.png\"")), "{what} not inlined");
        }
    }
}
