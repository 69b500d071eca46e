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
