//! Response recovery and merge on colour-hdri's frobisher bracket (3 JPEGs, f/8, ISO 100,
//! 1/8 s, 1 s, 8 s), against colour-hdri 0.2.6's own stored results (`.npy`), which are an
//! independent oracle (numpy `lstsq` by SVD; our solver is a Schur complement + Cholesky with
//! iterative refinement). Reads `../shared/data`; skips when absent.

mod common;

use std::path::{Path, PathBuf};

use luxcheck::merge::debevec1997::{camera_response_functions_debevec1997, g_solve, log_exposure, samples_grossberg2003};
use luxcheck::merge::Weighting;
use luxcheck::raw::exif::read_exif_exposure;
use luxcheck::raw::ldr::{read_stored_frame, StoredPixels};

/// Minimal `.npy` reader for little-endian float64 C-order arrays (format 1.0 / 2.0).
fn read_npy_f64(path: &Path) -> (Vec<usize>, Vec<f64>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..6], b"\x93NUMPY", "{}: not an npy file", path.display());
    let (header_len, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
    };
    let header = std::str::from_utf8(&bytes[start..start + header_len]).unwrap();
    assert!(header.contains("'<f8'") && header.contains("'fortran_order': False"), "{header}");
    let shape_txt = header.split("'shape': (").nth(1).unwrap().split(')').next().unwrap();
    let shape: Vec<usize> = shape_txt.split(',').filter(|s| !s.trim().is_empty()).map(|s| s.trim().parse().unwrap()).collect();
    let data: Vec<f64> = bytes[start + header_len..].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(data.len(), shape.iter().product::<usize>());
    (shape, data)
}

fn frobisher(data: &Path) -> Vec<PathBuf> {
    let dir = data.join("brackets/frobisher/frobisher_001");
    ["IMG_2600.jpg", "IMG_2601.jpg", "IMG_2602.jpg"].iter().map(|f| dir.join(f)).collect()
}

/// B_j from each JPEG's EXIF (the frames are already in ascending exposure order).
fn log_exposures(paths: &[PathBuf]) -> Vec<f64> {
    paths
        .iter()
        .map(|p| {
            let e = read_exif_exposure(p).unwrap();
            log_exposure(e.f_number.unwrap().value(), e.exposure_time.unwrap().value(), e.iso.unwrap() as f64)
        })
        .collect()
}

/// Stored Grossberg samples as `[sample][channel][frame]`, shape (1000, frames, channels).
fn stored_samples(data: &Path) -> Vec<[Vec<usize>; 3]> {
    let (shape, v) = read_npy_f64(&data.join("brackets/frobisher/colour_hdri/sampling/test_samples_Grossberg2003.npy"));
    assert_eq!(shape, vec![1000, 3, 3]);
    (0..1000)
        .map(|k| [0, 1, 2].map(|c| (0..3).map(|j| v[k * 9 + j * 3 + c] as usize).collect()))
        .collect()
}

#[test]
fn exif_exposures_of_frobisher() {
    let Some(data) = common::shared_data_or_skip("exif_exposures_of_frobisher") else { return };
    let times: Vec<f64> = frobisher(&data).iter().map(|p| read_exif_exposure(p).unwrap().exposure_time.unwrap().value()).collect();
    assert_eq!(times, vec![0.125, 1.0, 8.0]); // SOURCES.md: 1/8 s, 1 s, 8 s
    let e = read_exif_exposure(&frobisher(&data)[0]).unwrap();
    assert_eq!((e.f_number.unwrap().value(), e.iso), (8.0, Some(100)));
}

/// g_solve fed colour-hdri's own stored samples must reproduce its stored g and lE.
/// Tolerance 1e-9 absolute (g spans about ±8 in ln units): both solvers reach the exact
/// least-squares solution to rounding; colour-hdri's own test allows 1e-3 for CI machines.
#[test]
fn g_solve_matches_colour_hdri_on_its_samples() {
    let Some(data) = common::shared_data_or_skip("g_solve_matches_colour_hdri_on_its_samples") else { return };
    let b = log_exposures(&frobisher(&data));
    let samples = stored_samples(&data);
    let cal = data.join("brackets/frobisher/colour_hdri/calibration");
    let mut worst_g: f64 = 0.0;
    let mut worst_le: f64 = 0.0;
    for c in 0..3 {
        let z: Vec<Vec<usize>> = samples.iter().map(|s| s[c].clone()).collect();
        let solved = g_solve(&z, &b, 30.0, Weighting::Debevec1997, 256).unwrap();
        let (_, g_ref) = read_npy_f64(&cal.join(format!("test_g_solve_g_{c}.npy")));
        let (_, le_ref) = read_npy_f64(&cal.join(format!("test_g_solve_lE_{c}.npy")));
        for (a, r) in solved.g.iter().zip(&g_ref) {
            worst_g = worst_g.max((a - r).abs());
        }
        for (a, r) in solved.log_exposure.iter().zip(&le_ref) {
            worst_le = worst_le.max((a - r).abs());
        }
    }
    eprintln!("g_solve vs colour-hdri (stored samples): worst |Δg| = {worst_g:.3e}, worst |ΔlE| = {worst_le:.3e}");
    assert!(worst_g < 1e-9 && worst_le < 1e-9, "worst |Δg| = {worst_g:e}, |ΔlE| = {worst_le:e}");
}

/// CRFs (g_solve → exp → degree-7 extrapolation → normalise) from the stored samples must
/// reproduce colour-hdri's stored CRFs; 1e-9 absolute on values in [0, 1].
#[test]
fn crfs_match_colour_hdri_on_its_samples() {
    let Some(data) = common::shared_data_or_skip("crfs_match_colour_hdri_on_its_samples") else { return };
    let b = log_exposures(&frobisher(&data));
    let crfs = camera_response_functions_debevec1997(&stored_samples(&data), &b, 30.0, Weighting::Debevec1997, 256).unwrap();
    let (shape, reference) = read_npy_f64(&data.join("brackets/frobisher/colour_hdri/calibration/test_camera_response_function_Debevec1997_crfs.npy"));
    assert_eq!(shape, vec![256, 3]);
    let worst = crfs.values.iter().flatten().zip(&reference).map(|(a, r)| (a - r).abs()).fold(0.0, f64::max);
    eprintln!("CRFs vs colour-hdri (stored samples): worst |Δ| = {worst:.3e}");
    assert!(worst < 1e-9, "worst |Δ| = {worst:e}");
}

/// The whole chain from the JPEGs: our decoder (zune-jpeg via `image`) and our Grossberg
/// sampling, then CRFs. Pillow's libjpeg-turbo (what colour-hdri's imageio reader uses) and
/// zune-jpeg differ in 0.63 % of the frobisher values, by at most 3 codes (measured with
/// Pillow 13), which moves about 1 % of the CDF samples by one level; Pillow-decoded samples
/// equal the stored ones exactly. Stated tolerance: at least 98 % of sample triples identical
/// and 1e-2 absolute on CRF values in [0, 1] (measured 5.6e-3, in the extrapolated ends).
#[test]
fn crfs_from_jpegs_match_colour_hdri() {
    let Some(data) = common::shared_data_or_skip("crfs_from_jpegs_match_colour_hdri") else { return };
    let paths = frobisher(&data);
    let frames: Vec<Vec<u8>> = paths
        .iter()
        .map(|p| match read_stored_frame(p).unwrap().pixels {
            StoredPixels::U8(v) => v,
            other => panic!("expected 8-bit JPEG, got {other:?}"),
        })
        .collect();
    let sources: Vec<_> = frames
        .iter()
        .map(|f| move || f.chunks_exact(3).map(|p| [p[0] as f64 / 255.0, p[1] as f64 / 255.0, p[2] as f64 / 255.0]))
        .collect();
    let ours = samples_grossberg2003(&sources, 1000, 256);
    let stored = stored_samples(&data);
    let same = ours.iter().zip(&stored).map(|(a, b)| (0..3).filter(|&c| a[c] == b[c]).count()).sum::<usize>();
    let share = same as f64 / 3000.0;
    let b = log_exposures(&paths);
    let crfs = camera_response_functions_debevec1997(&ours, &b, 30.0, Weighting::Debevec1997, 256).unwrap();
    let (_, reference) = read_npy_f64(&data.join("brackets/frobisher/colour_hdri/calibration/test_camera_response_function_Debevec1997_crfs.npy"));
    let worst = crfs.values.iter().flatten().zip(&reference).map(|(a, r)| (a - r).abs()).fold(0.0, f64::max);
    eprintln!("from JPEGs: {:.2} % of sample triples identical, worst CRF |Δ| = {worst:.3e}", 100.0 * share);
    assert!(share >= 0.98, "only {:.2} % of samples identical", 100.0 * share);
    assert!(worst < 1e-2, "worst |Δ| = {worst:e}");
}
