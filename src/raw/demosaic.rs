//! Demosaicing of 2×2 Bayer CFA data into linear RGB, fused with the per-site
//! normalisation `(v − black)/(white − black)` ([`Normaliser`]) and an optional 3×3 colour matrix.
//! Pure computation (rayon over rows), no I/O.
//!
//! * [`superpixel`]: half size; each 2×2 quad gives one pixel R, (G₁ + G₂)/2, B — exact,
//!   no interpolation (dcraw `-h` / LibRaw `half_size`).
//! * [`bilinear`]: full size; each channel at each site is the mean of the sites of that
//!   colour in the 3×3 neighbourhood (the site itself when it has that colour) — for a Bayer
//!   pattern this is classic bilinear interpolation (Ramanath et al. 2002, §3.1); at the
//!   border only the neighbours inside the image are averaged.

use ndarray::{Array2, Array3, Axis};
use rayon::prelude::*;

use super::linearise::{matvec, Matrix3, Normaliser};

/// CFA samples and how to read them.
#[derive(Debug, Clone, Copy)]
pub struct CfaFrame<'a> {
    /// Samples of the full readout, row-major.
    pub data: &'a [u16],
    /// Samples per row of `data`.
    pub stride: usize,
    /// Left edge of the area to develop (the active area).
    pub left: usize,
    /// Top edge of the area to develop.
    pub top: usize,
    /// Width of the area to develop.
    pub width: usize,
    /// Height of the area to develop.
    pub height: usize,
    /// Colour (0 R, 1 G, 2 B) of the 2×2 sites at (`top`, `left`), reading order.
    pub sites: [u8; 4],
    /// Black level of those sites.
    pub black: [f64; 4],
    /// White level (saturation); a sample ≥ this is saturated.
    pub white: f64,
}

impl CfaFrame<'_> {
    #[inline]
    fn sample(&self, row: usize, col: usize) -> u16 {
        self.data[(self.top + row) * self.stride + self.left + col]
    }

    #[inline]
    fn site(row: usize, col: usize) -> usize {
        (row % 2) * 2 + col % 2
    }
}

#[inline]
fn to_output(rgb: [f64; 3], matrix: Option<&Matrix3>) -> [f32; 3] {
    match matrix {
        None => rgb.map(|v| v as f32),
        Some(m) => matvec(m, rgb).map(|v| v as f32),
    }
}

/// Half-size superpixel demosaic: output (height/2, width/2, 3) (a trailing odd row or
/// column is dropped) and a mask that is true where any of the quad's four sites is at or
/// above the white level. `matrix` (camera → output RGB, applied in f64) may be `None`
/// for the identity, which returns the normalised site values exactly (rounded once to f32).
pub fn superpixel(frame: &CfaFrame<'_>, matrix: Option<&Matrix3>) -> (Array3<f32>, Array2<bool>) {
    let (h, w) = (frame.height / 2, frame.width / 2);
    let mut rgb = Array3::<f32>::zeros((h, w, 3));
    let mut saturated = Array2::<bool>::from_elem((h, w), false);
    let norm = Normaliser::new(&frame.black, frame.white);
    rgb.axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(saturated.axis_iter_mut(Axis(0)).into_par_iter())
        .enumerate()
        .for_each(|(qr, (mut out_row, mut sat_row))| {
            let (r0, r1) = (frame.top + 2 * qr, frame.top + 2 * qr + 1);
            let row0 = &frame.data[r0 * frame.stride + frame.left..r0 * frame.stride + frame.left + 2 * w];
            let row1 = &frame.data[r1 * frame.stride + frame.left..r1 * frame.stride + frame.left + 2 * w];
            let out = out_row
                .as_slice_mut()
                .expect("rows of a standard-layout array are contiguous");
            let sat_out = sat_row
                .as_slice_mut()
                .expect("rows of a standard-layout array are contiguous");
            for qc in 0..w {
                let v = [row0[2 * qc], row0[2 * qc + 1], row1[2 * qc], row1[2 * qc + 1]];
                let mut cam = [0.0f64; 3];
                let mut sat = false;
                for (s, &sample) in v.iter().enumerate() {
                    let (n, saturated) = norm.get(s, sample);
                    cam[frame.sites[s] as usize] += n;
                    sat |= saturated;
                }
                cam[1] *= 0.5;
                out[3 * qc..3 * qc + 3].copy_from_slice(&to_output(cam, matrix));
                sat_out[qc] = sat;
            }
        });
    (rgb, saturated)
}

/// Full-size bilinear demosaic (see the module notes): output (height, width, 3) and a
/// mask that is true where any site of the pixel's 3×3 neighbourhood (the sites its
/// values come from) is at or above the white level. A site's own colour is its
/// normalised value exactly; `matrix` as in [`superpixel`].
pub fn bilinear(frame: &CfaFrame<'_>, matrix: Option<&Matrix3>) -> (Array3<f32>, Array2<bool>) {
    let (h, w) = (frame.height, frame.width);
    let mut rgb = Array3::<f32>::zeros((h, w, 3));
    let mut saturated = Array2::<bool>::from_elem((h, w), false);
    let norm = Normaliser::new(&frame.black, frame.white);
    let normalised = |r: usize, c: usize| norm.get(CfaFrame::site(r, c), frame.sample(r, c));
    rgb.axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(saturated.axis_iter_mut(Axis(0)).into_par_iter())
        .enumerate()
        .for_each(|(r, (mut out_row, mut sat_row))| {
            for c in 0..w {
                let own = frame.sites[CfaFrame::site(r, c)] as usize;
                let mut sum = [0.0f64; 3];
                let mut count = [0u32; 3];
                let mut sat = false;
                for rr in r.saturating_sub(1)..(r + 2).min(h) {
                    for cc in c.saturating_sub(1)..(c + 2).min(w) {
                        let colour = frame.sites[CfaFrame::site(rr, cc)] as usize;
                        let (n, s) = normalised(rr, cc);
                        sat |= s;
                        if colour != own || (rr == r && cc == c) {
                            sum[colour] += n;
                            count[colour] += 1;
                        }
                    }
                }
                let cam: [f64; 3] = std::array::from_fn(|k| {
                    if k == own {
                        normalised(r, c).0
                    } else if count[k] > 0 {
                        sum[k] / count[k] as f64
                    } else {
                        0.0
                    }
                });
                let px = to_output(cam, matrix);
                out_row[[c, 0]] = px[0];
                out_row[[c, 1]] = px[1];
                out_row[[c, 2]] = px[2];
                sat_row[c] = sat;
            }
        });
    (rgb, saturated)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raw::dng::CfaPattern;

    fn frame(data: &[u16], w: usize, h: usize, cfa: CfaPattern) -> CfaFrame<'_> {
        CfaFrame {
            data,
            stride: w,
            left: 0,
            top: 0,
            width: w,
            height: h,
            sites: cfa.sites(),
            black: [100.0; 4],
            white: 1100.0,
        }
    }

    #[test]
    fn superpixel_is_r_mean_g_b_of_each_quad() {
        // RGGB quad: R = 600, G = 300 and 500, B = 1100 (saturated).
        let data = [600, 300, 500, 1100];
        let (rgb, sat) = superpixel(&frame(&data, 2, 2, CfaPattern::Rggb), None);
        assert_eq!(rgb.dim(), (1, 1, 3));
        assert_eq!([rgb[[0, 0, 0]], rgb[[0, 0, 1]], rgb[[0, 0, 2]]], [0.5, 0.3, 1.0]);
        assert!(sat[[0, 0]]);
        // The same samples read as BGGR swap R and B.
        let (rgb, _) = superpixel(&frame(&data, 2, 2, CfaPattern::Bggr), None);
        assert_eq!([rgb[[0, 0, 0]], rgb[[0, 0, 2]]], [1.0, 0.5]);
    }

    #[test]
    fn bilinear_reproduces_a_flat_field_and_a_linear_ramp() {
        // Flat field at every colour: every output channel equals it.
        let w = 6;
        let h = 4;
        let flat = vec![600u16; w * h];
        for cfa in CfaPattern::ALL {
            let (rgb, sat) = bilinear(&frame(&flat, w, h, cfa), None);
            assert!(rgb.iter().all(|&v| v == 0.5));
            assert!(!sat.iter().any(|&s| s));
        }
        // A horizontal ramp v = 100 + 100·col is linear, so bilinear interpolation is exact
        // away from the left/right borders (where one-sided means are used).
        let ramp: Vec<u16> = (0..w * h).map(|i| 100 + 100 * (i % w) as u16).collect();
        let (rgb, _) = bilinear(&frame(&ramp, w, h, CfaPattern::Grbg), None);
        for r in 0..h {
            for c in 1..w - 1 {
                for k in 0..3 {
                    let expected = (100.0 * c as f64) / 1000.0;
                    assert!((rgb[[r, c, k]] as f64 - expected).abs() < 1e-6, "{r},{c},{k}");
                }
            }
        }
    }

    #[test]
    fn active_area_offsets_and_matrix_are_applied() {
        // 4×4 readout, develop the 2×2 at (1, 1).
        let mut data = vec![0u16; 16];
        data[5] = 600;
        data[6] = 1100;
        data[9] = 100;
        data[10] = 350;
        let f = CfaFrame {
            left: 1,
            top: 1,
            width: 2,
            height: 2,
            stride: 4,
            ..frame(&data, 4, 4, CfaPattern::Rggb)
        };
        let swap = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
        let (rgb, sat) = superpixel(&f, Some(&swap));
        assert_eq!([rgb[[0, 0, 0]], rgb[[0, 0, 1]], rgb[[0, 0, 2]]], [0.25, 0.5, 0.5]);
        assert!(sat[[0, 0]]);
    }
}
