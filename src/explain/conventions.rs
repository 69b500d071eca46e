//! A render's ratio in the renderer's terms: when the fitted scale pred/render sits within
//! 2 SE of a known difference between luxcheck's ISO 12232 camera and an engine's exposure
//! code, the report names the difference with its factor.
//!
//! luxcheck predicts `H·S/78` with the lens's own `q = π/4 · T · f_v · cos⁴θ` and `(F/i)²`
//! (ISO 12232:2019 §4 eq. 1–2, §6.2). The differences, as factors of pred/render:
//! * **q = 0.65** — Lagarde & de Rousiers 2014 §4.3 (and ISO 12232's rounded standard q) write
//!   `pixel = L / (78/(100 q) · 2^EV100)` with q = 0.65 and no `(F/i)²`: pred/render =
//!   `q_lens (F/i)² / 0.65` ([`engine_factor`]).
//! * **missing saturation factor** — `78/(100 · 0.65) = 1.2` left out (`pixel = L / 2^EV100`,
//!   as Unreal 5 does): the render is 1.2× brighter, pred/render × 1/1.2.
//! * **SOS instead of SBS** — ISO 12232:2019 standard output sensitivity `S_SOS = 10 / H_SOS`
//!   puts mid grey 0.18 (sRGB code 118/255) at `H = 10/S`, so saturation lies at
//!   `H = 10/(0.18 S)` instead of the saturation-based `78/S` (§6.2): the render is
//!   `78 · 0.18 / 10 = 1.404`× brighter (or darker, the other way round). Lagarde &
//!   de Rousiers 2014 §4.3 discuss both and choose SBS.
//! * **one stop of exposure compensation** applied twice, left out or with the wrong sign: × 2^±1.
//! * **K = 12.5 vs 14** — the reflected-light meter constant (ISO 2720; Canon, Nikon, Sekonic use
//!   12.5, Minolta, Kenko, Pentax 14) when EV100 comes from `log2(L S / K)`: × (12.5/14)^±1.
//!
//! Every difference may come on its own or on top of the q = 0.65 base. Tested in
//! `tests/render_frame.rs` and below against factors computed from the constants by hand.

use serde::{Deserialize, Serialize};

/// The engines' rounded lens factor (ISO 12232 standard q; Lagarde & de Rousiers 2014 §4.3).
pub const ENGINE_Q: f64 = 0.65;
/// Saturation-based speed constant, ISO 12232:2019 §6.2 (`S_sat = 78 / H_sat`).
pub const SBS_CONSTANT: f64 = 78.0;
/// Standard output sensitivity constant, ISO 12232:2019 (`S_SOS = 10 / H_SOS`).
pub const SOS_CONSTANT: f64 = 10.0;
/// Linear output of the SOS reference exposure (mid grey, sRGB code 118 of 255).
pub const SOS_MID_GREY: f64 = 0.18;
/// Reflected-light meter constants K of ISO 2720 in use (cd·s/m²).
pub const METER_K: [f64; 2] = [12.5, 14.0];
/// Fits within this many standard errors of the fitted scale count.
pub const FIT_SE: f64 = 2.0;
/// Relative floor added in quadrature to the fitted scale's SE: how well luxcheck reproduces
/// a renderer's frame at all (panorama resampling, 4×4 supersampling against a renderer's
/// pixel filter). Against Mitsuba 3 the scale agreed to 0.021 % worst over 12 views
/// (`scripts/crosscheck_mitsuba.py`) while the fit's own SE was 0.002–0.011 %; 0.05 % keeps
/// the smallest difference named here (q = 0.65 vs 0.6516, 0.24 %) resolvable at 2 SE.
pub const SCALE_SE_FLOOR: f64 = 5e-4;

/// The engine's saturation factor `78 / (100 · 0.65)` = 1.2.
pub fn engine_saturation_factor() -> f64 {
    SBS_CONSTANT / (100.0 * ENGINE_Q)
}

/// pred/render for an engine writing `L / (1.2 · 2^EV100)` against luxcheck's lens with factor
/// `q` and `(F/i)²` = `f_over_i_sq` (Lagarde & de Rousiers 2014 §4.3 vs ISO 12232:2019 §4).
///
/// ```
/// let g = luxcheck::explain::conventions::engine_factor(0.6515748344849076, 1.0);
/// assert!((g - 1.0024228222844733).abs() < 1e-15);
/// ```
pub fn engine_factor(q: f64, f_over_i_sq: f64) -> f64 {
    q * f_over_i_sq / ENGINE_Q
}

/// A named convention difference the fitted scale sits on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConventionMatch {
    /// Short name, e.g. `q_0.65+missing_saturation_factor`.
    pub name: String,
    /// Its factor of pred/render.
    #[serde(with = "crate::util::float_json::number")]
    pub factor: f64,
    /// Standard errors between the fitted scale and the factor (ln scale).
    #[serde(with = "crate::util::float_json::number")]
    pub z: f64,
    /// What the renderer did, in its terms, with the factor.
    pub description: String,
}

/// Every candidate (name, factor of pred/render, description) for a lens of factor `q` and
/// `(F/i)²`; the first is "no difference".
pub fn candidates(q: f64, f_over_i_sq: f64) -> Vec<(String, f64, String)> {
    let g = engine_factor(q, f_over_i_sq);
    let sat = engine_saturation_factor();
    let sos = SBS_CONSTANT * SOS_MID_GREY / SOS_CONSTANT;
    let k = METER_K[0] / METER_K[1];
    let bases = [
        ("", 1.0, String::new()),
        ("q_0.65", g, format!("the renderer uses q = 0.65 and no (F/i)² where luxcheck's lens has q = π/4·T·f_v·cos⁴θ = {q:.6} and (F/i)² = {f_over_i_sq:.6} (× {g:.5})")),
    ];
    let differences = [
        ("", 1.0, String::new()),
        ("missing_saturation_factor", 1.0 / sat, "the 78/(100·q) = 1.2 saturation factor is left out (pixel = L / 2^EV100 instead of L / (1.2 · 2^EV100)): × 1/1.2".to_string()),
        ("sos_instead_of_sbs", 1.0 / sos, format!("saturation follows standard output sensitivity (S = 10/H at mid grey 0.18) instead of saturation-based speed (S = 78/H_sat): × 1/{sos:.3}")),
        ("sbs_instead_of_sos", sos, format!("saturation-based speed where standard output sensitivity was meant: × {sos:.3}")),
        ("one_stop_brighter", 0.5, "one stop of exposure compensation too many (the render is 2× brighter): × 1/2".to_string()),
        ("one_stop_darker", 2.0, "one stop of exposure compensation too few (the render is 2× darker): × 2".to_string()),
        ("meter_k_14", k, "EV100 from a reflected-light meter with K = 14 instead of 12.5: × 12.5/14".to_string()),
        ("meter_k_12.5", 1.0 / k, "EV100 from a reflected-light meter with K = 12.5 instead of 14: × 14/12.5".to_string()),
    ];
    let mut out = Vec::new();
    for (bn, bf, bd) in &bases {
        for (dn, df, dd) in &differences {
            let name = [*bn, *dn].iter().filter(|s| !s.is_empty()).copied().collect::<Vec<_>>().join("+");
            let description = [bd.as_str(), dd.as_str()].iter().filter(|s| !s.is_empty()).copied().collect::<Vec<_>>().join("; and ");
            out.push((name, bf * df, description));
        }
    }
    out
}

/// The convention difference nearest to the fitted scale `estimate ± se` (pred/render) within
/// [`FIT_SE`] standard errors (relative SE `√((se/estimate)² + SCALE_SE_FLOOR²)`), or `None`
/// when none fits or "no difference" fits best.
pub fn name_convention(estimate: f64, se: f64, q: f64, f_over_i_sq: f64) -> Option<ConventionMatch> {
    if !(estimate > 0.0 && se >= 0.0 && estimate.is_finite() && se.is_finite()) {
        return None;
    }
    let rel_se = ((se / estimate).powi(2) + SCALE_SE_FLOOR.powi(2)).sqrt();
    let (name, factor, description, z) = candidates(q, f_over_i_sq)
        .into_iter()
        .map(|(n, f, d)| {
            let z = (estimate / f).ln() / rel_se;
            (n, f, d, z)
        })
        .min_by(|a, b| a.3.abs().total_cmp(&b.3.abs()))?;
    (z.abs() <= FIT_SE && !name.is_empty()).then_some(ConventionMatch { name, factor, z, description })
}

/// One convention's exposure multiplier (pixel = L × multiplier) at an EV100.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExposureMultiplier {
    /// Convention name.
    pub name: String,
    /// Its formula.
    pub formula: String,
    /// pixel = L × this (1/cd·m⁻²).
    #[serde(with = "crate::util::float_json::number")]
    pub multiplier: f64,
}

/// The exposure multiplier of each convention at `ev100`, for a lens of factor `q` and
/// `(F/i)²` = `f_over_i_sq` (S = 100 so that N²/t = 2^EV100):
/// ISO 12232 SBS with the lens (`q (F/i)² · 100 / (78 · 2^EV100)`, what luxcheck predicts);
/// Lagarde & de Rousiers 2014 §4.3 / Filament / UE4 / HDRP (`1 / (1.2 · 2^EV100)`); the same
/// with the lens's q (colour-hdri `photometric_exposure_scale_factor_Lagarde2014`); Unreal 5
/// (`1 / 2^EV100`); standard output sensitivity (`0.18 · 100 q / (10 · 2^EV100)`, q = 0.65);
/// average luminance with K = 12.5 and K = 14 (`100 / (K · 2^EV100)`, ISO 2720).
///
/// ```
/// let m = luxcheck::explain::conventions::exposure_multipliers(0.0, 0.65, 1.0);
/// let engine = m.iter().find(|c| c.name == "lagarde2014_engine").unwrap();
/// assert!((engine.multiplier - 1.0 / 1.2).abs() < 1e-15);
/// ```
pub fn exposure_multipliers(ev100: f64, q: f64, f_over_i_sq: f64) -> Vec<ExposureMultiplier> {
    let e = 2f64.powf(ev100);
    let m = |name: &str, formula: &str, multiplier: f64| ExposureMultiplier { name: name.into(), formula: formula.into(), multiplier };
    vec![
        m("iso12232_sbs_lens", "q (F/i)² · 100 / (78 · 2^EV100) (luxcheck's prediction)", q * f_over_i_sq * 100.0 / (SBS_CONSTANT * e)),
        m("lagarde2014_engine", "1 / (1.2 · 2^EV100) (q = 0.65: Frostbite, Filament, UE4, HDRP)", 1.0 / (engine_saturation_factor() * e)),
        m("lagarde2014_lens_q", "1 / (78/(100 q) · 2^EV100) (colour-hdri, lens q)", 100.0 * q / (SBS_CONSTANT * e)),
        m("unreal5", "1 / 2^EV100 (saturation factor left out)", 1.0 / e),
        m("sos", "0.18 · 100 · 0.65 / (10 · 2^EV100) (standard output sensitivity)", SOS_MID_GREY * 100.0 * ENGINE_Q / (SOS_CONSTANT * e)),
        m("average_luminance_k12.5", "100 / (12.5 · 2^EV100) = 1 / 2^(EV100 − 3) (average luminance → 1.0)", 100.0 / (METER_K[0] * e)),
        m("average_luminance_k14", "100 / (14 · 2^EV100) (average luminance → 1.0)", 100.0 / (METER_K[1] * e)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q: f64 = 0.6515748344849076;

    #[test]
    fn exposure_multipliers_at_ev100_0_are_the_hand_computed_constants() {
        // At EV100 = 0: 1/1.2, 1, 0.18·65/10 = 1.17, 1/12.5 ·100 = 8, 100/14.
        let m = exposure_multipliers(0.0, 0.65, 1.0);
        let get = |n: &str| m.iter().find(|c| c.name == n).unwrap().multiplier;
        assert!((get("lagarde2014_engine") - 1.0 / 1.2).abs() < 1e-15);
        assert!((get("iso12232_sbs_lens") - 1.0 / 1.2).abs() < 1e-15);
        assert_eq!(get("unreal5"), 1.0);
        assert!((get("sos") - 1.17).abs() < 1e-12);
        assert!((get("average_luminance_k12.5") - 8.0).abs() < 1e-12);
        assert!((get("average_luminance_k14") - 100.0 / 14.0).abs() < 1e-12);
        // One EV halves every multiplier.
        let m1 = exposure_multipliers(1.0, 0.65, 1.0);
        assert!(m1.iter().zip(&m).all(|(a, b)| (a.multiplier * 2.0 - b.multiplier).abs() < 1e-15));
    }

    #[test]
    fn engine_saturation_factor_is_1_2() {
        // 78 / 65 = 1.2 exactly in decimal; f64 division rounds once.
        assert!((engine_saturation_factor() - 1.2).abs() < 1e-15);
    }

    #[test]
    fn missing_1_2_on_the_q_base_is_named_with_its_factor() {
        // pred/render of an engine that wrote L / 2^EV100, luxcheck's q = 0.65157, F/i = 1:
        // q / 0.65 / 1.2 = q · 100 / 78, by hand.
        let expected = Q * 100.0 / 78.0;
        let m = name_convention(expected * 1.0005, 0.001, Q, 1.0).expect("a convention fits");
        assert_eq!(m.name, "q_0.65+missing_saturation_factor");
        assert!((m.factor - expected).abs() < 1e-12);
        assert!(m.description.contains("1.2"), "{}", m.description);
    }

    #[test]
    fn the_correct_engine_render_is_named_q_0_65_and_agreement_is_not_named() {
        let g = Q / 0.65;
        assert_eq!(name_convention(g, 2e-4, Q, 1.0).unwrap().name, "q_0.65");
        // Within 2 SE of 1 (and nearer than q_0.65): no difference to name.
        assert_eq!(name_convention(1.0001, 2e-4, Q, 1.0), None);
        // The SE floor: a fit SE of 1e-6 still accepts q_0.65 0.03 % off (0.6 floor SE).
        assert_eq!(name_convention(g * 1.0003, 1e-6, Q, 1.0).unwrap().name, "q_0.65");
    }

    #[test]
    fn a_ratio_far_from_every_convention_is_not_named() {
        // 1.14 is 1.8 % from K = 14/12.5 = 1.12: 33 SE away at SE 2e-4 with the 5e-4 floor.
        assert_eq!(name_convention(1.14, 2e-4, Q, 1.0), None);
    }

    #[test]
    fn sos_and_one_stop_and_meter_k_factors_are_the_stated_constants() {
        let names: Vec<(String, f64)> = candidates(0.65, 1.0).into_iter().map(|(n, f, _)| (n, f)).collect();
        let get = |n: &str| names.iter().find(|(m, _)| m == n).unwrap().1;
        assert!((get("sbs_instead_of_sos") - 1.404).abs() < 1e-12);
        assert_eq!(get("one_stop_darker"), 2.0);
        assert!((get("meter_k_12.5") - 1.12).abs() < 1e-12);
        assert_eq!(get("q_0.65"), 1.0);
    }
}
