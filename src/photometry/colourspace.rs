//! RGB colourspaces chosen by name, with luminance weights derived from their
//! primaries and whitepoint.
//!
//! Reference: SMPTE RP 177-1993, *Derivation of Basic Television Color Equations*
//! (normalised primary matrix); primaries and whitepoints as in colour-science 0.4.7
//! (`colour.models.RGB_COLOURSPACES`), whose `RGB_luminance` derives weights the same way.

use std::fmt;
use std::str::FromStr;

/// A linear RGB colourspace known to luxcheck.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Colourspace {
    /// IEC 61966-2-1 sRGB (linear), D65. Same primaries as ITU-R BT.709.
    #[default]
    Srgb,
    /// ITU-R BT.709, D65.
    Bt709,
    /// ITU-R BT.2020, D65.
    Bt2020,
    /// ACEScg (AP1 primaries), ACES whitepoint.
    AcesCg,
    /// ACES2065-1 (AP0 primaries), ACES whitepoint.
    Aces2065_1,
    /// Adobe RGB (1998), D65.
    AdobeRgb1998,
    /// Display P3 (DCI-P3 primaries, D65).
    DisplayP3,
}

/// CIE 1931 2° D65 chromaticity, as colour-science spells it.
const D65: [f64; 2] = [0.3127, 0.3290];
/// ACES whitepoint chromaticity (SMPTE ST 2065-1).
const ACES_WHITE: [f64; 2] = [0.32168, 0.33767];

impl Colourspace {
    /// Every known colourspace, in the order help texts list them.
    pub const ALL: [Colourspace; 7] = [
        Self::Srgb,
        Self::Bt709,
        Self::Bt2020,
        Self::AcesCg,
        Self::Aces2065_1,
        Self::AdobeRgb1998,
        Self::DisplayP3,
    ];

    /// Canonical name, spelled as colour-science spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Srgb => "sRGB",
            Self::Bt709 => "ITU-R BT.709",
            Self::Bt2020 => "ITU-R BT.2020",
            Self::AcesCg => "ACEScg",
            Self::Aces2065_1 => "ACES2065-1",
            Self::AdobeRgb1998 => "Adobe RGB (1998)",
            Self::DisplayP3 => "Display P3",
        }
    }

    /// Finds a colourspace by name, case-insensitively, ignoring spaces, dots,
    /// dashes, underscores and brackets (`"itu-r bt.2020"`, `"Rec.2020"`, `"acescg"`).
    pub fn from_name(name: &str) -> Option<Self> {
        let key: String = name
            .chars()
            .filter(|c| !matches!(c, ' ' | '.' | '-' | '_' | '(' | ')'))
            .flat_map(char::to_lowercase)
            .collect();
        Some(match key.as_str() {
            "srgb" => Self::Srgb,
            "iturbt709" | "bt709" | "rec709" => Self::Bt709,
            "iturbt2020" | "bt2020" | "rec2020" => Self::Bt2020,
            "acescg" | "ap1" => Self::AcesCg,
            "aces20651" | "aces" | "ap0" => Self::Aces2065_1,
            "adobergb1998" | "adobergb" => Self::AdobeRgb1998,
            "displayp3" | "p3d65" => Self::DisplayP3,
            _ => return None,
        })
    }

    /// CIE xy chromaticities of the red, green and blue primaries.
    pub fn primaries(self) -> [[f64; 2]; 3] {
        match self {
            Self::Srgb | Self::Bt709 => [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]],
            Self::Bt2020 => [[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]],
            Self::AcesCg => [[0.713, 0.293], [0.165, 0.830], [0.128, 0.044]],
            Self::Aces2065_1 => [[0.7347, 0.2653], [0.0, 1.0], [0.0001, -0.0770]],
            Self::AdobeRgb1998 => [[0.64, 0.33], [0.21, 0.71], [0.15, 0.06]],
            Self::DisplayP3 => [[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]],
        }
    }

    /// CIE xy chromaticity of the whitepoint.
    pub fn whitepoint(self) -> [f64; 2] {
        match self {
            Self::AcesCg | Self::Aces2065_1 => ACES_WHITE,
            _ => D65,
        }
    }

    /// Normalised primary matrix (RGB → CIE XYZ, white maps to Y = 1), SMPTE RP 177-1993 §3.3.
    pub fn normalised_primary_matrix(self) -> [[f64; 3]; 3] {
        normalised_primary_matrix(self.primaries(), self.whitepoint())
    }

    /// Luminance weights: the Y row of the normalised primary matrix.
    ///
    /// ```
    /// use luxcheck::photometry::Colourspace;
    /// let w = Colourspace::Srgb.luminance_weights();
    /// assert!((w[1] - 0.7151686787677559).abs() < 1e-15);
    /// ```
    pub fn luminance_weights(self) -> [f64; 3] {
        self.normalised_primary_matrix()[1]
    }

    /// The names accepted for `--colourspace`, for help and error texts.
    pub fn known_names() -> String {
        Self::ALL.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ")
    }
}

impl fmt::Display for Colourspace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error for an unknown colourspace name; lists the known ones.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("unknown colourspace `{0}`: expected one of {known}", known = Colourspace::known_names())]
pub struct UnknownColourspace(pub String);

impl FromStr for Colourspace {
    type Err = UnknownColourspace;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| UnknownColourspace(s.to_string()))
    }
}

impl serde::Serialize for Colourspace {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Colourspace {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// CIE xy → XYZ with Y = 1 (CIE 15:2004 §7.3).
pub fn xy_to_xyz([x, y]: [f64; 2]) -> [f64; 3] {
    [x / y, 1.0, (1.0 - x - y) / y]
}

/// Normalised primary matrix from primaries and whitepoint chromaticities
/// (SMPTE RP 177-1993 §3.3): `NPM = P · diag(P⁻¹ W)` with P the primaries' XYZ as columns.
pub fn normalised_primary_matrix(primaries: [[f64; 2]; 3], whitepoint: [f64; 2]) -> [[f64; 3]; 3] {
    let columns = primaries.map(xy_to_xyz);
    let p = [
        [columns[0][0], columns[1][0], columns[2][0]],
        [columns[0][1], columns[1][1], columns[2][1]],
        [columns[0][2], columns[1][2], columns[2][2]],
    ];
    let w = xy_to_xyz(whitepoint);
    let inv = crate::numeric::invert(p);
    let s: [f64; 3] = std::array::from_fn(|r| (0..3).map(|c| inv[r][c] * w[c]).sum());
    std::array::from_fn(|r| std::array::from_fn(|c| p[r][c] * s[c]))
}

/// Inverse of a 3×3 matrix: [`crate::numeric::invert`], under the name its callers in
/// `harness::render_frame` and the tests use.
pub use crate::numeric::invert as invert_3x3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_case_insensitively() {
        for c in Colourspace::ALL {
            assert_eq!(Colourspace::from_name(c.name()), Some(c));
            assert_eq!(Colourspace::from_name(&c.name().to_uppercase()), Some(c));
        }
        assert_eq!(Colourspace::from_name("itu-r bt.2020"), Some(Colourspace::Bt2020));
        assert!(Colourspace::from_name("CIE RGB").is_none());
    }

    #[test]
    fn weights_sum_to_one() {
        // Y of the whitepoint is 1 by construction, so the weights sum to 1 (to rounding).
        for c in Colourspace::ALL {
            let s: f64 = c.luminance_weights().iter().sum();
            assert!((s - 1.0).abs() < 1e-14, "{c}: {s}");
        }
    }
}
