//! Checked numbers from text, for command-line flags and any other front end: each parser
//! says what it expected in its error (`"-1 is invalid: expected a positive, finite
//! number"`). Fractions (`1/250`, `1/3.2`) are read by [`crate::numeric::parse_fraction`].

use crate::numeric::{parse_fraction, Fraction};

fn number(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("`{s}` is not a number"))
}

fn checked(s: &str, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, String> {
    let v = number(s)?;
    if ok(v) {
        Ok(v)
    } else {
        Err(format!("{v} is invalid: expected {expected}"))
    }
}

/// A positive, finite number.
pub fn parse_positive(s: &str) -> Result<f64, String> {
    checked(s, |v| v.is_finite() && v > 0.0, "a positive, finite number")
}

/// A finite number ≥ 0.
pub fn parse_non_negative(s: &str) -> Result<f64, String> {
    checked(s, |v| v.is_finite() && v >= 0.0, "a finite number ≥ 0")
}

/// A finite number.
pub fn parse_finite(s: &str) -> Result<f64, String> {
    checked(s, f64::is_finite, "a finite number")
}

/// A factor in (0, 1] (a transmission, a vignetting factor).
pub fn parse_unit_factor(s: &str) -> Result<f64, String> {
    checked(s, |v| v.is_finite() && v > 0.0 && v <= 1.0, "a factor in (0, 1]")
}

/// An angle off an axis in (−90, 90) degrees.
pub fn parse_off_axis_angle(s: &str) -> Result<f64, String> {
    checked(s, |v| v.is_finite() && v.abs() < 90.0, "an angle in (-90, 90) degrees")
}

/// An exposure time in seconds as written: `0.004`, `1/250`, `2.5/1000` or `1/3.2`
/// ([`parse_fraction`]), with a positive numerator and a positive, finite value.
pub fn parse_exposure_time_fraction(s: &str) -> Result<Fraction, String> {
    let f = parse_fraction(s).map_err(|e| e.to_string())?;
    let v = f.value();
    if v.is_finite() && v > 0.0 && f.numerator > 0.0 {
        Ok(f)
    } else {
        Err(format!("{v} s is invalid: expected a positive, finite time (e.g. 0.004 or 1/250)"))
    }
}

/// An exposure time in seconds ([`parse_exposure_time_fraction`]'s value).
pub fn parse_exposure_time(s: &str) -> Result<f64, String> {
    parse_exposure_time_fraction(s).map(|f| f.value())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_time_accepts_fractions_and_decimals() {
        assert_eq!(parse_exposure_time("1/250").unwrap(), 1.0 / 250.0);
        assert_eq!(parse_exposure_time("0.004").unwrap(), 0.004);
        assert_eq!(parse_exposure_time(" 30 ").unwrap(), 30.0);
        assert_eq!(parse_exposure_time("1/3.2").unwrap(), 1.0 / 3.2);
        for bad in ["0", "-1/250", "-1/-250", "1/0", "nan", "inf", "abc", "1/x"] {
            assert!(parse_exposure_time(bad).is_err(), "{bad}");
        }
        assert!(parse_exposure_time("1/0").unwrap_err().contains("divides by zero"));
    }

    #[test]
    fn range_errors_say_what_was_expected() {
        assert_eq!(parse_positive("-1").unwrap_err(), "-1 is invalid: expected a positive, finite number");
        assert_eq!(parse_unit_factor("1.5").unwrap_err(), "1.5 is invalid: expected a factor in (0, 1]");
        assert_eq!(parse_off_axis_angle("90").unwrap_err(), "90 is invalid: expected an angle in (-90, 90) degrees");
        assert_eq!(parse_non_negative("x").unwrap_err(), "`x` is not a number");
        assert_eq!(parse_finite("-2.5"), Ok(-2.5));
    }
}
