//! Pure maths of raw linearisation: per-site normalisation, white balance and the
//! camera → working-space matrix. No I/O.
//!
//! Conventions (dcraw / LibRaw, which rawpy wraps, and the DNG specification 1.4 §6):
//! * a sample `v` at a CFA site with black level `b` and white level `w` becomes
//!   `(v − b)/(w − b)`, so 1.0 is the white level; values below black stay negative
//!   (clipping them would bias the mean of dark, noisy regions upwards);
//! * white balance multiplies camera channel `k` by `wb[k]`, normalised to green = 1
//!   (DNG: `wb[k] = 1/AsShotNeutral[k]`);
//! * the colour matrix `XYZ → camera` (DNG ColorMatrix, calibrated for D65) gives
//!   `rgb_to_cam = ColorMatrix · CAT(working white → D65) · NPM(working)`, each row
//!   normalised to sum 1 (so white-balanced camera white is working-space white), and the
//!   camera → working matrix is its inverse.

pub use crate::numeric::{matmul, matvec, Matrix3, IDENTITY};
use crate::numeric::{diagonal, invert};
use crate::photometry::colourspace::{normalised_primary_matrix, xy_to_xyz};
use crate::photometry::Colourspace;

/// A camera → working matrix closer than this (max abs entry) to the identity is taken
/// as exactly the identity. A ColorMatrix that is the inverse of the working space's NPM
/// (a simulated "camera RGB = working RGB" sensor) only reaches the decoder through f32
/// and SRATIONAL storage, which leaves ~1e-7 residues; no real camera matrix is that close.
pub const IDENTITY_SNAP: f64 = 1e-5;

/// Bradford cone response matrix (Lam 1985; as in colour-science `CAT_BRADFORD`).
const BRADFORD: Matrix3 = [
    [0.8951, 0.2664, -0.1614],
    [-0.7502, 1.7135, 0.0367],
    [0.0389, -0.0685, 1.0296],
];

/// CIE 1931 2° D65 chromaticity (as colour-science spells it).
const D65_XY: [f64; 2] = [0.3127, 0.3290];

/// Von Kries chromatic adaptation with the Bradford matrix from whitepoint `source` to
/// `target` (CIE xy): `M⁻¹ · diag(M·W_t / M·W_s) · M` (colour-science
/// `matrix_chromatic_adaptation_VonKries(..., transform="Bradford")`).
pub fn bradford_adaptation(source: [f64; 2], target: [f64; 2]) -> Matrix3 {
    let s = matvec(&BRADFORD, xy_to_xyz(source));
    let t = matvec(&BRADFORD, xy_to_xyz(target));
    let d = diagonal(std::array::from_fn(|k| t[k] / s[k]));
    matmul(&invert(BRADFORD), &matmul(&d, &BRADFORD))
}

/// Camera RGB (white-balanced) → linear `working` RGB from an XYZ(D65) → camera colour
/// matrix, dcraw/LibRaw style (see the module notes). Within [`IDENTITY_SNAP`] of the
/// identity, the identity is returned exactly.
///
/// ```
/// use luxcheck::numeric::{invert, IDENTITY};
/// use luxcheck::photometry::Colourspace;
/// use luxcheck::raw::linearise::camera_to_working_matrix;
/// let cm = invert(Colourspace::Srgb.normalised_primary_matrix());
/// assert_eq!(camera_to_working_matrix(&cm, Colourspace::Srgb), IDENTITY);
/// ```
pub fn camera_to_working_matrix(xyz_to_camera: &Matrix3, working: Colourspace) -> Matrix3 {
    let npm = normalised_primary_matrix(working.primaries(), working.whitepoint());
    let to_d65 = if working.whitepoint() == D65_XY {
        IDENTITY
    } else {
        bradford_adaptation(working.whitepoint(), D65_XY)
    };
    let mut rgb_to_cam = matmul(xyz_to_camera, &matmul(&to_d65, &npm));
    for row in rgb_to_cam.iter_mut() {
        let sum: f64 = row.iter().sum();
        if sum != 0.0 {
            row.iter_mut().for_each(|v| *v /= sum);
        }
    }
    let m = invert(rgb_to_cam);
    let off_identity = (0..9)
        .map(|k| (m[k / 3][k % 3] - IDENTITY[k / 3][k % 3]).abs())
        .fold(0.0, f64::max);
    if off_identity < IDENTITY_SNAP {
        IDENTITY
    } else {
        m
    }
}

/// Normalised sample `(v − black)/(white − black)` (1.0 = white level).
#[inline]
pub fn normalise(v: u16, black: f64, white: f64) -> f64 {
    (v as f64 - black) / (white - black)
}

/// The one raw normaliser of CFA and LinearRaw development: [`normalise`] of every possible
/// u16 sample for each channel (the four CFA sites, or the three LinearRaw planes), each
/// computed with one true division, so a lookup is bit-identical to dividing (and several
/// times faster than a division per sample); a sample at or above the white level is
/// saturated.
pub struct Normaliser {
    tables: Vec<f64>,
    white: f64,
}

impl Normaliser {
    /// Tables for channels with black levels `blacks` and the common white level `white`.
    pub fn new(blacks: &[f64], white: f64) -> Self {
        let mut tables = Vec::with_capacity(blacks.len() << 16);
        for &b in blacks {
            tables.extend((0..=u16::MAX).map(|v| normalise(v, b, white)));
        }
        Self { tables, white }
    }

    /// Normalised value of sample `v` of channel `c`, and whether it is saturated.
    #[inline]
    pub fn get(&self, c: usize, v: u16) -> (f64, bool) {
        (self.tables[(c << 16) | v as usize], v as f64 >= self.white)
    }
}

/// White-balance multipliers (R, G, B) normalised to green = 1 from a DNG AsShotNeutral
/// (DNG 1.4 §6: the camera's response to neutral; multipliers are its reciprocal).
pub fn multipliers_from_neutral(neutral: [f64; 3]) -> [f64; 3] {
    [neutral[1] / neutral[0], 1.0, neutral[1] / neutral[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bradford_d65_to_aces_white_matches_colour_science() {
        // colour.adaptation.matrix_chromatic_adaptation_VonKries(xy_to_XYZ([0.3127, 0.329]),
        //   xy_to_XYZ([0.32168, 0.33767]), "Bradford"), colour-science 0.4.7.
        let m = bradford_adaptation(D65_XY, [0.32168, 0.33767]);
        let expected = [
            [1.013034914649986, 0.00610525782320728, -0.01497094362658761],
            [0.00769823012541515, 0.9981633521182771, -0.0050320385351119],
            [-0.00284131743243907, 0.00468515672253724, 0.9245061374576627],
        ];
        for r in 0..3 {
            for c in 0..3 {
                // Same formula, same constants: agreement to f64 rounding of a few products.
                assert!((m[r][c] - expected[r][c]).abs() < 1e-12, "{r},{c}: {}", m[r][c]);
            }
        }
    }

    #[test]
    fn camera_white_maps_to_working_white() {
        // Any colour matrix: white-balanced camera (1, 1, 1) → working (1, 1, 1).
        let cm = [
            [0.6722, -0.0635, -0.0963],
            [-0.4287, 1.2460, 0.2028],
            [-0.0908, 0.2162, 0.5668],
        ];
        for cs in [Colourspace::Srgb, Colourspace::AcesCg, Colourspace::Bt2020] {
            let m = camera_to_working_matrix(&cm, cs);
            let w = matvec(&m, [1.0, 1.0, 1.0]);
            for v in w {
                assert!((v - 1.0).abs() < 1e-12, "{cs}: {w:?}");
            }
        }
    }

    #[test]
    fn normalisation_puts_white_at_one() {
        assert_eq!(normalise(4000, 64.0, 4000.0), 1.0);
        assert_eq!(normalise(64, 64.0, 4000.0), 0.0);
        assert!(normalise(60, 64.0, 4000.0) < 0.0);
        assert_eq!(multipliers_from_neutral([0.5, 1.0, 0.25]), [2.0, 1.0, 4.0]);
    }

    #[test]
    fn the_normaliser_table_equals_dividing_and_flags_the_white_level() {
        // Exact: each table entry is the same single division as `normalise`.
        let n = Normaliser::new(&[64.0, 100.5, 0.0], 4000.0);
        for (c, b) in [64.0, 100.5, 0.0].into_iter().enumerate() {
            for v in [0u16, 60, 64, 101, 2047, 3999, 4000, 65535] {
                assert_eq!(n.get(c, v), (normalise(v, b, 4000.0), v >= 4000), "channel {c} sample {v}");
            }
        }
    }
}
