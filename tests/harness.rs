//! End-to-end tests of `luxcheck run`, `compare` and `merge-results` on the bundled default
//! dataset. Expected ratios come from each capture's `truth_crosscheck.json`, written by
//! `scripts/crosscheck_harness.py` (colour-hdri calibration and ISO 12232 exposure, rawpy for
//! the raw frames, its own numpy reprojection: no luxcheck code), and from the faults each
//! `truth.json` declares; never from a previous luxcheck run.

mod common;

use std::path::{Path, PathBuf};

use common::{root, run_luxcheck};
use serde_json::Value;

fn dataset() -> PathBuf {
    root().join("datasets").join("default")
}

fn run_to(dir: &Path, extra: &[&str]) -> (i32, Value, String) {
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", "--quiet", "-o", out, "--bootstrap", "200"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run_luxcheck(&args);
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap_or_else(|e| panic!("no summary.json ({e}); stdout {stdout} stderr {stderr}"))).unwrap();
    (code, summary, stderr)
}

fn rows<'a>(summary: &'a Value, capture: &str, method: &str) -> Vec<&'a Value> {
    summary["rows"].as_array().unwrap().iter().filter(|r| r["capture_id"] == capture && r["method"] == method).collect()
}

fn truth(capture: &str) -> Value {
    let p = dataset().join(capture).join("truth.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn flag_names(row: &Value) -> Vec<String> {
    row["flags"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap().to_string()).collect()
}

#[test]
fn default_dataset_verdicts_flags_and_ratios_match_the_injected_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run_to(tmp.path(), &[dataset().to_str().unwrap()]);
    // Two captures fail their tier on purpose (bias, clipped sun): exit 1, no errors.
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(s["counts"]["error"], 0);
    assert_eq!(s["counts"]["captures"], 11);

    // The Mitsuba render capture (issue 14): each frame's lagarde2016 ratio (colour-hdri's
    // calibration, the one Mitsuba's envmap was calibrated with) within 0.5 % of the value
    // truth.json computed on the render itself (q(F/i)²/0.65 with its clipping), tier A, and
    // the explanation names the engine's q = 0.65.
    let render_truth = truth("render-mitsuba");
    for r in rows(&s, "render-mitsuba", "lagarde2016") {
        let frame = r["frame"].as_u64().unwrap() as usize;
        let want = render_truth["frames"][frame]["expected_clipped_ratio"].as_f64().unwrap();
        let got = r["clipped_ratio"].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 0.005, "render frame {frame}: {got} vs {want}");
        assert_eq!(r["tier"], "A");
        assert_eq!(r["explain"]["convention"]["name"], "q_0.65", "{}", r["explain"]);
    }

    // The 14 % global bias (raw = prediction / 1.14) must come out 1.14 ± 0.5 % (the bound).
    for r in rows(&s, "bias-1.14", "exact") {
        let ratio = r["clipped_ratio"].as_f64().unwrap();
        assert!((ratio / 1.14 - 1.0).abs() < 0.005, "bias ratio {ratio}");
        assert_eq!(r["tier"], "C");
        assert_eq!(r["verdict"], "fail");
    }
    // Clean capture: nothing injected, so ratio 1 within the noise (0.5 %), tier A, no image flags.
    for r in rows(&s, "clean-overcast", "exact") {
        let ratio = r["clipped_ratio"].as_f64().unwrap();
        assert!((ratio - 1.0).abs() < 0.005, "clean ratio {ratio}");
        assert_eq!(r["tier"], "A");
        let f = flag_names(r);
        for bad in ["sun_unresolved", "clipped_hdri", "nd_flat_field", "misaligned"] {
            assert!(!f.contains(&bad.to_string()), "clean capture raised {bad}: {f:?}");
        }
    }
    // Clipped, unresolved sun: both flags. The prediction saturates on every compared pixel, so
    // Σ min(pred, 1) is the pixel count whatever the calibration: the clipped ratio is only a
    // lower bound on the true one (issue 23), and is reported as such. Its value (1/mean of the
    // clipped raw) is checked against the independent route in the next test.
    for r in rows(&s, "sun-clipped", "exact") {
        let f = flag_names(r);
        assert!(f.contains(&"clipped_hdri".to_string()) && f.contains(&"sun_unresolved".to_string()), "{f:?}");
        assert_eq!(r["verdict"], "fail");
        assert_eq!(r["frac_sat_pred"], 1.0, "{r}");
        assert_eq!(r["clipped_ratio_bound"], "lower", "{r}");
    }
    // Every other row measures its ratio: no bound.
    for r in s["rows"].as_array().unwrap().iter().filter(|r| r["capture_id"] != "sun-clipped") {
        assert!(r["clipped_ratio_bound"].is_null(), "{}: {}", r["capture_id"], r["clipped_ratio_bound"]);
    }
    // ND flat-field error: flagged.
    for r in rows(&s, "nd-flat-field", "exact") {
        assert!(flag_names(r).contains(&"nd_flat_field".to_string()), "{:?}", flag_names(r));
    }
    // Meter reading 8 % high with a class B (±10 %) meter: ratio 1.08 ± 0.5 %, explained by the meter.
    for r in rows(&s, "polyhaven-venice-sunset", "exact") {
        let ratio = r["clipped_ratio"].as_f64().unwrap();
        assert!((ratio / 1.08 - 1.0).abs() < 0.005, "meter ratio {ratio}");
        assert!(flag_names(r).contains(&"meter_precision".to_string()));
        assert_eq!(r["verdict"], "pass");
    }
    // Per-pixel cos⁴θ vignetting (truth.json: cos4_vignetting): the ratio map's radial trend is
    // flagged and the corners' 1/cos⁴ ≈ 3.3× pushes the ratio far past tier C. Its value is
    // asserted against the independent truth in the next test (with why truth.json's 1.517
    // differs by −0.9 %: the border pixels).
    assert!(truth("vignetting-cos4")["faults"]["cos4_vignetting"].as_bool().unwrap());
    for r in rows(&s, "vignetting-cos4", "exact") {
        assert!(flag_names(r).contains(&"nd_flat_field".to_string()), "{:?}", flag_names(r));
        assert_eq!(r["verdict"], "fail");
    }
    // Flare adds H_f to every raw pixel: the raw frame is brighter, ratio below 1 by the flare's
    // share of the signal (truth.json's expected ratio, noise-free) within 0.5 %.
    let t = truth("flare");
    for r in rows(&s, "flare", "exact") {
        let frame = r["frame"].as_u64().unwrap() as usize;
        let expected = t["frames"][frame]["expected_clipped_ratio"].as_f64().unwrap();
        let ratio = r["clipped_ratio"].as_f64().unwrap();
        assert!(expected < 1.0 && (ratio / expected - 1.0).abs() < 0.005, "flare ratio {ratio} vs truth {expected}");
    }
    // A clean simulated frame of a real HDRI: tier A.
    for r in rows(&s, "polyhaven-royal-esplanade", "exact") {
        assert_eq!(r["tier"], "A", "{r}");
    }
    // lagarde2016 is biased low by ~1/h (h = 512 here): its calibration scale is larger, so its
    // ratio on the clean capture is higher than exact's by about 1/512.
    let ex = rows(&s, "clean-overcast", "exact")[0]["clipped_ratio"].as_f64().unwrap();
    let lg = rows(&s, "clean-overcast", "lagarde2016")[0]["clipped_ratio"].as_f64().unwrap();
    assert!(lg > ex && (lg / ex - 1.0) < 4.0 / 512.0, "exact {ex} lagarde {lg}");
}

fn crosscheck_truth(capture: &str) -> Value {
    common::verified_crosscheck_truth(&dataset().join(capture))
}

/// Every row of every capture (both methods, every frame) against the independent route, on
/// every column its truth holds.
///
/// Tolerances, each 10× the worst disagreement measured on 2026-12-17 (44 rows; both routes
/// read the same f32 pixels and raw samples and differ in how the panorama is resampled, 4×4
/// bilinear supersampling in numpy against luxcheck's render):
/// * clipped ratio: 1.7e-4 relative (measured 1.74e-5, clean-overcast frame 0 exact; ~1e-7 on
///   most captures). Until then it was 0.3 %, 170× the disagreement.
/// * log2 median: 3.4e-4 stops (measured 3.4e-5); log2 mean: 4.8e-3 stops (measured 4.8e-4,
///   polyhaven-venice-sunset frame 1: the mean weighs the few sun-adjacent pixels where the two
///   resamplers differ most).
/// * saturated fractions: measured equal on every row; one pixel of the frame's valid pixels is
///   allowed, as a last-bit difference in a pixel at the saturation level flips it.
/// * 0.2 % against the analytic fault model (the ratio the faults truth.json declares imply,
///   noise-free, computed by the script from its own prediction) where one exists: shot and
///   read noise, DN quantisation and the simulated camera sampling each CFA site at its own
///   position (the model uses superpixel centres) move the measured ratio by ≤ 0.08 % here.
///   This is the check that vignetting-cos4 (1.5039) is right and truth.json's 1.5170 is not
///   the number to compare with: truth.json sums every pixel, the harness (docs/reference/method.md §2)
///   leaves out the frame's outer border, where cos⁴θ is smallest; over the same pixels the
///   analytic cos⁴ model gives 1.50397 (frame 0) and 1.50191 (frame 1).
#[test]
fn every_default_capture_row_matches_the_independent_truth_on_every_column_it_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run_to(tmp.path(), &[dataset().to_str().unwrap(), "--no-explain", "--no-plots"]);
    assert_eq!(code, 1, "{stderr}");
    let mut captures: Vec<String> = std::fs::read_dir(dataset())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("capture.toml").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    captures.sort();
    assert!(captures.len() >= 8, "{captures:?}");
    let mut checked = 0;
    let mut failures = Vec::new();
    for cap in &captures {
        let t = crosscheck_truth(cap);
        let entry = t["captures"].as_array().unwrap().iter().find(|c| c["id"] == cap.as_str()).unwrap_or_else(|| panic!("{cap}: not in its truth_crosscheck.json"));
        for method in ["exact", "lagarde2016"] {
            let rs = rows(&s, cap, method);
            assert_eq!(rs.len(), entry["frames"].as_array().unwrap().len(), "{cap} {method}: rows vs truth frames");
            for r in rs {
                let frame = r["frame"].as_u64().unwrap() as usize;
                let want = &entry["frames"][frame]["methods"][method];
                let got = r["clipped_ratio"].as_f64().unwrap_or_else(|| panic!("{cap} {frame} {method}: no ratio: {r}"));
                let independent = want["clipped_ratio"].as_f64().unwrap();
                if (got / independent - 1.0).abs() > 1.7e-4 {
                    failures.push(format!("{cap} frame {frame} {method}: {got} vs independent {independent}"));
                }
                let one_pixel = 1.0 / want["n_valid"].as_f64().unwrap_or_else(|| panic!("{cap} {frame} {method}: truth has no n_valid"));
                for (column, tolerance) in [("log2_median", 3.4e-4), ("log2_mean", 4.8e-3), ("frac_sat_pred", one_pixel), ("frac_sat_raw", one_pixel)] {
                    let expected = want[column].as_f64();
                    let measured = r[column].as_f64();
                    match (expected, measured) {
                        (Some(e), Some(m)) if (m - e).abs() <= tolerance => {}
                        // Both undefined (no pixel unsaturated in both frames: sun-clipped's
                        // log2), which summary.json writes as "NaN".
                        (None, None) if r[column] == "NaN" => {}
                        _ => failures.push(format!("{cap} frame {frame} {method} {column}: {} vs independent {} (tolerance {tolerance:e})", r[column], want[column])),
                    }
                }
                if let Some(model) = want["fault_model_ratio"].as_f64() {
                    if (got / model - 1.0).abs() > 2e-3 {
                        failures.push(format!("{cap} frame {frame} {method}: {got} vs fault model {model}"));
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    assert_eq!(checked, s["rows"].as_array().unwrap().len(), "every row checked");
}

#[test]
fn csv_and_json_have_the_documented_schema_and_the_html_its_sections() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, s, _) = run_to(tmp.path(), &[dataset().join("bias-1.14").to_str().unwrap(), dataset().join("clean-overcast").to_str().unwrap()]);
    let csv_text = std::fs::read_to_string(tmp.path().join("results.csv")).unwrap();
    let header: Vec<&str> = csv_text.lines().next().unwrap().split(',').collect();
    for col in [
        "capture_id", "hdri", "raw", "lux_measured", "ev_lagarde2016", "ev_exact", "scale", "f_number", "exposure_time", "iso",
        "nd_stops", "q", "convention", "clipped_ratio", "log2_mean", "log2_median", "log2_p05", "log2_p95", "ci_low", "ci_high",
        "frac_sat_pred", "frac_sat_raw", "tier", "verdict", "flags", "seconds",
    ] {
        assert!(header.contains(&col), "results.csv lacks column {col}: {header:?}");
    }
    assert_eq!(csv_text.lines().count(), 1 + s["rows"].as_array().unwrap().len());
    for key in ["tool", "started", "seconds", "inputs", "parameters", "counts", "rows"] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    let html = std::fs::read_to_string(tmp.path().join("report.html")).unwrap();
    assert!(html.contains("id=\"c-bias-1_14\"") && html.contains("id=\"c-clean-overcast\""));
    // Failures first: the failing capture's section comes before the passing one.
    assert!(html.find("id=\"c-bias-1_14\"").unwrap() < html.find("id=\"c-clean-overcast\"").unwrap());
    // Images are inlined (self-contained) and every flag is explained.
    assert!(html.matches("data:image/png;base64,").count() >= 2 * 3 + 2);
    assert!(html.contains("lens_defaults_used</b>:"));
    for plot in s["rows"][0]["plots"].as_array().unwrap() {
        assert!(tmp.path().join(plot.as_str().unwrap()).is_file(), "missing plot {plot}");
    }
}

/// Copies one capture folder of the dataset into `dest`.
fn copy_capture(name: &str, dest: &Path) {
    let src = dataset().join(name);
    std::fs::create_dir_all(dest.join("frames")).unwrap();
    for entry in walk(&src) {
        let rel = entry.strip_prefix(&src).unwrap();
        std::fs::copy(&entry, dest.join(rel)).unwrap();
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn a_bad_manifest_and_an_undecodable_raw_become_failed_rows_and_the_run_goes_on() {
    let input = tempfile::tempdir().unwrap();
    copy_capture("clean-overcast", &input.path().join("good"));
    // A manifest with an unknown key.
    copy_capture("clean-overcast", &input.path().join("bad-key"));
    let m = input.path().join("bad-key/capture.toml");
    let text = std::fs::read_to_string(&m).unwrap().replace("id = \"clean-overcast\"", "id = \"bad-key\"\nshutter_angle = 180");
    std::fs::write(&m, text).unwrap();
    // A capture whose first raw frame is truncated.
    copy_capture("clean-overcast", &input.path().join("truncated"));
    let m = input.path().join("truncated/capture.toml");
    std::fs::write(&m, std::fs::read_to_string(&m).unwrap().replace("id = \"clean-overcast\"", "id = \"truncated\"")).unwrap();
    let dng = input.path().join("truncated/frames/frame_00.dng");
    let bytes = std::fs::read(&dng).unwrap();
    std::fs::write(&dng, &bytes[..bytes.len() / 3]).unwrap();

    let out = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run_to(out.path(), &[input.path().to_str().unwrap()]);
    assert_eq!(code, 2, "bad input must exit 2: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let all = s["rows"].as_array().unwrap();
    let bad: Vec<_> = all.iter().filter(|r| r["capture_id"] == "bad-key").collect();
    assert_eq!(bad.len(), 1);
    let err = bad[0]["error"].as_str().unwrap();
    assert!(err.contains("shutter_angle") && err.contains("capture.toml"), "{err}");
    let trunc: Vec<_> = all.iter().filter(|r| r["capture_id"] == "truncated").collect();
    let failed: Vec<_> = trunc.iter().filter(|r| r["verdict"] == "error").collect();
    assert_eq!(failed.len(), 1, "{trunc:?}");
    assert!(failed[0]["error"].as_str().unwrap().contains("frame_00.dng"), "{}", failed[0]["error"]);
    // Its other frame, and the good capture, were still checked.
    assert!(trunc.iter().any(|r| r["verdict"] == "pass"));
    assert!(all.iter().filter(|r| r["capture_id"] == "clean-overcast").all(|r| r["verdict"] == "pass"));
}

#[test]
fn compare_gates_regressions_and_shards_merge_into_the_full_run() {
    let full = tempfile::tempdir().unwrap();
    let ds = dataset();
    let ds = ds.to_str().unwrap();
    run_to(full.path(), &[ds, "--no-plots"]);
    // The committed baseline of the default dataset still holds.
    let baseline = root().join("reports/baselines/default");
    let (code, stdout, stderr) = run_luxcheck(["compare", baseline.to_str().unwrap(), full.path().to_str().unwrap()]);
    assert_eq!(code, 0, "default dataset moved against the committed baseline:\n{stdout}{stderr}");

    // A perturbed result (ratio +1 %) is caught, named, and fails the gate.
    let perturbed = tempfile::tempdir().unwrap();
    let mut s: Value = serde_json::from_str(&std::fs::read_to_string(full.path().join("summary.json")).unwrap()).unwrap();
    let r = &mut s["rows"][0];
    let id = r["capture_id"].as_str().unwrap().to_string();
    r["clipped_ratio"] = Value::from(r["clipped_ratio"].as_f64().unwrap() * 1.01);
    std::fs::write(perturbed.path().join("summary.json"), s.to_string()).unwrap();
    let (code, stdout, _) = run_luxcheck(["compare", full.path().to_str().unwrap(), perturbed.path().to_str().unwrap()]);
    assert_eq!(code, 1, "{stdout}");
    assert!(stdout.contains(&id) && stdout.contains("clipped_ratio"), "{stdout}");
    // A disappeared row fails too.
    s["rows"].as_array_mut().unwrap().pop();
    std::fs::write(perturbed.path().join("summary.json"), s.to_string()).unwrap();
    let (code, stdout, _) = run_luxcheck(["compare", full.path().to_str().unwrap(), perturbed.path().to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(stdout.contains("disappeared"), "{stdout}");

    // Shards 0/2 and 1/2 are disjoint, together complete, and merge into the full run.
    let (a, b, merged) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run_to(a.path(), &[ds, "--no-plots", "--shard", "0/2"]);
    run_to(b.path(), &[ds, "--no-plots", "--shard", "1/2"]);
    let (_, _, stderr) = run_luxcheck(["merge-results", a.path().to_str().unwrap(), b.path().to_str().unwrap(), "-o", merged.path().to_str().unwrap()]);
    assert!(merged.path().join("report.html").is_file(), "{stderr}");
    let (code, stdout, _) = run_luxcheck(["compare", full.path().to_str().unwrap(), merged.path().to_str().unwrap(), "--tolerance", "0", "--abs-tolerance", "0"]);
    assert_eq!(code, 0, "{stdout}");
}

#[test]
#[should_panic(expected = "SHA-256 differs")]
fn a_truth_file_is_refused_for_a_frame_it_was_not_computed_from() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = tmp.path();
    copy_capture("flare", cap);
    let raw = cap.join("frames/frame_01.dng");
    let mut bytes = std::fs::read(&raw).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&raw, bytes).unwrap();
    common::verified_crosscheck_truth(cap);
}

/// The columns the verdict is computed from (tier = worse of the clipped ratio's and the
/// unclipped scale's) and the statistics beside them: none may depend on whether the
/// explanation stage ran (issue 23 item 5).
const VERDICT_INPUTS: &[&str] = &[
    "clipped_ratio", "clipped_ratio_bound", "ci_low", "ci_high", "log2_mean", "log2_median", "log2_mad", "log2_p05", "log2_p95",
    "frac_sat_pred", "frac_sat_raw", "scale_unclipped", "scale_unclipped_ci_low", "scale_unclipped_ci_high", "scale_unclipped_method", "tier", "verdict",
];

#[test]
fn no_explain_and_the_default_agree_exactly_on_every_verdict_input() {
    // Exactly, not within a tolerance: both runs estimate every one of these columns with the
    // same code on the same pixels and seeds. Before the fix, scale_unclipped was M0's with the
    // stage and the tile median without it: vignetting-cos4 frame 0 read 1.5683 against 1.5105.
    let ds = dataset();
    let (with, without) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (_, a, _) = run_to(with.path(), &[ds.to_str().unwrap(), "--no-plots"]);
    let (_, b, _) = run_to(without.path(), &[ds.to_str().unwrap(), "--no-plots", "--no-explain"]);
    let key = |r: &Value| format!("{} f{} {}", r["capture_id"], r["frame"], r["method"]);
    let (ra, rb) = (a["rows"].as_array().unwrap(), b["rows"].as_array().unwrap());
    assert_eq!(ra.len(), rb.len());
    assert!(ra.len() >= 40, "{} rows", ra.len());
    for r in ra {
        let other = rb.iter().find(|o| key(o) == key(r)).unwrap_or_else(|| panic!("{} missing under --no-explain", key(r)));
        assert!(other["explain"].is_null(), "{}: --no-explain still explained", key(r));
        for col in VERDICT_INPUTS {
            assert_eq!(r[*col], other[*col], "{} {col}: {} with the explanation, {} without", key(r), r[*col], other[*col]);
        }
    }
}

#[test]
fn run_errors_name_the_problem() {
    let (code, _, stderr) = run_luxcheck(["run", "/nonexistent/folder"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("/nonexistent/folder"), "{stderr}");
    let (code, _, stderr) = run_luxcheck(["run", "--shard", "3/2"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("0 ≤ I < N"), "{stderr}");
}

#[test]
fn a_bracket_in_the_manifest_is_merged_before_calibration() {
    // Three linear float frames of the clean capture's scene, exposed 1/400, 1/100, 1/25 s and
    // clipped at 1.0 as a sensor would; the manifest names them as a bracket instead of the HDRI.
    // Merging recovers the scene up to a constant, which calibration removes, so the capture
    // must check exactly as with its HDRI: ratio 1 within the noise (0.5 %).
    let input = tempfile::tempdir().unwrap();
    let dir = input.path().join("bracketed");
    copy_capture("clean-overcast", &dir);
    let scene = luxcheck::image::read_image(&dir.join("scene.exr")).unwrap();
    let max = scene.pixels.iter().copied().fold(0.0f32, f32::max) as f64;
    let times = [1.0 / 400.0, 1.0 / 100.0, 1.0 / 25.0];
    let k = 0.5 / (max * times[1]);
    let mut names = Vec::new();
    for (i, t) in times.iter().enumerate() {
        let mut frame = scene.clone();
        frame.pixels.mapv_inplace(|v| ((v as f64 * k * t).min(1.0)) as f32);
        let name = format!("bracket_{i}.exr");
        luxcheck::image::write_exr(&dir.join(&name), &frame, luxcheck::image::ExrSample::Float).unwrap();
        names.push(format!("\"{name}\""));
    }
    std::fs::remove_file(dir.join("scene.exr")).unwrap();
    let m = dir.join("capture.toml");
    let bracket = format!(
        "bracket = {{ frames = [{}], mode = \"compat\", f_number = [8.0], iso = [100.0], exposure_time = [{}, {}, {}] }}",
        names.join(", "),
        times[0],
        times[1],
        times[2]
    );
    let text = std::fs::read_to_string(&m).unwrap().replace("hdri = \"scene.exr\"", &bracket).replace("id = \"clean-overcast\"", "id = \"bracketed\"");
    std::fs::write(&m, text).unwrap();

    let out = tempfile::tempdir().unwrap();
    let (code, s, stderr) = run_to(out.path(), &[dir.to_str().unwrap(), "--no-plots", "--no-explain"]);
    assert_eq!(code, 0, "{stderr}\n{s}");
    for r in rows(&s, "bracketed", "exact") {
        let ratio = r["clipped_ratio"].as_f64().unwrap();
        assert!((ratio - 1.0).abs() < 0.005, "bracketed ratio {ratio}");
        assert!(r["hdri"].as_str().unwrap().starts_with("bracket of 3 frames"), "{}", r["hdri"]);
    }
}
