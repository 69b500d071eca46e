//! Decode + linearise + superpixel demosaic of a generated 24 MP DNG (6000 × 4000,
//! 14-bit, RGGB, a real-looking colour matrix and white balance), against rawpy/LibRaw on
//! the same file in the same run (issue 3 target: ≤ 300 ms).
//!
//!     cargo bench --bench raw_decode
//!
//! rawpy is timed through Python (`$LUXCHECK_PYTHON`, else `$LUXCHECK_VENV/bin/python`,
//! else `scripts/.venv/bin/python`, else `python3`); without rawpy only luxcheck is timed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use luxcheck::raw::{develop, write_dng, CfaPattern, Demosaic, DevelopOptions, DngFrame, Rational};
use rand::{Rng, SeedableRng};

const WIDTH: u32 = 6000;
const HEIGHT: u32 = 4000;

/// The 24 MP test frame, written once into `target/bench-raw/`.
fn test_dng() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("bench-raw");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("24mp-rggb-14bit.dng");
    if !path.exists() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
        // A smooth gradient plus noise, so values span the whole range like a real scene.
        let data = (0..WIDTH * HEIGHT)
            .map(|i| {
                let (r, c) = (i / WIDTH, i % WIDTH);
                let base = 512.0 + 15_000.0 * (c as f64 / WIDTH as f64) * (0.5 + 0.5 * r as f64 / HEIGHT as f64);
                (base + rng.gen_range(-64.0..64.0)).clamp(0.0, 16383.0) as u16
            })
            .collect();
        let mut f = DngFrame::linear_srgb_camera(WIDTH, HEIGHT, CfaPattern::Rggb, data, 512, 16383);
        f.color_matrix1 = [
            [0.6722, -0.0635, -0.0963],
            [-0.4287, 1.2460, 0.2028],
            [-0.0908, 0.2162, 0.5668],
        ];
        f.as_shot_neutral = [0.47, 1.0, 0.63];
        f.exposure.f_number = Some(Rational::new(8, 1));
        f.exposure.exposure_time = Some(Rational::new(1, 125));
        f.exposure.iso = Some(100);
        write_dng(&path, &f).unwrap();
    }
    path
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("LUXCHECK_PYTHON") {
        return p.into();
    }
    let venv = std::env::var_os("LUXCHECK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/.venv"));
    let p = venv.join("bin/python");
    if p.exists() {
        p
    } else {
        "python3".into()
    }
}

/// Median seconds of rawpy (decode only; decode + half-size linear postprocess) on `path`.
fn rawpy_times(path: &Path) -> Option<(f64, f64)> {
    let script = r#"
import sys, time, statistics, rawpy
p = sys.argv[1]
def decode():
    with rawpy.imread(p) as r:
        r.raw_image_visible.copy()
def develop():
    with rawpy.imread(p) as r:
        r.postprocess(gamma=(1, 1), no_auto_bright=True, output_bps=16, use_camera_wb=True, user_flip=0,
                      adjust_maximum_thr=0, half_size=True, output_color=rawpy.ColorSpace.sRGB)
for f in (decode, develop):
    f()
    ts = []
    for _ in range(7):
        t = time.perf_counter(); f(); ts.append(time.perf_counter() - t)
    print(statistics.median(ts))
"#;
    let out = Command::new(python()).arg("-c").arg(script).arg(path).output().ok()?;
    if !out.status.success() {
        eprintln!(
            "rawpy unavailable: {}",
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        );
        return None;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<f64> = text.lines().filter_map(|l| l.trim().parse().ok()).collect();
    (v.len() == 2).then(|| (v[0], v[1]))
}

fn median_time(mut f: impl FnMut()) -> f64 {
    f();
    let mut ts: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    ts.sort_by(|a, b| a.total_cmp(b));
    ts[ts.len() / 2]
}

fn decode_bench(c: &mut Criterion) {
    let path = test_dng();
    let opts = DevelopOptions::default();
    let mut g = c.benchmark_group("raw_decode_24mp");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("develop_superpixel", |b| b.iter(|| develop(&path, &opts).unwrap()));
    g.bench_function("rawler_decode_only", |b| {
        b.iter(|| {
            let src = rawler::rawsource::RawSource::new(&path).unwrap();
            let d = rawler::get_decoder(&src).unwrap();
            d.raw_image(&src, &Default::default(), false).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, decode_bench);

fn main() {
    benches();
    criterion::Criterion::default().configure_from_args().final_summary();
    // Ratio against rawpy on the same file, measured now (medians of 7 runs each).
    let path = test_dng();
    let ours = median_time(|| {
        develop(&path, &DevelopOptions::default()).unwrap();
    });
    let bilinear = median_time(|| {
        develop(
            &path,
            &DevelopOptions {
                demosaic: Demosaic::Bilinear,
                ..Default::default()
            },
        )
        .unwrap();
    });
    println!(
        "luxcheck develop superpixel (24 MP): {:.1} ms (target ≤ 300 ms)",
        ours * 1e3
    );
    println!("luxcheck develop bilinear   (24 MP): {:.1} ms", bilinear * 1e3);
    match rawpy_times(&path) {
        Some((decode, half)) => {
            println!("rawpy imread + raw_image_visible:    {:.1} ms", decode * 1e3);
            println!("rawpy postprocess half_size linear:  {:.1} ms", half * 1e3);
            println!(
                "ratio luxcheck superpixel / rawpy half-size postprocess: {:.2}",
                ours / half
            );
        }
        None => println!("rawpy not timed (no Python with rawpy; set LUXCHECK_PYTHON)"),
    }
}
