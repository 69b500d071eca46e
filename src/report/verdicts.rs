//! One verdict per capture, for the top of the HTML report and `summary.md`: the capture's
//! worst row, its verdict and what explains it (the explanation stage's selected model when it
//! is more than a plain scale, else the QA flags that name a cause).

use std::collections::BTreeMap;

use super::format;
use super::{ResultRow, VERDICT_ERROR, VERDICT_FAIL, VERDICT_PASS};
use crate::compare::FlagKind;

/// The verdict of one capture over all its rows.
#[derive(Debug, Clone)]
pub struct CaptureVerdict<'a> {
    /// Capture id.
    pub capture_id: &'a str,
    /// Worst verdict of its rows (`error` > `fail` > any other > `pass`).
    pub verdict: &'a str,
    /// The row that decides: the one with the worst verdict and, among those, the ratio
    /// farthest from 1 (|ln ratio|).
    pub worst: &'a ResultRow,
    /// Its rows, worst first.
    pub rows: Vec<&'a ResultRow>,
    /// Rows whose verdict is not `pass`.
    pub not_passing: usize,
}

/// Rank for ordering: errors, then failures, then other verdicts (e.g. inconclusive), then passes.
pub fn severity(verdict: &str) -> u8 {
    match verdict {
        VERDICT_ERROR => 0,
        VERDICT_FAIL => 1,
        VERDICT_PASS => 3,
        _ => 2,
    }
}

/// |ln ratio| of a row (how far its ratio is from 1), −1 without a finite ratio.
fn distance(r: &ResultRow) -> f64 {
    r.clipped_ratio.filter(|v| v.is_finite() && *v > 0.0).map_or(-1.0, |v| v.ln().abs())
}

/// Rows ordered worst first: by severity, then by distance of the ratio from 1, then by key.
pub fn worst_first<'a>(rows: impl IntoIterator<Item = &'a ResultRow>) -> Vec<&'a ResultRow> {
    let mut rows: Vec<&ResultRow> = rows.into_iter().collect();
    rows.sort_by(|a, b| {
        severity(&a.verdict)
            .cmp(&severity(&b.verdict))
            .then(distance(b).total_cmp(&distance(a)))
            .then_with(|| a.key().cmp(&b.key()))
    });
    rows
}

/// One verdict per capture, failures first (errors, fails, then passes), then by id.
pub fn capture_verdicts(rows: &[ResultRow]) -> Vec<CaptureVerdict<'_>> {
    let mut by_capture: BTreeMap<&str, Vec<&ResultRow>> = BTreeMap::new();
    for r in rows {
        by_capture.entry(r.capture_id.as_str()).or_default().push(r);
    }
    let mut out: Vec<CaptureVerdict> = by_capture
        .into_iter()
        .map(|(id, rows)| {
            let rows = worst_first(rows);
            let worst = rows[0];
            CaptureVerdict { capture_id: id, verdict: &worst.verdict, worst, not_passing: rows.iter().filter(|r| r.verdict != VERDICT_PASS).count(), rows }
        })
        .collect();
    out.sort_by(|a, b| severity(a.verdict).cmp(&severity(b.verdict)).then(a.capture_id.cmp(b.capture_id)));
    out
}

/// Flags that name a cause of a disagreement, in the order they are reported.
const CAUSES: [FlagKind; 8] = [
    FlagKind::SunUnresolved,
    FlagKind::ClippedHdri,
    FlagKind::Misaligned,
    FlagKind::NdFlatField,
    FlagKind::WhiteLevelGuessed,
    FlagKind::WhiteLevelSuspect,
    FlagKind::ExifMissing,
    FlagKind::ScaleDisagrees,
];

/// The selected model and its terms beyond the scale, e.g. `M1 (cos4_exponent 1.000 ± 0.005)`;
/// None for no model or the plain scale model M0.
pub fn model_note(row: &ResultRow) -> Option<String> {
    let ex = row.explain.as_ref()?;
    let model = ex.model.as_deref()?;
    if model == "M0" {
        return None;
    }
    let terms: Vec<String> = ex.terms.iter().filter(|t| t.parameter != "pred_over_raw").map(|t| format!("{} {} ± {}", t.parameter, format::fixed(t.estimate, 4), format::fixed(t.se, 2))).collect();
    Some(if terms.is_empty() { format!("model {model}") } else { format!("model {model} ({})", terms.join(", ")) })
}

/// What explains a row, in a few words: the error of a row that could not be checked; else the
/// selected model (if more than a scale) and the flags that name a cause; else the flags that say
/// the ratio is within the stated uncertainty; else the plain scale the M0 model measured.
/// `saturation_masks_error` comes last when raised: it names no cause, but says the clipped
/// ratio understates the disagreement, which a reader of the verdict table must not miss.
pub fn explanation(row: &ResultRow) -> String {
    if let Some(e) = &row.error {
        return format!("could not be checked: {e}");
    }
    let mut parts: Vec<String> = model_note(row).into_iter().collect();
    parts.extend(CAUSES.iter().filter(|k| row.flags.iter().any(|f| f.kind == **k)).map(|k| k.name().to_string()));
    if parts.is_empty() {
        parts.extend([FlagKind::MeterPrecision, FlagKind::WithinUncertainty].iter().filter(|k| row.flags.iter().any(|f| f.kind == **k)).map(|k| k.name().to_string()));
    }
    if parts.is_empty() {
        let ex = row.explain.as_ref();
        match (ex.and_then(|e| e.estimate("pred_over_raw")), ex.and_then(|e| e.model_error.as_deref())) {
            (Some((est, se)), _) => parts.push(format!("uniform scale pred/raw {} ± {} (model M0): no flag names a cause", format::fixed(est, 4), format::fixed(se, 2))),
            (None, Some(err)) => parts.push(format!("no model: {err}")),
            (None, None) => parts.push("no flag names a cause".into()),
        }
    }
    if row.flags.iter().any(|f| f.kind == FlagKind::SaturationMasksError) {
        parts.push(format!("{} (the clipped ratio understates it)", FlagKind::SaturationMasksError.name()));
    }
    parts.join(" · ")
}

/// `frame 0 · exact` (or `capture` for a row that is not a frame).
pub fn row_label(row: &ResultRow) -> String {
    match (row.frame, row.method.as_deref()) {
        (Some(f), Some(m)) => format!("frame {f} · {m}"),
        (Some(f), None) => format!("frame {f}"),
        (None, _) => "capture".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::Flag;

    fn row(id: &str, frame: usize, ratio: f64, verdict: &str) -> ResultRow {
        ResultRow { capture_id: id.into(), frame: Some(frame), method: Some("exact".into()), clipped_ratio: Some(ratio), verdict: verdict.into(), ..Default::default() }
    }

    #[test]
    fn captures_are_ordered_errors_then_failures_and_keep_their_worst_row() {
        let rows = vec![
            row("a-pass", 0, 0.99, VERDICT_PASS),
            row("b-fail", 0, 1.2, VERDICT_FAIL),
            row("b-fail", 1, 0.7, VERDICT_FAIL),
            row("b-fail", 2, 1.01, VERDICT_PASS),
            ResultRow::failed("c-error", "m.toml", "bad".into()),
        ];
        let v = capture_verdicts(&rows);
        let ids: Vec<&str> = v.iter().map(|c| c.capture_id).collect();
        assert_eq!(ids, ["c-error", "b-fail", "a-pass"]);
        // |ln 0.7| = 0.357 > |ln 1.2| = 0.182: frame 1 is the worst row.
        assert_eq!(v[1].worst.frame, Some(1));
        assert_eq!(v[1].not_passing, 2);
        assert_eq!(v[1].verdict, VERDICT_FAIL);
        assert!(explanation(v[0].worst).starts_with("could not be checked: bad"));
    }

    #[test]
    fn explanation_names_causal_flags_before_uncertainty_flags() {
        let mut r = row("x", 0, 1.67, VERDICT_FAIL);
        r.flags = vec![
            Flag { kind: FlagKind::LensDefaultsUsed, evidence: String::new() },
            Flag { kind: FlagKind::WithinUncertainty, evidence: String::new() },
            Flag { kind: FlagKind::ClippedHdri, evidence: String::new() },
            Flag { kind: FlagKind::SunUnresolved, evidence: String::new() },
        ];
        assert_eq!(explanation(&r), "sun_unresolved · clipped_hdri");
        r.flags.retain(|f| f.kind == FlagKind::WithinUncertainty);
        assert_eq!(explanation(&r), "within_uncertainty");
    }

    #[test]
    fn saturation_masks_error_is_named_after_the_cause_it_hides() {
        let mut r = row("x", 0, 1.07, VERDICT_FAIL);
        r.flags = vec![Flag { kind: FlagKind::SaturationMasksError, evidence: String::new() }, Flag { kind: FlagKind::LensDefaultsUsed, evidence: String::new() }];
        assert_eq!(explanation(&r), "no flag names a cause · saturation_masks_error (the clipped ratio understates it)");
        r.flags.push(Flag { kind: FlagKind::NdFlatField, evidence: String::new() });
        assert_eq!(explanation(&r), "nd_flat_field · saturation_masks_error (the clipped ratio understates it)");
    }

    #[test]
    fn scale_disagrees_is_named_as_a_cause_before_meter_precision() {
        let mut r = row("x", 0, 1.02, VERDICT_FAIL);
        r.flags = vec![Flag { kind: FlagKind::MeterPrecision, evidence: String::new() }, Flag { kind: FlagKind::ScaleDisagrees, evidence: String::new() }];
        assert_eq!(explanation(&r), "scale_disagrees");
    }
}
