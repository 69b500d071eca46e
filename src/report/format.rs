//! Number formatting shared by the HTML, Markdown and JUnit reports: fixed notation (never
//! `1.361357e1`), a stated number of significant digits, and the unit after the number
//! (SI brochure, 9th ed., §5.4.3: a space between number and unit).

/// Shown for a missing or non-finite value.
pub const MISSING: &str = "—";

/// `v` in fixed notation with `sig` significant digits (at least one; integers keep all their
/// digits, e.g. `fixed(12000.0, 4)` = `12000`, `fixed(6.536e-4, 3)` = `0.000654`).
pub fn fixed(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return MISSING.into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1) as i32;
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - magnitude).clamp(0, 15) as usize;
    let s = format!("{v:.decimals$}");
    // Rounding can carry into a new digit (9.9996 → 10.000): one decimal too many then.
    let rounded: f64 = s.parse().unwrap_or(v);
    if decimals > 0 && rounded != 0.0 && rounded.abs().log10().floor() as i32 > magnitude {
        let d = decimals - 1;
        return format!("{v:.d$}");
    }
    s
}

/// An optional value with `sig` significant digits, or [`MISSING`].
pub fn opt_fixed(v: Option<f64>, sig: usize) -> String {
    v.map_or_else(|| MISSING.into(), |x| fixed(x, sig))
}

/// A value with exactly `decimals` decimals (ratios: 4), or [`MISSING`].
pub fn decimals(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => MISSING.into(),
    }
}

/// A ratio pred/raw: 4 decimals.
pub fn ratio(v: Option<f64>) -> String {
    decimals(v, 4)
}

/// A ratio's 95 % interval `low–high` (4 decimals each).
pub fn interval(low: Option<f64>, high: Option<f64>) -> String {
    if low.is_some_and(f64::is_finite) || high.is_some_and(f64::is_finite) {
        format!("{}–{}", ratio(low), ratio(high))
    } else {
        MISSING.into()
    }
}

/// An illuminance in lux, 4 significant digits: `12000 lx`, `13.61 lx`.
pub fn lux(v: Option<f64>) -> String {
    with_unit(v, 4, "lx")
}

/// A luminance in cd/m², 4 significant digits.
pub fn luminance(v: Option<f64>) -> String {
    with_unit(v, 4, "cd/m²")
}

/// A photometric exposure in lx·s, 4 significant digits.
pub fn exposure(v: Option<f64>) -> String {
    with_unit(v, 4, "lx·s")
}

/// A share in percent (`v` = 0.0123 → `1.23 %`), `sig` significant digits; 0 stays `0 %`.
pub fn percent(v: Option<f64>, sig: usize) -> String {
    with_unit(v.map(|x| 100.0 * x), sig, "%")
}

/// An exposure time: `1/250 s` when 1/t is a whole number ≥ 2 (to 1e-6, as EXIF rationals
/// give it), else seconds with 4 significant digits.
pub fn exposure_time(v: Option<f64>) -> String {
    match v {
        Some(t) if t.is_finite() && t > 0.0 && t < 1.0 => {
            let inv = 1.0 / t;
            let n = inv.round();
            if n >= 2.0 && ((inv - n) / n).abs() < 1e-6 {
                format!("1/{n:.0} s")
            } else {
                format!("{} s", fixed(t, 4))
            }
        }
        other => with_unit(other, 4, "s"),
    }
}

fn with_unit(v: Option<f64>, sig: usize, unit: &str) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{} {unit}", fixed(x, sig)),
        _ => MISSING.into(),
    }
}

/// A row's clipped ratio as the reports show it: `1.0657`, or `≥ 1.6751` / `≤ 0.6000` when it
/// is only a bound on the true ratio (`clipped_ratio_bound`,
/// [`crate::compare::Metrics::clipped_ratio_bound`]).
pub fn clipped_ratio(row: &crate::results::ResultRow) -> String {
    match row.clipped_ratio_bound.as_deref().and_then(crate::compare::RatioBound::from_name) {
        Some(bound) => format!("{} {}", bound.symbol(), ratio(row.clipped_ratio)),
        None => ratio(row.clipped_ratio),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_keeps_significant_digits_without_exponents() {
        assert_eq!(fixed(13.61357, 4), "13.61");
        assert_eq!(fixed(1000.0, 4), "1000");
        assert_eq!(fixed(12000.0, 4), "12000");
        assert_eq!(fixed(6.536296e-4, 3), "0.000654");
        assert_eq!(fixed(-0.0123456, 2), "-0.012");
        assert_eq!(fixed(0.0, 4), "0");
        assert_eq!(fixed(f64::NAN, 4), MISSING);
        // Carry into a new digit keeps the digit count: 9.99996 at 4 digits is 10.00.
        assert_eq!(fixed(9.99996, 4), "10.00");
        assert!(!fixed(1.361357e13, 4).contains('e'));
    }

    #[test]
    fn units_follow_the_number() {
        assert_eq!(lux(Some(12000.0)), "12000 lx");
        assert_eq!(luminance(Some(2.5e4)), "25000 cd/m²");
        assert_eq!(exposure(Some(0.78)), "0.7800 lx·s");
        assert_eq!(percent(Some(0.0123), 3), "1.23 %");
        assert_eq!(ratio(Some(1.67612)), "1.6761");
        assert_eq!(interval(Some(0.99961), Some(1.0008)), "0.9996–1.0008");
        assert_eq!(lux(None), MISSING);
    }

    #[test]
    fn exposure_times_read_as_marked_fractions() {
        assert_eq!(exposure_time(Some(1.0 / 250.0)), "1/250 s");
        assert_eq!(exposure_time(Some(0.004)), "1/250 s");
        assert_eq!(exposure_time(Some(0.3)), "0.3000 s");
        assert_eq!(exposure_time(Some(0.0097)), "0.009700 s");
        assert_eq!(exposure_time(Some(2.0)), "2.000 s");
    }

    #[test]
    fn a_bounded_clipped_ratio_is_shown_with_its_inequality() {
        let mut row = crate::results::ResultRow { clipped_ratio: Some(1.675055), ..Default::default() };
        assert_eq!(clipped_ratio(&row), "1.6751");
        row.clipped_ratio_bound = Some("lower".into());
        assert_eq!(clipped_ratio(&row), "≥ 1.6751");
        row.clipped_ratio_bound = Some("upper".into());
        assert_eq!(clipped_ratio(&row), "≤ 1.6751");
    }
}
