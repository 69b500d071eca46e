//! The measurement behind the EXR writer's deflate (issue 21 item 2): libdeflate against
//! zlib-rs at levels 1–9, on the ZIP blocks of real images.
//!
//! For each image (any format luxcheck reads), the 16-line ZIP blocks of its float samples are
//! laid out as the writer lays them out (per line B, G, R planes of little-endian f32) and run
//! through OpenEXR's predictor (`luxcheck::image::exr_write::zip_predictor`). Then, for each
//! deflater and level, every block is deflated in parallel (rayon, all cores), best wall time
//! of `--repeat` (default 3) with the process CPU time of that pass, and the total stored size
//! (a block is stored raw when deflate does not shrink it, as OpenEXR does). The predictor
//! runs once, outside the timing: it is the same for both deflaters.
//!
//! Prints one CSV row per image, deflater and level:
//! `image,deflater,level,raw_bytes,stored_bytes,ratio,wall_s,cpu_s,raw_mb_per_s_wall,raw_mb_per_s_cpu_core`.
//!
//! Run: `cargo run --release --example exr_deflate_levels -- IMAGE... [--repeat N]`.

use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;

fn main() -> anyhow::Result<()> {
    let mut repeat = 3usize;
    let mut images = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--repeat" {
            let n = args.next().ok_or_else(|| anyhow::anyhow!("--repeat: expected a count"))?;
            repeat = n.parse().map_err(|_| anyhow::anyhow!("--repeat {n}: expected a positive integer"))?;
        } else {
            images.push(PathBuf::from(arg));
        }
    }
    anyhow::ensure!(!images.is_empty(), "usage: exr_deflate_levels IMAGE... [--repeat N]");
    println!("image,deflater,level,raw_bytes,stored_bytes,ratio,wall_s,cpu_s,raw_mb_per_s_wall,raw_mb_per_s_cpu_core");
    for path in &images {
        let image = luxcheck::image::read_image(path)?;
        let blocks = predicted_zip_blocks(&image.pixels);
        let raw_bytes: usize = blocks.iter().map(Vec::len).sum();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        for deflater in [Deflater::ZlibRs, Deflater::Libdeflate] {
            for level in 1..=9 {
                let mut best: Option<(f64, f64, usize)> = None;
                for _ in 0..repeat.max(1) {
                    let (cpu0, t0) = (cpu_seconds(), Instant::now());
                    let stored = deflate_all(&blocks, deflater, level);
                    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
                    if best.map_or(true, |(w, _, _)| wall < w) {
                        best = Some((wall, cpu, stored));
                    }
                }
                let (wall, cpu, stored) = best.expect("at least one pass");
                let mb = raw_bytes as f64 / 1e6;
                println!(
                    "{name},{},{level},{raw_bytes},{stored},{:.4},{wall:.4},{cpu:.4},{:.1},{:.1}",
                    deflater.name(),
                    raw_bytes as f64 / stored as f64,
                    mb / wall,
                    mb / cpu
                );
                std::io::stdout().flush()?;
            }
        }
    }
    Ok(())
}

#[derive(Clone, Copy)]
enum Deflater {
    ZlibRs,
    Libdeflate,
}

impl Deflater {
    fn name(self) -> &'static str {
        match self {
            Deflater::ZlibRs => "zlib-rs",
            Deflater::Libdeflate => "libdeflate",
        }
    }
}

/// The predictor's output for every 16-line ZIP block of `pixels` as float samples.
fn predicted_zip_blocks(pixels: &ndarray::Array3<f32>) -> Vec<Vec<u8>> {
    let (height, width, _) = pixels.dim();
    let pixels = pixels.as_standard_layout();
    let flat = pixels.as_slice().expect("standard layout");
    (0..height.div_ceil(16))
        .into_par_iter()
        .map(|block| {
            let mut raw = Vec::with_capacity(16 * width * 12);
            for y in block * 16..(block * 16 + 16).min(height) {
                let row = &flat[y * width * 3..(y + 1) * width * 3];
                for component in [2, 1, 0] {
                    row.iter().skip(component).step_by(3).for_each(|v| raw.extend_from_slice(&v.to_le_bytes()));
                }
            }
            luxcheck::image::exr_write::zip_predictor(&raw)
        })
        .collect()
}

/// Deflates every block as a zlib stream in parallel; the total stored bytes.
fn deflate_all(blocks: &[Vec<u8>], deflater: Deflater, level: i32) -> usize {
    match deflater {
        Deflater::ZlibRs => blocks
            .par_iter()
            .map(|b| {
                let mut e = flate2::write::ZlibEncoder::new(Vec::with_capacity(b.len() / 2), flate2::Compression::new(level as u32));
                e.write_all(b).expect("Vec write");
                e.finish().expect("Vec write").len().min(b.len())
            })
            .sum(),
        Deflater::Libdeflate => blocks
            .par_iter()
            .map_init(
                || libdeflater::Compressor::new(libdeflater::CompressionLvl::new(level).expect("level 1..=9")),
                |c, b| {
                    let mut out = vec![0u8; c.zlib_compress_bound(b.len())];
                    c.zlib_compress(b, &mut out).expect("bound-sized output").min(b.len())
                },
            )
            .sum(),
    }
}

/// User + system CPU seconds of this process so far.
fn cpu_seconds() -> f64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a complete rusage into the pointer it is given.
    let usage = unsafe {
        libc::getrusage(libc::RUSAGE_SELF, usage.as_mut_ptr());
        usage.assume_init()
    };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}
