//! Flags consistent with their evidence (issue #24 item 3), on whole runs of wrong captures.
//!
//! A synthetic capture of a real panorama (the bundled `polyhaven-royal-esplanade` scene) with an
//! exposure short enough that no pixel saturates, checked with its views' yaw off by 30°: the
//! robust scale over the comparable pixels and the clipped ratio of sums then measure different
//! things. With 0 saturated pixels `saturation_masks_error` must never be raised (its advice,
//! "shorten the exposure or add an ND filter", would be wrong); where the unclipped tier is the
//! worse one, `scale_disagrees` says so without exposure advice, and its evidence counts the
//! frame's pixels apart (comparable, outside the view, saturated, dark).

mod common;

use std::path::Path;

use common::{root, run_luxcheck};
use luxcheck::compare::Tier;
use serde_json::Value;

fn synth(dir: &Path) {
    let scene = root().join("datasets/default/polyhaven-royal-esplanade/scene.exr");
    let (code, _, stderr) = run_luxcheck([
        "synth", "--quiet", "--hdri", scene.to_str().unwrap(), "--lux", "20000", "--id", "yaw-fault", "--frame-size", "240,160", "--view", "20,10,5", "--view", "160,30,-6",
        "--exposure-time", "1/8000", "--seed", "9", "-o", dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
}

/// The manifest with every frame's yaw moved by `deg`.
fn shift_yaw(manifest: &Path, deg: f64) {
    let text = std::fs::read_to_string(manifest).unwrap();
    let out: Vec<String> = text
        .lines()
        .map(|l| match l.strip_prefix("view = { yaw_deg = ") {
            Some(rest) => {
                let (yaw, tail) = rest.split_once(',').unwrap();
                format!("view = {{ yaw_deg = {}, {}", yaw.trim().parse::<f64>().unwrap() + deg, tail.trim_start())
            }
            None => l.to_string(),
        })
        .collect();
    assert!(out.iter().filter(|l| l.starts_with("view = ")).count() == 2);
    std::fs::write(manifest, out.join("\n") + "\n").unwrap();
}

fn rows(out: &Path, capture: &Path, extra: &[&str]) -> Vec<Value> {
    let mut args = vec!["run", "--quiet", "--no-plots", "--bootstrap", "50", "--method", "exact", "-o", out.to_str().unwrap(), capture.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run_luxcheck(&args);
    assert!(code == 0 || code == 1 || code == 4, "exit {code}: {stdout}{stderr}");
    for f in ["results.csv", "summary.json", "report.html"] {
        assert!(out.join(f).is_file(), "{f} missing: {stderr}");
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["rows"].as_array().unwrap().clone()
}

fn flag<'a>(row: &'a Value, kind: &str) -> Option<&'a str> {
    row["flags"].as_array().unwrap().iter().find(|f| f["kind"] == kind).map(|f| f["evidence"].as_str().unwrap())
}

#[test]
fn zero_saturated_pixels_never_raise_saturation_masks_error_and_the_disagreement_is_called_structure() {
    let input = tempfile::tempdir().unwrap();
    let capture = input.path().join("yaw-fault");
    synth(&capture);
    shift_yaw(&capture.join("capture.toml"), 30.0);
    let mut disagreements = 0;
    for (i, extra) in [&[][..], &["--no-explain"][..]].into_iter().enumerate() {
        let out = input.path().join(format!("out{i}"));
        for r in rows(&out, &capture, extra) {
            assert!(r["error"].is_null(), "{}", r["error"]);
            let (sp, sr) = (r["frac_sat_pred"].as_f64().unwrap(), r["frac_sat_raw"].as_f64().unwrap());
            assert_eq!((sp, sr), (0.0, 0.0), "the capture must have no saturated pixel: frame {}", r["frame"]);
            assert!(flag(&r, "saturation_masks_error").is_none(), "saturation_masks_error with 0 saturated pixels: {}", r["flags"]);
            let clipped = Tier::of_ratio(r["clipped_ratio"].as_f64().unwrap());
            let unclipped = r["scale_unclipped"].as_f64().map_or(Tier::Inconclusive, Tier::of_ratio);
            if unclipped > clipped {
                disagreements += 1;
                let e = flag(&r, "scale_disagrees").unwrap_or_else(|| panic!("the worse unclipped tier is unexplained: {}", r["flags"]));
                assert!(e.contains("not because of saturation") && e.contains(" 0 saturated in either frame"), "{e}");
                assert!(!e.contains("ND filter") && !e.contains("shorten the exposure"), "exposure advice without saturation: {e}");
                // The 240×160 sensor develops (superpixel demosaic) to a 120×80 frame.
                assert!(e.contains("of 9600 pixels are comparable"), "counts over the developed 120×80 frame: {e}");
            } else {
                assert!(flag(&r, "scale_disagrees").is_none(), "{}", r["flags"]);
            }
        }
    }
    assert!(disagreements > 0, "the yaw fault made no frame's unclipped scale disagree with its clipped ratio: the test checks nothing");
}
