//! Sweeps: the row-only evaluation agrees with integrating stored panoramas, the failure
//! marks follow their rules, and `luxcheck sweep --quick` writes its CSV, charts and findings.
mod common;

use std::f64::consts::PI;

use common::run_luxcheck;
use luxcheck::synth::scenes::{Scene, SunRendering};
use luxcheck::synth::sweep::{
    box_downsample, image_illuminance, row_only_illuminance, size_sweep, sun_scene, SweepConfig, SweepMethod,
};

#[test]
fn row_only_evaluation_matches_the_stored_panorama() {
    // The size sweep never stores big panoramas; at sizes where it can, the row-only E must
    // equal the E of the rendered f32 image for every method, to f32 storage rounding (1e-6;
    // the sun pixels are ~1e9 cd/m² rounded at 6e-8 relative each).
    for scene in [Scene::Gradient { a: 3.0, b: 2.0 }, sun_scene(0.5, 60.0)] {
        for h in [64usize, 256] {
            let sums = scene.row_sums(h, SunRendering::Coverage).unwrap();
            let img = scene.render(h).unwrap();
            for method in SweepMethod::STANDARD {
                let a = row_only_illuminance(&sums, method);
                let b = image_illuminance(&img.pixels, method).unwrap();
                assert!((a / b - 1.0).abs() < 1e-6, "{} h={h} {}: {a} vs {b}", scene.name(), method.name());
            }
        }
    }
}

#[test]
fn box_downsampling_averages_blocks() {
    let mut px = ndarray::Array3::<f32>::zeros((4, 8, 3));
    for ((j, k, c), v) in px.indexed_iter_mut() {
        *v = (j * 100 + k * 10 + c) as f32;
    }
    let small = box_downsample(&px, 2);
    assert_eq!(small.dim(), (2, 4, 3));
    // Block rows 2–3, columns 4–5, channel 1: mean of 241, 251, 341, 351 = 296.
    assert_eq!(small[[1, 2, 1]], 296.0);
}

#[test]
fn size_sweep_confirms_lagarde_bias_and_exactness() {
    // lagarde2016 on a uniform sky: error ≈ −1/h (design doc: −6.59 % at 16, −0.098 % at 1024);
    // exact: 0 to rounding (1e-13) at every size up to 16384 rows; failures are marked.
    let rows = size_sweep(&SweepConfig::quick()).unwrap();
    let get = |scene: &str, method: &str, h: usize| {
        rows.iter().find(|r| r.scene == scene && r.method == method && r.height == h).unwrap()
    };
    let r16 = get("uniform", "lagarde2016", 16);
    assert!((r16.relative_error - (2.934469165342605 / PI - 1.0)).abs() < 1e-9);
    assert!(r16.fails && r16.reason.contains("> 1 %"));
    let r1024 = get("uniform", "lagarde2016", 1024);
    assert!((r1024.relative_error - (3.138522225447401 / PI - 1.0)).abs() < 1e-9 && !r1024.fails);
    for h in [8usize, 16, 64, 256, 1024, 16384] {
        for scene in ["uniform", "gradient", "cie-overcast"] {
            let r = get(scene, "exact", h);
            assert!(r.relative_error.abs() < 1e-13 && !r.fails, "{scene} h={h}: {}", r.relative_error);
        }
    }
    // pixel_centre is the midpoint rule: error ≈ (π/h)²/6 on a uniform sky (Δθ/sin Δθ − 1).
    let r = get("uniform", "pixel_centre", 64);
    let dt = PI / 64.0;
    assert!((r.relative_error - (dt / dt.sin() - 1.0)).abs() < 1e-12);
    // A method that is exact on constant rows must never be flagged "not monotone".
    assert!(rows.iter().filter(|r| r.method == "exact").all(|r| !r.fails));
}

#[test]
fn sweep_cli_writes_csv_charts_and_findings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let (code, stdout, stderr) = run_luxcheck(["--json", "--quiet", "sweep", "--quick", "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(report["failures"].as_u64().unwrap() > 0, "lagarde2016 at h = 8 must fail");
    for f in ["stability.csv", "speed_accuracy.csv", "findings.md", "speed_vs_accuracy.png", "speed_vs_accuracy.svg", "error_vs_height_uniform.png", "error_vs_sun_size.svg"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let mut csv = csv::Reader::from_path(out.join("stability.csv")).unwrap();
    let headers = csv.headers().unwrap().clone();
    for h in ["sweep", "scene", "height", "method", "relative_error", "fails", "reason"] {
        assert!(headers.iter().any(|x| x == h), "missing column {h}");
    }
    let n = csv.records().count();
    assert_eq!(n as u64, report["stability_rows"].as_u64().unwrap());
    let findings = std::fs::read_to_string(out.join("findings.md")).unwrap();
    assert!(findings.contains("lagarde2016") && findings.contains("error × h"));
    let png = std::fs::read(out.join("speed_vs_accuracy.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}
