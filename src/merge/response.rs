//! Camera responses: how an encoded pixel value `z ∈ [0, 1]` maps to relative linear
//! exposure. Two kinds, applied at different points exactly as colour-hdri does:
//!
//! - *decoding curves* (linear, sRGB, a gamma) are applied when the frame is read
//!   (`ImageStack(cctf_decoding=…)`), so weights are computed on linear values;
//! - *camera response functions* (an hdrgen `.rsp` polynomial, a recovered Debevec 1997
//!   table) are applied after weighting (`image_stack_to_HDRI(camera_response_functions=…)`),
//!   so weights are computed on the encoded values.

use std::path::{Path, PathBuf};

use super::weighting::linspace01;

/// Errors reading or parsing a camera response.
#[derive(Debug, thiserror::Error)]
pub enum ResponseError {
    /// The response file could not be read.
    #[error("{path}: cannot read response file: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The response file's content is not an hdrgen polynomial response.
    #[error("{path}: line {line}: {message} (expected an hdrgen .rsp response: one line per channel R, G, B, each `order c_order … c_0`, highest power first)")]
    Parse { path: PathBuf, line: usize, message: String },
    /// A `--response` value that names no known response.
    #[error("unknown response `{0}`: expected `linear`, `srgb`, `gamma:G` (G > 0) or the path of an hdrgen .rsp file")]
    UnknownSpec(String),
}

/// An hdrgen polynomial camera response (Ward's `hdrgen`, Mitsunaga & Nayar 1999 form):
/// per channel, `f(z) = Σ c_k z^k`, mapping a pixel value in [0, 1] to relative radiance.
#[derive(Debug, Clone, PartialEq)]
pub struct HdrgenResponse {
    /// Coefficients per channel R, G, B, highest power first (as stored in the file).
    pub coefficients: [Vec<f64>; 3],
}

impl HdrgenResponse {
    /// Parses the text of an `.rsp` file: three non-empty lines `n c_n … c_0`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ResponseError> {
        let err = |line: usize, message: String| ResponseError::Parse { path: path.to_path_buf(), line, message };
        let mut channels: Vec<Vec<f64>> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            if line.trim().is_empty() {
                continue;
            }
            let numbers: Vec<f64> = line
                .split_whitespace()
                .map(|t| t.parse::<f64>().map_err(|_| err(line_no, format!("`{t}` is not a number"))))
                .collect::<Result<_, _>>()?;
            let order = numbers[0];
            if order < 0.0 || order.fract() != 0.0 || order > 32.0 {
                return Err(err(line_no, format!("polynomial order {order} is not an integer in 0..=32")));
            }
            let order = order as usize;
            if numbers.len() != order + 2 {
                return Err(err(line_no, format!("order {order} needs {} coefficients, found {}", order + 1, numbers.len() - 1)));
            }
            if numbers[1..].iter().any(|c| !c.is_finite()) {
                return Err(err(line_no, "non-finite coefficient".into()));
            }
            channels.push(numbers[1..].to_vec());
        }
        if channels.len() != 3 {
            return Err(err(channels.len(), format!("found {} channel line(s), expected 3", channels.len())));
        }
        let [r, g, b]: [Vec<f64>; 3] = channels.try_into().expect("three channels");
        Ok(Self { coefficients: [r, g, b] })
    }

    /// Reads an `.rsp` file.
    pub fn read(path: &Path) -> Result<Self, ResponseError> {
        let text = std::fs::read_to_string(path).map_err(|source| ResponseError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    /// Evaluates channel `c` at `z` by Horner's rule.
    pub fn evaluate(&self, channel: usize, z: f64) -> f64 {
        self.coefficients[channel].iter().fold(0.0, |acc, &c| acc * z + c)
    }
}

/// A camera response sampled at `linspace(0, 1, n)` per channel, interpolated linearly
/// (`numpy.interp`, clamped at the ends) — colour-hdri's `camera_response_functions`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseTable {
    /// `values[i][c]`: response of channel `c` at `z = i / (n − 1)`.
    pub values: Vec<[f64; 3]>,
}

impl ResponseTable {
    /// Interpolates channel `c` at `z` like `numpy.interp(z, linspace(0, 1, n), values[:, c])`.
    pub fn evaluate(&self, channel: usize, z: f64) -> f64 {
        let n = self.values.len();
        if n == 1 || z <= 0.0 {
            return self.values[0][channel];
        }
        if z >= 1.0 {
            return self.values[n - 1][channel];
        }
        let xs = linspace01(n);
        // Index of the interval [xs[j], xs[j+1]) holding z.
        let mut j = ((z * (n - 1) as f64) as usize).min(n - 2);
        while j > 0 && xs[j] > z {
            j -= 1;
        }
        while j + 1 < n - 1 && xs[j + 1] <= z {
            j += 1;
        }
        let (x0, x1) = (xs[j], xs[j + 1]);
        let (y0, y1) = (self.values[j][channel], self.values[j + 1][channel]);
        let slope = (y1 - y0) / (x1 - x0);
        slope * (z - x0) + y0
    }
}

/// How encoded frame values become linear values.
#[derive(Debug, Clone, PartialEq)]
pub enum Response {
    /// Values are already linear (raw frames developed to 1.0 = white level, linear EXR/TIFF).
    Linear,
    /// IEC 61966-2-1 sRGB decoding curve (colour `eotf_sRGB`).
    Srgb,
    /// A pure power `z^γ`.
    Gamma(f64),
    /// An hdrgen `.rsp` polynomial response (applied after weighting).
    Hdrgen(HdrgenResponse),
    /// A sampled response table, e.g. from Debevec 1997 recovery (applied after weighting).
    Table(ResponseTable),
}

impl Response {
    /// Parses a `--response` value: `linear`, `srgb`, `gamma:G`, or a path to an `.rsp` file.
    pub fn from_spec(spec: &str) -> Result<Self, ResponseError> {
        let lower = spec.to_ascii_lowercase();
        match lower.as_str() {
            "linear" => return Ok(Response::Linear),
            "srgb" => return Ok(Response::Srgb),
            _ => {}
        }
        if let Some(g) = lower.strip_prefix("gamma:") {
            return match g.parse::<f64>() {
                Ok(g) if g > 0.0 && g.is_finite() => Ok(Response::Gamma(g)),
                _ => Err(ResponseError::UnknownSpec(spec.into())),
            };
        }
        let path = Path::new(spec);
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("rsp")) || path.is_file() {
            return HdrgenResponse::read(path).map(Response::Hdrgen);
        }
        Err(ResponseError::UnknownSpec(spec.into()))
    }

    /// Short description for reports.
    pub fn describe(&self) -> String {
        match self {
            Response::Linear => "linear".into(),
            Response::Srgb => "srgb".into(),
            Response::Gamma(g) => format!("gamma:{g}"),
            Response::Hdrgen(_) => "hdrgen-rsp".into(),
            Response::Table(t) => format!("table:{}", t.values.len()),
        }
    }

    /// Whether this is a decoding curve applied before weighting (true) or a camera
    /// response function applied after weighting (false).
    pub fn is_decoding_curve(&self) -> bool {
        matches!(self, Response::Linear | Response::Srgb | Response::Gamma(_))
    }

    /// Applies the response to channel `c` of an encoded value `z`.
    pub fn apply(&self, channel: usize, z: f64) -> f64 {
        match self {
            Response::Linear => z,
            Response::Srgb => srgb_eotf(z),
            Response::Gamma(g) => gamma_decode(z, *g),
            Response::Hdrgen(r) => r.evaluate(channel, z),
            Response::Table(t) => t.evaluate(channel, z),
        }
    }
}

/// IEC 61966-2-1:1999 sRGB decoding: `V/12.92` for `V ≤ 0.04045`, else `((V+0.055)/1.055)^2.4`
/// (the threshold is colour's `eotf_inverse_sRGB(0.0031308)` = 0.040449936).
pub fn srgb_eotf(v: f64) -> f64 {
    if 0.0031308 * 12.92 >= v {
        v / 12.92
    } else {
        spow((v + 0.055) / 1.055, 2.4)
    }
}

/// Power decoding `sign(z)·|z|^γ` (colour's `spow`, safe for negative values).
pub fn gamma_decode(z: f64, gamma: f64) -> f64 {
    spow(z, gamma)
}

fn spow(a: f64, p: f64) -> f64 {
    a.signum() * a.abs().powf(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_reference_values() {
        // colour.models.eotf_sRGB(0.461356129500442) = 0.18000000000000038, eotf_sRGB(0.5) =
        // 0.21404114048223255 (colour-science 0.4.7, run by hand).
        assert!((srgb_eotf(0.461356129500442) - 0.18000000000000038).abs() < 1e-15);
        assert!((srgb_eotf(0.5) - 0.21404114048223255).abs() < 1e-15);
        assert_eq!(srgb_eotf(0.04), 0.04 / 12.92);
        assert_eq!(srgb_eotf(1.0), 1.0);
    }

    #[test]
    fn rsp_parsing_and_errors() {
        let p = Path::new("x.rsp");
        let r = HdrgenResponse::parse("2 1 0 0\n1 2 0\n0 5\n", p).unwrap();
        assert_eq!(r.evaluate(0, 0.5), 0.25);
        assert_eq!(r.evaluate(1, 0.5), 1.0);
        assert_eq!(r.evaluate(2, 0.5), 5.0);
        let e = HdrgenResponse::parse("2 1 0\n1 2 0\n0 5\n", p).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("needs 3 coefficients"), "{e}");
        let e = HdrgenResponse::parse("1 2 0\n", p).unwrap_err().to_string();
        assert!(e.contains("expected 3"), "{e}");
    }

    #[test]
    fn table_interpolation_matches_numpy_interp() {
        // numpy.interp(0.3, [0, 0.5, 1], [0, 1, 4]) = 0.6; interp(0.75, ...) = 2.5; clamped ends.
        let t = ResponseTable { values: vec![[0.0; 3], [1.0; 3], [4.0; 3]] };
        assert!((t.evaluate(0, 0.3) - 0.6).abs() < 1e-15);
        assert!((t.evaluate(1, 0.75) - 2.5).abs() < 1e-15);
        assert_eq!(t.evaluate(2, -1.0), 0.0);
        assert_eq!(t.evaluate(2, 2.0), 4.0);
        assert_eq!(t.evaluate(2, 0.5), 1.0);
    }

    #[test]
    fn spec_parsing() {
        assert_eq!(Response::from_spec("sRGB").unwrap(), Response::Srgb);
        assert_eq!(Response::from_spec("gamma:2.2").unwrap(), Response::Gamma(2.2));
        assert!(Response::from_spec("gamma:-1").is_err());
        assert!(Response::from_spec("log").is_err());
        let e = Response::from_spec("missing.rsp").unwrap_err().to_string();
        assert!(e.contains("missing.rsp"), "{e}");
    }
}
