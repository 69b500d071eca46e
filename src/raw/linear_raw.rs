//! LinearRaw DNGs (DNG 1.4 PhotometricInterpretation 34892): already-demosaiced camera RGB,
//! three samples per pixel — Adobe DNG Converter's linear output, phone ProRAW files.
//! Development is the CFA path without the demosaic: per-channel
//! `(v − black_c)/(white − black_c)` (the CFA path's [`Normaliser`]; DNG 1.4 §5, after rawler has applied any
//! LinearizationTable), 1.0 = white level, then the same camera → working matrix.

use ndarray::{Array2, Array3, Axis};
use rayon::prelude::*;

use super::linearise::{matvec, Matrix3, Normaliser};

/// Three-sample-per-pixel raw data and how to read it.
#[derive(Debug, Clone, Copy)]
pub struct LinearFrame<'a> {
    /// Samples of the full readout, row-major, R G B interleaved.
    pub data: &'a [u16],
    /// Pixels per row of `data`.
    pub stride: usize,
    /// Active area: left, top, width, height (pixels).
    pub left: usize,
    pub top: usize,
    pub width: usize,
    pub height: usize,
    /// Black level of each channel.
    pub black: [f64; 3],
    /// White level; a sample ≥ this is saturated.
    pub white: f64,
}

/// Normalises each channel to 1.0 = white level and applies `matrix` (camera → output, f64)
/// if given. Returns (height, width, 3) RGB and a mask true where any channel of the pixel is
/// at or above the white level (the LinearRaw analogue of the CFA saturation mask).
pub fn develop_linear(frame: &LinearFrame<'_>, matrix: Option<&Matrix3>) -> (Array3<f32>, Array2<bool>) {
    let (h, w) = (frame.height, frame.width);
    let mut rgb = Array3::<f32>::zeros((h, w, 3));
    let mut saturated = Array2::<bool>::from_elem((h, w), false);
    let norm = Normaliser::new(&frame.black, frame.white);
    rgb.axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(saturated.axis_iter_mut(Axis(0)).into_par_iter())
        .enumerate()
        .for_each(|(y, (mut out_row, mut sat_row))| {
            let start = ((frame.top + y) * frame.stride + frame.left) * 3;
            let row = &frame.data[start..start + 3 * w];
            for x in 0..w {
                let v = &row[3 * x..3 * x + 3];
                let [(r, sr), (g, sg), (b, sb)] = [0, 1, 2].map(|c| norm.get(c, v[c]));
                sat_row[x] = sr || sg || sb;
                let out = match matrix {
                    None => [r, g, b],
                    Some(m) => matvec(m, [r, g, b]),
                };
                for c in 0..3 {
                    out_row[[x, c]] = out[c] as f32;
                }
            }
        });
    (rgb, saturated)
}

/// Per-channel black levels of a LinearRaw image from rawler's BlackLevel (one value per
/// sample, or one for all); `None` when rawler gives a repeat pattern larger than 1 × 1.
pub fn channel_blacks(b: &rawler::rawimage::BlackLevel) -> Option<[f64; 3]> {
    let v = |i: usize| b.levels.get(i).map(|l| l.n as f64 / l.d as f64);
    match (b.width * b.height, b.levels.len()) {
        (1, 1) => v(0).map(|x| [x; 3]),
        (1, n) if n >= 3 => Some([v(0)?, v(1)?, v(2)?]),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_normalise_to_the_white_level_and_saturate_per_pixel() {
        // 2×1 pixels, black 100/200/300, white 1100: (600, 650, 700) → 500/1000, 450/900,
        // 400/800 = 0.5 each; the second pixel's blue at the white level is saturated.
        let data = [600u16, 650, 700, 100, 200, 1100];
        let f = LinearFrame { data: &data, stride: 2, left: 0, top: 0, width: 2, height: 1, black: [100.0, 200.0, 300.0], white: 1100.0 };
        let (rgb, sat) = develop_linear(&f, None);
        assert_eq!([rgb[[0, 0, 0]], rgb[[0, 0, 1]], rgb[[0, 0, 2]]], [0.5, 0.5, 0.5]);
        assert_eq!([rgb[[0, 1, 0]], rgb[[0, 1, 1]], rgb[[0, 1, 2]]], [0.0, 0.0, 1.0]);
        assert_eq!((sat[[0, 0]], sat[[0, 1]]), (false, true));
    }
}
