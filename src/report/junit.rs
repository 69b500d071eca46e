//! `junit.xml`: the run as JUnit XML for CI systems (Jenkins, GitLab, GitHub Actions test
//! reporters), in the schema of the Jenkins xUnit plugin (`scripts/schemas/junit-10.xsd`, the
//! Ant/Surefire format those systems read).
//!
//! One `testsuite` per run; one `testcase` per capture × frame × method with `classname` = the
//! capture and `name` = frame and method. A row whose tier is worse than required has a
//! `failure` (tier, ratio, CI, flags, selected model, budget); a row that could not be checked has
//! an `error`; any other non-passing verdict is `skipped` with its reason. `time` of a testcase
//! is its share of the capture's wall time (the capture's seconds over its rows, so the cases of a
//! capture add up to it); the suite's `time` is the run's wall time.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::format::{self, ratio};
use super::verdicts::{model_note, row_label};
use super::{ResultRow, RunSummary, VERDICT_ERROR, VERDICT_FAIL, VERDICT_PASS};

/// File name inside a run folder.
pub const JUNIT_FILE: &str = "junit.xml";

/// Escapes text for an XML attribute or text node, and drops the characters XML 1.0 forbids
/// (C0 controls other than tab, newline and carriage return).
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c if (c as u32) < 0x20 || c == '\u{fffe}' || c == '\u{ffff}' => {}
            c => out.push(c),
        }
    }
    out
}

/// Seconds as JUnit writes them: fixed, 3 decimals, never negative or non-finite.
fn seconds(t: f64) -> String {
    format!("{:.3}", if t.is_finite() { t.max(0.0) } else { 0.0 })
}

/// The required tier of the run (parameter `require_tier`).
fn required_tier(summary: &RunSummary) -> String {
    summary.parameters.get("require_tier").and_then(|v| v.as_str()).unwrap_or("?").to_string()
}

/// The one-line message of a failing row: tier, ratio, CI, flags, selected model and budget.
pub fn failure_message(row: &ResultRow, required: &str) -> String {
    let flags = if row.flags.is_empty() { "none".to_string() } else { row.flag_names().replace(';', ", ") };
    let ex = row.explain.as_ref();
    let model = match (model_note(row), ex.and_then(|e| e.model.as_deref()), ex.and_then(|e| e.model_error.as_deref())) {
        (Some(note), _, _) => note,
        (None, Some(m), _) => match ex.and_then(|e| e.estimate("pred_over_raw")) {
            Some((est, se)) => format!("model {m} (pred_over_raw {} ± {})", format::fixed(est, 4), format::fixed(se, 2)),
            None => format!("model {m}"),
        },
        (None, None, Some(err)) => format!("no model ({err})"),
        (None, None, None) => "no model (explanation stage off)".into(),
    };
    let budget = ex.and_then(|e| e.budget.as_ref()).map(|b| format!("; budget 95 % {}–{}", ratio(Some(b.low)), ratio(Some(b.high)))).unwrap_or_default();
    format!(
        "tier {} (required {required}): ratio {} (95 % CI {}); flags: {flags}; {model}{budget}",
        row.tier.as_deref().unwrap_or(format::MISSING),
        format::clipped_ratio(row),
        format::interval(row.ci_low, row.ci_high),
    )
}

/// The details of a row for `system-out`: files, settings, statistics and flag evidence.
fn details(row: &ResultRow) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "manifest: {}", row.manifest);
    if let Some(h) = &row.hdri {
        let _ = writeln!(s, "hdri: {h}");
    }
    if let Some(r) = &row.raw {
        let _ = writeln!(s, "raw: {r}");
    }
    if row.error.is_none() {
        let _ = writeln!(
            s,
            "metered {} · f/{} · {} · ISO {} · ND {} stops · scale ×{}",
            format::lux(row.lux_measured),
            format::opt_fixed(row.f_number, 3),
            format::exposure_time(row.exposure_time),
            format::opt_fixed(row.iso, 4),
            format::opt_fixed(row.nd_stops, 3),
            format::opt_fixed(row.scale, 5)
        );
        let _ = writeln!(
            s,
            "ratio {} (95 % CI {}) · log2 median {} · MAD {} · saturated pred {} raw {}",
            format::clipped_ratio(row),
            format::interval(row.ci_low, row.ci_high),
            format::decimals(row.log2_median, 4),
            format::decimals(row.log2_mad, 4),
            format::percent(row.frac_sat_pred, 3),
            format::percent(row.frac_sat_raw, 3)
        );
    }
    for f in &row.flags {
        let _ = writeln!(s, "{}: {}", f.kind.name(), f.evidence);
    }
    s
}

/// The JUnit XML document of a run.
pub fn junit_xml(summary: &RunSummary) -> String {
    let required = required_tier(summary);
    let rows = &summary.rows;
    let mut per_capture: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rows {
        *per_capture.entry(r.capture_id.as_str()).or_default() += 1;
    }
    let failures = rows.iter().filter(|r| r.verdict == VERDICT_FAIL).count();
    let errors = rows.iter().filter(|r| r.verdict == VERDICT_ERROR).count();
    let skipped = rows.iter().filter(|r| ![VERDICT_PASS, VERDICT_FAIL, VERDICT_ERROR].contains(&r.verdict.as_str())).count();
    // Ant writes the timestamp as local ISO 8601 without a zone; the run's is UTC.
    let timestamp: String = summary.started.chars().take(19).collect();
    let time = seconds(summary.seconds);
    let name = format!("luxcheck run {}", summary.started);

    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(x, "<testsuites name=\"luxcheck\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" time=\"{time}\">", rows.len());
    let _ = writeln!(
        x,
        "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"{skipped}\" time=\"{time}\" timestamp=\"{}\">",
        xml_escape(&name),
        rows.len(),
        xml_escape(&timestamp)
    );
    x.push_str("    <properties>\n");
    let mut props: Vec<(String, String)> = vec![("tool".into(), summary.tool.clone()), ("started".into(), summary.started.clone()), ("inputs".into(), summary.inputs.join(", "))];
    if let Some(inc) = &summary.incomplete {
        props.push(("incomplete".into(), format!("{}: {} of {} captures checked", inc.reason, inc.captures_done, inc.captures_total)));
    }
    props.extend(summary.parameters.iter().map(|(k, v)| (k.clone(), v.as_str().map_or_else(|| v.to_string(), str::to_string))));
    for (k, v) in props {
        let _ = writeln!(x, "      <property name=\"{}\" value=\"{}\"/>", xml_escape(&k), xml_escape(&v));
    }
    x.push_str("    </properties>\n");
    for r in rows {
        let n = per_capture.get(r.capture_id.as_str()).copied().unwrap_or(1).max(1);
        let _ = write!(x, "    <testcase classname=\"{}\" name=\"{}\" time=\"{}\">", xml_escape(&r.capture_id), xml_escape(&row_label(r)), seconds(r.seconds / n as f64));
        match r.verdict.as_str() {
            VERDICT_PASS => {}
            VERDICT_FAIL => {
                let msg = failure_message(r, &required);
                let _ = write!(x, "\n      <failure type=\"tier\" message=\"{}\">{}</failure>", xml_escape(&msg), xml_escape(&msg));
            }
            VERDICT_ERROR => {
                let msg = r.error.clone().unwrap_or_else(|| "could not be checked".into());
                let _ = write!(x, "\n      <error type=\"error\" message=\"{}\">{}</error>", xml_escape(&msg), xml_escape(&msg));
            }
            other => {
                let msg = format!("verdict {other}: {}", failure_message(r, &required));
                let _ = write!(x, "\n      <skipped type=\"{}\" message=\"{}\"/>", xml_escape(other), xml_escape(&msg));
            }
        }
        let _ = write!(x, "\n      <system-out>{}</system-out>\n    </testcase>\n", xml_escape(&details(r)));
    }
    x.push_str("  </testsuite>\n</testsuites>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_makes_text_safe_for_attributes_and_drops_forbidden_controls() {
        assert_eq!(xml_escape("a<b & \"c\" 'd'>\u{1}\n"), "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;&#10;");
    }

    #[test]
    fn one_testcase_per_row_with_failure_and_error_elements_counted() {
        let mut pass = ResultRow { capture_id: "p".into(), frame: Some(0), method: Some("exact".into()), verdict: VERDICT_PASS.into(), seconds: 2.0, ..Default::default() };
        pass.clipped_ratio = Some(1.0);
        let mut fail = pass.clone();
        fail.capture_id = "f<&>".into();
        fail.verdict = VERDICT_FAIL.into();
        fail.tier = Some("C".into());
        fail.clipped_ratio = Some(1.14);
        let error = ResultRow::failed("e", "m.toml", "m.toml: key `lux`: expected a positive number".into());
        let mut second = pass.clone();
        second.frame = Some(1);
        let mut summary = RunSummary { started: "2026-12-16T17:03:42.3+00:00".into(), seconds: 4.5, rows: vec![pass, second, fail, error], ..Default::default() };
        summary.parameters.insert("require_tier".into(), serde_json::json!("B"));
        let x = junit_xml(&summary);
        assert_eq!(x.matches("<testcase ").count(), 4);
        assert!(x.contains("tests=\"4\" failures=\"1\" errors=\"1\" skipped=\"0\" time=\"4.500\" timestamp=\"2026-12-16T17:03:42\""));
        assert!(x.contains("classname=\"f&lt;&amp;&gt;\" name=\"frame 0 · exact\""));
        assert!(x.contains("message=\"tier C (required B): ratio 1.1400 (95 % CI —); flags: none; no model (explanation stage off)\""));
        assert!(x.contains("<error type=\"error\" message=\"m.toml: key `lux`: expected a positive number\""));
        // Two rows of capture p share its 2 s.
        assert_eq!(x.matches("classname=\"p\" name=\"frame 0 · exact\" time=\"1.000\"").count(), 1);
    }
}
