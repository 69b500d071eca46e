//! The one parser of numbers written as a decimal or a fraction: `0.004`, `1/250`, `1/3.2`,
//! `2.8`, `8`. Manifests (exposure times as text), EXIF rationals ([`crate::raw::Rational`])
//! and command-line flags (`--exposure-time`) all read through [`parse_fraction`], so they
//! accept the same text and fail with the same message.
//!
//! Each side of the `/` is read as Rust reads an `f64` (`str::parse`, IEEE 754 round to
//! nearest), and must be finite; the denominator must not be zero. The value is one division
//! `numerator / denominator` of those two f64 (a decimal without `/` is its own f64). When
//! both sides are plain decimals (`-12.5`, no exponent, at most 18 digits) the fraction is also
//! kept exactly, as integers, for writers that store rationals (EXIF's 28/10 for `2.8`).

/// A number as written: numerator over denominator (1 when no `/` was written).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fraction {
    /// The numerator as an f64.
    pub numerator: f64,
    /// The denominator as an f64 (never 0).
    pub denominator: f64,
    /// The exact fraction (numerator, denominator) when both sides are plain decimals that
    /// fit: `2.8` → (28, 10), `1/250` → (1, 250), `1/3.2` → (10, 32).
    pub exact: Option<(i64, i64)>,
}

impl Fraction {
    /// The value `numerator / denominator` (one IEEE division).
    pub fn value(&self) -> f64 {
        self.numerator / self.denominator
    }
}

/// What was wrong with the text; one message shape for every caller.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FractionError {
    /// Not a finite number or a fraction of two.
    #[error("`{0}` is not a number: expected a number or a fraction such as 0.004, 1/250 or 1/3.2")]
    NotANumber(String),
    /// The denominator is zero.
    #[error("`{0}` divides by zero: expected a number or a fraction such as 0.004, 1/250 or 1/3.2")]
    ZeroDenominator(String),
}

/// Parses `"0.004"`, `"1/250"`, `"1/3.2"`, `" 8 "` (see the module notes).
///
/// ```
/// use luxcheck::numeric::parse_fraction;
/// let t = parse_fraction("1/250").unwrap();
/// assert_eq!((t.value(), t.exact), (0.004, Some((1, 250))));
/// assert_eq!(parse_fraction("2.8").unwrap().exact, Some((28, 10)));
/// assert_eq!(parse_fraction("1/3.2").unwrap().value(), 1.0 / 3.2);
/// assert!(parse_fraction("1/0").is_err() && parse_fraction("f/8").is_err());
/// ```
pub fn parse_fraction(text: &str) -> Result<Fraction, FractionError> {
    let s = text.trim();
    let bad = || FractionError::NotANumber(s.to_string());
    let number = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(bad);
    let (num_text, den_text) = s.split_once('/').unwrap_or((s, "1"));
    let (numerator, denominator) = (number(num_text)?, number(den_text)?);
    if denominator == 0.0 {
        return Err(FractionError::ZeroDenominator(s.to_string()));
    }
    let exact = match (decimal(num_text), decimal(den_text)) {
        (Some((n, n_scale)), Some((d, d_scale))) => {
            // n·10^-a / (d·10^-b) = (n·10^b) / (d·10^a)
            let num = 10i64.checked_pow(d_scale).and_then(|p| n.checked_mul(p));
            let den = 10i64.checked_pow(n_scale).and_then(|p| d.checked_mul(p));
            num.zip(den)
        }
        _ => None,
    };
    Ok(Fraction { numerator, denominator, exact })
}

/// A plain decimal `[+-]digits[.digits]` as (mantissa, digits after the point), exactly.
fn decimal(text: &str) -> Option<(i64, u32)> {
    let t = text.trim();
    let (negative, unsigned) = match t.as_bytes().first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    let (int, frac) = unsigned.split_once('.').unwrap_or((unsigned, ""));
    let digits = int.len() + frac.len();
    if digits == 0 || digits > 18 || !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) {
        return None;
    }
    let mantissa: i64 = format!("{int}{frac}").parse().ok()?;
    Some((if negative { -mantissa } else { mantissa }, frac.len() as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_and_fractions_give_the_f64_of_their_text() {
        // Exact equality: one IEEE division of correctly rounded operands, as written.
        assert_eq!(parse_fraction("1/250").unwrap().value(), 1.0 / 250.0);
        assert_eq!(parse_fraction("0.004").unwrap().value(), 0.004);
        assert_eq!(parse_fraction(" 30 ").unwrap().value(), 30.0);
        assert_eq!(parse_fraction("2.5/1000").unwrap().value(), 2.5 / 1000.0);
        assert_eq!(parse_fraction("1 / 3.2").unwrap().value(), 1.0 / 3.2);
        assert_eq!(parse_fraction("1e-3").unwrap().value(), 0.001);
    }

    #[test]
    fn plain_decimals_are_kept_exactly() {
        assert_eq!(parse_fraction("2.8").unwrap().exact, Some((28, 10)));
        assert_eq!(parse_fraction("28/10").unwrap().exact, Some((28, 10)));
        assert_eq!(parse_fraction("8").unwrap().exact, Some((8, 1)));
        assert_eq!(parse_fraction("-0.5").unwrap().exact, Some((-5, 10)));
        assert_eq!(parse_fraction("1/3.2").unwrap().exact, Some((10, 32)));
        assert_eq!(parse_fraction("1e-3").unwrap().exact, None);
    }

    #[test]
    fn bad_text_is_one_error_naming_the_text() {
        for bad in ["", "abc", "1/x", "f/8", "nan", "inf", "1/2/3", "/4"] {
            let e = parse_fraction(bad).unwrap_err().to_string();
            assert!(e.contains("is not a number") && e.contains("1/250"), "{bad}: {e}");
        }
        assert_eq!(
            parse_fraction("1/0").unwrap_err().to_string(),
            "`1/0` divides by zero: expected a number or a fraction such as 0.004, 1/250 or 1/3.2"
        );
    }
}
