//! Upper-hemisphere illuminance of an 8192×4096 RGB f32 panorama (402 MB), both methods,
//! against memory-bandwidth baselines measured in the same run: a plain f64-accumulated sum
//! of the same buffer (all rows, and the upper-half rows the integrators actually read),
//! parallel over rows like the integrators.
//!
//! Run: `cargo bench --bench illuminance` (release). Ratios are in docs/notes/foundation.md.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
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
    group.bench_function("baseline_sum_all_rows", |b| b.iter(|| baseline_sum(black_box(data), HEIGHT)));
    group.bench_function("baseline_sum_upper_half", |b| b.iter(|| baseline_sum(black_box(data), HEIGHT / 2)));
    for method in [IlluminanceMethod::Lagarde2016, IlluminanceMethod::Exact] {
        group.bench_function(method.name(), |b| {
            b.iter(|| upper_hemisphere_illuminance(black_box(pano.view()), weights, method).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
