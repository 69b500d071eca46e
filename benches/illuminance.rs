//! Upper-hemisphere illuminance of an 8192×4096 RGB f32 panorama (402 MB), both methods,
//! against memory-bandwidth baselines measured in the same run: a plain f64-accumulated sum
//! of the same buffer (all rows, and the upper-half rows the integrators actually read),
//! parallel over rows like the integrators.
//!
//! Run: `cargo bench --bench illuminance` (release). Ratios are in docs/validation/foundation.md.

use criterion::{black_box, criterion_group, Criterion, Throughput};
use luxcheck::photometry::hemisphere::upper_hemisphere_illuminance;
use luxcheck::photometry::{Colourspace, IlluminanceMethod};
use ndarray::Array3;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

const HEIGHT: usize = 4096;
const WIDTH: usize = 8192;

fn panorama() -> Array3<f32> {
    // Seeded log-normal-ish values (exp of uniform), generated in parallel per row.
    let mut data = vec![0f32; HEIGHT * WIDTH * 3];
    data.par_chunks_mut(WIDTH * 3).enumerate().for_each(|(row, chunk)| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(row as u64);
        for v in chunk {
            *v = (rng.gen::<f32>() * 6.0 - 3.0).exp();
        }
    });
    Array3::from_shape_vec((HEIGHT, WIDTH, 3), data).unwrap()
}

/// The bandwidth baseline: Σ of `rows` of the buffer as f64, rows in parallel, with 32
/// independent accumulators so the f32→f64 adds never wait on each other and the loop runs
/// at memory speed (no weights, no channels: the least work a sum of this buffer can do).
fn baseline_sum(data: &[f32], rows: usize) -> f64 {
    const LANES: usize = 32;
    data[..rows * WIDTH * 3]
        .par_chunks(WIDTH * 3)
        .map(|row| {
            let mut acc = [0f64; LANES];
            let chunks = row.chunks_exact(LANES);
            let tail: f64 = chunks.remainder().iter().map(|&v| v as f64).sum();
            for c in chunks {
                for (a, &v) in acc.iter_mut().zip(c) {
                    *a += v as f64;
                }
            }
            acc.iter().sum::<f64>() + tail
        })
        .sum()
}

fn bench(c: &mut Criterion) {
    let pano = panorama();
    let data = pano.as_slice().unwrap();
    let weights = Colourspace::Srgb.luminance_weights();
    let mut group = c.benchmark_group("illuminance_8192x4096");
    group.sample_size(15);
    group.measurement_time(std::time::Duration::from_secs(6));
    group.throughput(Throughput::Bytes((data.len() * 4) as u64));
    group.bench_function("baseline_sum_all_rows", |b| {
        b.iter(|| baseline_sum(black_box(data), HEIGHT))
    });
    group.bench_function("baseline_sum_upper_half", |b| {
        b.iter(|| baseline_sum(black_box(data), HEIGHT / 2))
    });
    for method in [IlluminanceMethod::Lagarde2016, IlluminanceMethod::Exact] {
        group.bench_function(method.name(), |b| {
            b.iter(|| upper_hemisphere_illuminance(black_box(pano.view()), weights, method).unwrap())
        });
    }
    group.finish();
}

/// Interleaved min-of-N timings of the same four computations: on a shared machine, load
/// changes between criterion's consecutive benchmarks skew their ratios; alternating the
/// four and keeping each one's fastest round compares them under the same conditions.
fn interleaved_ratios(rounds: usize) {
    use std::time::Instant;
    let pano = panorama();
    let data = pano.as_slice().unwrap();
    let weights = Colourspace::Srgb.luminance_weights();
    let mut best = [f64::INFINITY; 4];
    for _ in 0..rounds {
        let runs: [&dyn Fn() -> f64; 4] = [
            &|| baseline_sum(data, HEIGHT),
            &|| baseline_sum(data, HEIGHT / 2),
            &|| upper_hemisphere_illuminance(pano.view(), weights, IlluminanceMethod::Lagarde2016).unwrap(),
            &|| upper_hemisphere_illuminance(pano.view(), weights, IlluminanceMethod::Exact).unwrap(),
        ];
        for (b, run) in best.iter_mut().zip(runs) {
            let t = Instant::now();
            black_box(run());
            *b = b.min(t.elapsed().as_secs_f64());
        }
    }
    let [all, upper, lagarde, exact] = best;
    println!(
        "interleaved best of {rounds} ({} threads), 8192x4096 RGB f32:",
        rayon::current_num_threads()
    );
    println!(
        "  baseline sum, all rows      {:8.2} ms  ({:.1} GB/s)",
        all * 1e3,
        (data.len() * 4) as f64 / all / 1e9
    );
    println!("  baseline sum, upper half    {:8.2} ms", upper * 1e3);
    for (name, t) in [("lagarde2016", lagarde), ("exact", exact)] {
        println!(
            "  {name:<12}                {:8.2} ms  = {:.2}x all-rows baseline, {:.2}x upper-half baseline",
            t * 1e3,
            t / all,
            t / upper
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    // `cargo bench` passes `--bench`; skip the extra pass when criterion lists or tests benches.
    let args: Vec<String> = std::env::args().collect();
    if !args.iter().any(|a| a == "--list" || a == "--test") {
        interleaved_ratios(15);
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
