//! The lens-profiled synthetic frames in datasets/lensfun-profiled, made by
//! `scripts/crosscheck_lensfun.py --make-capture` with lensfun's C library (lensfunpy), not by
//! luxcheck: the vignetting luxcheck computes for that lens and those settings must equal the
//! ratio of lensfun's vignetted frame to the clean one.

mod common;

use std::path::PathBuf;

use luxcheck::image::read_image;
use luxcheck::lens::Database;

#[test]
fn vignetting_of_the_profiled_frame_equals_lensfuns_vignetted_to_clean_ratio() {
    let dir = common::root().join("datasets").join("lensfun-profiled");
    let db_dir = std::env::var_os("LUXCHECK_LENSFUN_DB").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("/usr/share/lensfun/version_1"));
    if !db_dir.join("slr-nikon.xml").is_file() {
        common::skip("vignetting_of_the_profiled_frame_equals_lensfuns_vignetted_to_clean_ratio", &db_dir.join("slr-nikon.xml"));
        return;
    }
    let meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("lens.json")).unwrap()).unwrap();
    let num = |k: &str| meta[k].as_f64().unwrap_or_else(|| panic!("lens.json: {k}"));
    let db = Database::load_folder(&db_dir).unwrap();
    let lens = db
        .lenses()
        .iter()
        .find(|l| l.model == meta["lens_model"].as_str().unwrap() && (l.crop_factor - num("lens_crop_factor")).abs() < 1e-9)
        .expect("the frame's lens is in the database");
    let v = lens.vignetting_at(num("focal_length_mm"), num("f_number"), num("focus_distance_m")).expect("a vignetting profile");
    let clean = read_image(&dir.join("clean.exr")).unwrap();
    let vignetted = read_image(&dir.join("vignetted.exr")).unwrap();
    let (h, w, _) = clean.pixels.dim();
    assert_eq!((w, h), (num("width") as usize, num("height") as usize));
    let map = v.factor_map(w, h, num("camera_crop"));
    let mut worst = 0.0f64;
    for j in 0..h {
        for i in 0..w {
            for c in 0..3 {
                let ratio = vignetted.pixels[[j, i, c]] as f64 / clean.pixels[[j, i, c]] as f64;
                worst = worst.max((ratio / map[[j, i]] - 1.0).abs());
            }
        }
    }
    // Tolerance 1e-5 relative: lensfun computes the factor in float32 and steps it along each
    // row, so its own value drifts by up to ~1e-5 over a row (reproduced in Python,
    // docs/reference/lenses.md); measured 4.3e-6 on this 120-px frame (2026-12-17). The issue's
    // 1e-6 needs lensfun evaluated point by point, which this reference does not do.
    assert!(worst < 1e-5, "largest relative difference {worst:e}");
    // The profile is strong enough to matter: the corner falls off by more than tier A's 5 %.
    assert!(map[[0, 0]] < 0.95, "corner factor {}", map[[0, 0]]);
}

/// The default dataset's capture whose raw frames name a real lens in EXIF
/// (`datasets/default/lensfun-nikon-dx-18-55`, made by `scripts/crosscheck_lensfun.py
/// --make-default-capture`: `luxcheck synth` frames through an ideal lens, then distorted and
/// vignetted by lensfun's own C library with the AF-P DX 18-55mm's profile at 18 mm f/3.5 — a
/// corner falloff to 0.245, two stops).
fn profiled_capture() -> PathBuf {
    common::root().join("datasets").join("default").join("lensfun-nikon-dx-18-55")
}

fn run_profiled(extra: &[&str]) -> serde_json::Value {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let cap = profiled_capture();
    let mut args = vec!["run", "--quiet", "--bootstrap", "200", "--no-plots", "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.push(cap.to_str().unwrap());
    let (code, stdout, stderr) = common::run_luxcheck(&args);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap_or_else(|e| panic!("no summary.json ({e}, exit {code}): {stdout} {stderr}"));
    serde_json::from_str(&text).unwrap()
}

fn exact_rows(summary: &serde_json::Value) -> Vec<serde_json::Value> {
    let rows: Vec<_> = summary["rows"].as_array().unwrap().iter().filter(|r| r["method"] == "exact").cloned().collect();
    assert_eq!(rows.len(), 2, "two frames");
    rows
}

fn flags(row: &serde_json::Value) -> Vec<String> {
    row["flags"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap().to_string()).collect()
}

/// With lensfun's profile (found by the DNG's EXIF lens model in the installed database) the
/// prediction is vignetted and distorted as the frames were: tier A, and the ratio equals the
/// independent route's (truth_crosscheck.json: colour-hdri + rawpy + numpy, its view warped by
/// lensfun's C library) within 0.3 %, the default dataset's tolerance (tests/harness.rs).
/// Without the profile (a database folder that lacks the lens) the two-stop falloff is left in
/// the ratio map, the radial-trend flag (`nd_flat_field`: "an ND filter's flat-field error, or
/// lens falloff the constant-q model does not include", src/compare/flags.rs) is raised and the
/// explanation selects a model with a radial term.
#[test]
fn profiled_capture_passes_tier_a_with_its_lensfun_profile_and_is_flagged_radial_without() {
    let db_dir = std::env::var_os("LUXCHECK_LENSFUN_DB").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("/usr/share/lensfun/version_1"));
    if !db_dir.join("slr-nikon.xml").is_file() {
        common::skip("profiled_capture_passes_tier_a_with_its_lensfun_profile_and_is_flagged_radial_without", &db_dir.join("slr-nikon.xml"));
        return;
    }
    let truth = common::verified_crosscheck_truth(&profiled_capture());
    let frames = truth["captures"][0]["frames"].as_array().unwrap();

    let with = run_profiled(&["--lensfun-db", db_dir.to_str().unwrap()]);
    for r in exact_rows(&with) {
        let frame = r["frame"].as_u64().unwrap() as usize;
        assert_eq!(r["lens_profile_used"], "Nikon AF-P DX Nikkor 18-55mm f/3.5-5.6G VR", "{r}");
        assert_eq!(r["tier"], "A", "frame {frame}: {r}");
        let got = r["clipped_ratio"].as_f64().unwrap();
        let want = frames[frame]["methods"]["exact"]["clipped_ratio"].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 3e-3, "frame {frame}: ratio {got} vs independent {want}");
        assert!(!flags(&r).contains(&"nd_flat_field".to_string()), "frame {frame} flagged radial with the profile: {:?}", flags(&r));
    }

    // A database without this lens: one well-formed file holding a single other lens.
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("other.xml"),
        r#"<lensdatabase version="1"><lens><maker>Test</maker><model>Test 50mm f/2</model><mount>Test</mount><cropfactor>1</cropfactor></lens></lensdatabase>"#,
    )
    .unwrap();
    let without = run_profiled(&["--lensfun-db", tmp.path().to_str().unwrap()]);
    for r in exact_rows(&without) {
        let frame = r["frame"].as_u64().unwrap() as usize;
        assert!(r["lens_profile_used"].is_null(), "{r}");
        assert!(flags(&r).contains(&"nd_flat_field".to_string()), "frame {frame} not flagged radial: {:?}", flags(&r));
        assert_ne!(r["tier"], "A", "frame {frame}: a two-stop corner falloff cannot be tier A: {r}");
        // The explanation names the falloff too: its selected model has a radial term (cos⁴ or
        // ρ²), not the scale alone.
        let terms: Vec<&str> = r["explain"]["terms"].as_array().unwrap().iter().map(|t| t["term"].as_str().unwrap()).collect();
        assert!(terms.iter().any(|t| *t == "cos4" || *t == "radial"), "frame {frame}: explanation {} has no radial term: {terms:?}", r["explain"]["model"]);
    }
}
