//! CLI contract of `luxcheck illuminance`, `calibrate` and `expose`: `--json` prints exactly
//! one JSON object with the documented keys; bad input exits 2 with a message naming the
//! file (or flag) and the problem, and never a panic.

mod common;

use std::path::{Path, PathBuf};

use common::run_luxcheck;
use luxcheck::image::{read_image, write_exr, ExrSample, Image};
use luxcheck::photometry::hemisphere::upper_hemisphere_illuminance;
use luxcheck::photometry::{Colourspace, IlluminanceMethod};
use ndarray::Array3;
use serde_json::Value;

/// Parses stdout as exactly one JSON object (one line, nothing else).
fn one_json_object(stdout: &str) -> serde_json::Map<String, Value> {
    let trimmed = stdout.trim_end_matches('\n');
    assert!(!trimmed.contains('\n'), "more than one line on stdout: {stdout}");
    match serde_json::from_str::<Value>(trimmed) {
        Ok(Value::Object(map)) => map,
        other => panic!("stdout is not one JSON object: {other:?}\n{stdout}"),
    }
}

fn assert_keys(map: &serde_json::Map<String, Value>, keys: &[&str]) {
    for k in keys {
        assert!(map.contains_key(*k), "missing key `{k}` in {map:?}");
    }
}

fn num(map: &serde_json::Map<String, Value>, key: &str) -> f64 {
    map[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number: {map:?}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// A 2:1 panorama: sky L(j) = 1 + j, ground 0.5, written as a float EXR.
fn write_panorama(dir: &Path, name: &str, h: usize, w: usize) -> (PathBuf, Image) {
    let pixels = Array3::from_shape_fn((h, w, 3), |(j, k, c)| {
        if 2 * j < h {
            1.0 + j as f32 + 0.1 * c as f32 + 0.01 * k as f32
        } else {
            0.5
        }
    });
    let img = Image::new(pixels, Colourspace::Srgb);
    let path = dir.join(name);
    write_exr(&path, &img, ExrSample::Float).unwrap();
    (path, img)
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn illuminance_json_contract_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let (path, img) = write_panorama(dir.path(), "pano.exr", 16, 32);
    let (code, out, err) = run_luxcheck(["illuminance", &s(&path), "--json"]);
    assert_eq!(code, 0, "{err}");
    let map = one_json_object(&out);
    assert_keys(
        &map,
        &["file", "method", "colourspace", "width", "height", "illuminance_lux"],
    );
    assert_eq!(map["method"], "exact");
    assert_eq!(map["colourspace"], "sRGB");
    assert_eq!((map["width"].as_u64(), map["height"].as_u64()), (Some(32), Some(16)));
    // The library computes the same f64 from the same pixels; JSON numbers round-trip f64 exactly.
    let expected = upper_hemisphere_illuminance(
        img.pixels.view(),
        Colourspace::Srgb.luminance_weights(),
        IlluminanceMethod::Exact,
    )
    .unwrap();
    assert_eq!(num(&map, "illuminance_lux"), expected);

    // --colourspace overrides the file, case-insensitively, and changes the weights.
    for (flag, cs) in [("acescg", Colourspace::AcesCg), ("itu-r bt.2020", Colourspace::Bt2020)] {
        let (code, out, _) = run_luxcheck(["--json", "illuminance", &s(&path), "--colourspace", flag]);
        assert_eq!(code, 0);
        let map = one_json_object(&out);
        assert_eq!(map["colourspace"], cs.name());
        let expected =
            upper_hemisphere_illuminance(img.pixels.view(), cs.luminance_weights(), IlluminanceMethod::Exact).unwrap();
        assert_eq!(num(&map, "illuminance_lux"), expected);
    }

    // Human output is text, not JSON, and names the file.
    let (code, out, _) = run_luxcheck(["illuminance", &s(&path), "--method", "lagarde2016"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("pano.exr") && out.contains("lagarde2016") && out.contains("lx"),
        "{out}"
    );
    assert!(serde_json::from_str::<Value>(out.trim()).is_err());
}

#[test]
fn illuminance_of_real_hdris_matches_colour_hdri_through_the_cli() {
    // Same oracle as tests/oracle.rs, through the binary: 1e-9 relative.
    let Some(data) = common::shared_data_or_skip("illuminance_of_real_hdris_matches_colour_hdri_through_the_cli")
    else {
        return;
    };
    let oracle: Value = serde_json::from_str(
        &std::fs::read_to_string(common::root().join("tests/fixtures/colour_hdri_reference.json")).unwrap(),
    )
    .unwrap();
    for case in oracle["hemisphere_real"].as_array().unwrap().iter().take(3) {
        let file = data.join(case["file"].as_str().unwrap());
        for method in ["lagarde2016", "exact"] {
            let (code, out, err) = run_luxcheck(["--json", "illuminance", &s(&file), "--method", method]);
            assert_eq!(code, 0, "{err}");
            let got = num(&one_json_object(&out), "illuminance_lux");
            assert!(
                rel(got, case[method].as_f64().unwrap()) < 1e-9,
                "{file:?} {method}: {got}"
            );
        }
    }
}

#[test]
fn calibrate_writes_absolute_luminance_exr_with_its_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = write_panorama(dir.path(), "studio.exr", 32, 64);
    let (code, out, err) = run_luxcheck(["calibrate", &s(&path), "--lux", "12000", "--json"]);
    assert_eq!(code, 0, "{err}");
    let map = one_json_object(&out);
    assert_keys(
        &map,
        &[
            "file",
            "output",
            "method",
            "illuminance_before_lux",
            "lux",
            "scale",
            "colourspace",
        ],
    );
    let output = PathBuf::from(map["output"].as_str().unwrap());
    assert_eq!(output, dir.path().join("studio.calibrated.exr"));
    assert_eq!(num(&map, "lux"), 12000.0);
    assert_eq!(num(&map, "scale"), 12000.0 / num(&map, "illuminance_before_lux"));

    let calibrated = read_image(&output).unwrap();
    // The written pixels are the input's × scale, rounded once to f32: their illuminance
    // equals the meter reading to f32 rounding (1.2e-7).
    let e = upper_hemisphere_illuminance(
        calibrated.pixels.view(),
        Colourspace::Srgb.luminance_weights(),
        IlluminanceMethod::Exact,
    )
    .unwrap();
    assert!(rel(e, 12000.0) < 1.2e-7, "{e}");
    let a = &calibrated.attributes;
    assert_eq!(a["luxcheck:method"], "exact");
    assert_eq!(a["luxcheck:lux"].parse::<f64>().unwrap(), 12000.0);
    assert_eq!(a["luxcheck:scale"].parse::<f64>().unwrap(), num(&map, "scale"));
    assert_eq!(
        a["luxcheck:illuminance_before"].parse::<f64>().unwrap(),
        num(&map, "illuminance_before_lux")
    );
    assert_eq!(a["luxcheck:colourspace"], "sRGB");
    assert!(a["luxcheck:source_file"].ends_with("studio.exr"));
    assert_eq!(a["luxcheck:version"], env!("CARGO_PKG_VERSION"));

    // -o, --half, --method, --colourspace.
    let out_half = dir.path().join("half.exr");
    let (code, out, err) = run_luxcheck([
        "--json",
        "calibrate",
        &s(&path),
        "--lux",
        "500",
        "-o",
        &s(&out_half),
        "--half",
        "--method",
        "lagarde2016",
        "--colourspace",
        "ACEScg",
        "--compression",
        "PIZ",
    ]);
    assert_eq!(code, 0, "{err}");
    let map = one_json_object(&out);
    assert_eq!(map["method"], "lagarde2016");
    assert_eq!(map["compression"], "piz");
    assert_eq!(map["sample"], "half");
    let header = &exr::meta::MetaData::read_from_file(&out_half, true).unwrap().headers[0];
    assert_eq!(header.compression, exr::meta::attribute::Compression::PIZ);
    assert_eq!(map["colourspace"], "ACEScg");
    let back = read_image(&out_half).unwrap();
    assert_eq!(back.colourspace, Colourspace::AcesCg);
    let e = upper_hemisphere_illuminance(
        back.pixels.view(),
        Colourspace::AcesCg.luminance_weights(),
        IlluminanceMethod::Lagarde2016,
    )
    .unwrap();
    // Half samples: ≤ 2⁻¹¹ relative rounding per pixel.
    assert!(rel(e, 500.0) < 5e-4, "{e}");
}

#[test]
fn expose_matches_the_colour_hdri_oracle_through_the_cli() {
    let oracle: Value = serde_json::from_str(
        &std::fs::read_to_string(common::root().join("tests/fixtures/colour_hdri_reference.json")).unwrap(),
    )
    .unwrap();
    for (n, case) in oracle["exposure"].as_array().unwrap().iter().enumerate() {
        let i = &case["input"];
        let f = |k: &str| i[k].as_f64().unwrap().to_string();
        let mut args = vec![
            "--json".to_string(),
            "expose".into(),
            "--luminance".into(),
            f("luminance"),
            "--f-number".into(),
            f("f_number"),
            "--exposure-time".into(),
            f("exposure_time"),
            "--iso".into(),
            f("iso"),
            "--focal-length-mm".into(),
            (i["focal_length_m"].as_f64().unwrap() * 1000.0).to_string(),
            "--flare-lx-s".into(),
            f("H_f"),
            "--transmission".into(),
            f("transmission"),
            "--vignetting".into(),
            f("vignetting"),
            "--off-axis-deg".into(),
            f("off_axis_deg"),
        ];
        match i.get("focus_distance_m") {
            Some(u) => args.extend(["--focus-distance-m".into(), u.as_f64().unwrap().to_string()]),
            None => args.extend(["--image-distance-m".into(), f("image_distance_m")]),
        }
        let (code, out, err) = run_luxcheck(&args);
        assert_eq!(code, 0, "case {n}: {err}");
        let map = one_json_object(&out);
        assert_keys(
            &map,
            &[
                "q",
                "image_distance_m",
                "focal_plane_exposure_lx_s",
                "normalised_exposure",
                "saturation_luminance_cd_m2",
                "ev100",
                "lagarde2014_scale",
                "average_luminance_cd_m2",
                "average_illuminance_lx",
                "convention",
            ],
        );
        for (key, oracle_key) in [
            ("q", "q"),
            ("focal_plane_exposure_lx_s", "focal_plane_exposure"),
            ("normalised_exposure", "normalised_exposure"),
            ("saturation_luminance_cd_m2", "saturation_luminance"),
            ("ev100", "ev100"),
            ("lagarde2014_scale", "lagarde2014_scale"),
            ("average_luminance_cd_m2", "average_luminance"),
            ("average_illuminance_lx", "average_illuminance"),
        ] {
            let (got, expected) = (num(&map, key), case[oracle_key].as_f64().unwrap());
            assert!(rel(got, expected) < 1e-9, "case {n} {key}: {got} vs {expected}");
        }
        assert!(rel(num(&map, "image_distance_m"), i["image_distance_m"].as_f64().unwrap()) < 1e-9);
        assert_eq!(map["convention"], "saturation_based_speed");
    }
}

#[test]
fn expose_accepts_fraction_exposure_times_and_defaults() {
    let base = [
        "--json",
        "expose",
        "--luminance",
        "4000",
        "--f-number",
        "8",
        "--iso",
        "400",
    ];
    let run = |t: &str| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(["--exposure-time", t]);
        let (code, out, err) = run_luxcheck(a);
        assert_eq!(code, 0, "{err}");
        one_json_object(&out)
    };
    let (fraction, decimal) = (run("1/250"), run("0.004"));
    assert_eq!(fraction, decimal);
    // Design notes: H_SBS(4000, 8, 1/250, ISO 400, defaults) = 0.8187288401008438.
    assert!(rel(num(&fraction, "normalised_exposure"), 0.8187288401008438) < 1e-12);
    assert!(rel(num(&fraction, "q"), 0.6515748344849076) < 1e-15);
}

/// Runs a command that must fail as bad input: exit 2, nothing on stdout, stderr one
/// `error:` message containing every needle, no panic or backtrace.
fn expect_bad_input(args: &[&str], needles: &[&str]) {
    let (code, out, err) = run_luxcheck(args);
    assert_eq!(code, 2, "{args:?}: exit {code}\nstdout: {out}\nstderr: {err}");
    assert!(out.is_empty(), "{args:?}: stdout not empty: {out}");
    assert!(err.starts_with("error:"), "{args:?}: {err}");
    let lower = err.to_lowercase();
    for needle in needles {
        assert!(
            lower.contains(&needle.to_lowercase()),
            "{args:?}: stderr lacks `{needle}`: {err}"
        );
    }
    for forbidden in ["panicked", "internal error", "backtrace"] {
        assert!(!lower.contains(forbidden), "{args:?}: {err}");
    }
}

#[test]
fn bad_image_files_exit_2_naming_the_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (good, _) = write_panorama(d, "good.exr", 8, 16);
    let exr = std::fs::read(&good).unwrap();
    let hdr = std::fs::read(common::root().join("tests/fixtures/flat_1x1.hdr")).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.exr", vec![], "empty"),
        ("garbage.exr", b"GARBAGE GARBAGE GARBAGE".to_vec(), "not an openexr"),
        ("truncated.exr", exr[..exr.len() / 2].to_vec(), "truncated"),
        ("empty.hdr", vec![], "empty"),
        ("garbage.hdr", b"#?RADIANCE\nnonsense".to_vec(), "radiance"),
        ("truncated.hdr", hdr[..hdr.len() - 3].to_vec(), "radiance"),
    ];
    for (name, bytes, problem) in &cases {
        let path = d.join(name);
        std::fs::write(&path, bytes).unwrap();
        expect_bad_input(&["illuminance", &s(&path)], &[name, problem]);
        expect_bad_input(&["--json", "calibrate", &s(&path), "--lux", "100"], &[name, problem]);
    }
    // NaN / infinite pixels (EXR written by OpenEXR, rows 2 and 5).
    let nan = common::root().join("tests/fixtures/exr/non_finite_float.exr");
    expect_bad_input(
        &["illuminance", &s(&nan)],
        &["non_finite_float.exr", "non-finite", "row 2"],
    );
    // Missing file, directory.
    expect_bad_input(&["illuminance", &s(&d.join("nope.exr"))], &["nope.exr", "no such file"]);
    expect_bad_input(&["illuminance", &s(d)], &[&s(d), "directory"]);
    // Nothing but the inputs is left behind by the failed calibrations.
    let left: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), cases.len() + 1, "{left:?}");
}

#[test]
fn bad_values_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (good, _) = write_panorama(d, "good.exr", 8, 16);
    let g = s(&good);
    for lux in ["0", "-5", "NaN", "inf"] {
        expect_bad_input(&["calibrate", &g, "--lux", lux], &["good.exr", "--lux", "positive"]);
    }
    // Black sky: illuminance 0 cannot be calibrated.
    let black = d.join("black.exr");
    write_exr(
        &black,
        &Image::new(Array3::zeros((8, 16, 3)), Colourspace::Srgb),
        ExrSample::Float,
    )
    .unwrap();
    expect_bad_input(
        &["calibrate", &s(&black), "--lux", "100"],
        &["black.exr", "illuminance is 0"],
    );
    // Not 2:1 with a method that needs it.
    let wide = d.join("wide.exr");
    write_exr(
        &wide,
        &Image::new(Array3::ones((8, 24, 3)), Colourspace::Srgb),
        ExrSample::Float,
    )
    .unwrap();
    expect_bad_input(
        &["illuminance", &s(&wide), "--method", "exact"],
        &["wide.exr", "width = 2 × height", "24×8"],
    );
    expect_bad_input(
        &["calibrate", &s(&wide), "--lux", "10"],
        &["wide.exr", "width = 2 × height"],
    );
    // Unknown colourspace, unknown method.
    expect_bad_input(
        &["illuminance", &g, "--colourspace", "CIE RGB"],
        &["good.exr", "unknown colourspace", "CIE RGB"],
    );
    expect_bad_input(&["illuminance", &g, "--method", "simpson"], &["--method", "simpson"]);
    // Output that would overwrite the input.
    expect_bad_input(&["calibrate", &g, "--lux", "10", "-o", &g], &["good.exr", "overwrite"]);
    // --half beyond half range: nothing written.
    let half_out = d.join("half.exr");
    expect_bad_input(
        &["calibrate", &g, "--lux", "1e9", "-o", &s(&half_out), "--half"],
        &["half.exr", "half-float range"],
    );
    assert!(!half_out.exists());
    // Lossy and unknown compressions are refused by name, before anything is read.
    expect_bad_input(
        &["calibrate", &g, "--lux", "10", "--compression", "b44"],
        &["--compression", "b44", "lossy", "none, rle, zips, zip, piz"],
    );
    expect_bad_input(&["develop", "missing.dng", "-o", "x.exr", "--compression", "lzw"], &["--compression", "unknown EXR compression"]);
}

#[test]
fn bad_expose_flags_exit_2_naming_the_flag() {
    let ok = [
        "expose",
        "--luminance",
        "100",
        "--f-number",
        "8",
        "--exposure-time",
        "1/125",
        "--iso",
        "100",
    ];
    let with = |flag: &str, value: &str| {
        let mut a: Vec<String> = ok.iter().map(|s| s.to_string()).collect();
        if let Some(i) = a.iter().position(|x| x == flag) {
            a[i + 1] = value.to_string();
        } else {
            a.extend([flag.to_string(), value.to_string()]);
        }
        a
    };
    for (flag, value) in [
        ("--f-number", "0"),
        ("--f-number", "-2"),
        ("--f-number", "nan"),
        ("--exposure-time", "0"),
        ("--exposure-time", "1/0"),
        ("--exposure-time", "-1/250"),
        ("--iso", "0"),
        ("--luminance", "-1"),
        ("--focal-length-mm", "0"),
        ("--transmission", "1.5"),
        ("--vignetting", "0"),
        ("--off-axis-deg", "90"),
        ("--flare-lx-s", "-0.1"),
        ("--image-distance-m", "0"),
        ("--focus-distance-m", "0.03"),
    ] {
        let args = with(flag, value);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        expect_bad_input(&refs, &[flag, "invalid"]);
    }
    // Focus and image distance are alternatives.
    let mut both: Vec<&str> = ok.to_vec();
    both.extend(["--focus-distance-m", "3", "--image-distance-m", "0.05"]);
    expect_bad_input(&both, &["--focus-distance-m", "--image-distance-m"]);
}
