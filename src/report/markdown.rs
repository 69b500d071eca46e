//! `summary.md`: the run in GitHub-flavoured Markdown, for a CI job summary
//! (`cat summary.md >> $GITHUB_STEP_SUMMARY`) or a merge-request comment: the counts, one verdict
//! per capture (failures first) and every failing row with its flags, their evidence and what
//! they mean.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use super::format::{self, ratio};
use super::junit::failure_message;
use super::verdicts::{capture_verdicts, explanation, row_label};
use super::{RunSummary, VERDICT_PASS};
use crate::compare::FlagKind;

/// File name inside a run folder.
pub const MARKDOWN_FILE: &str = "summary.md";

/// Makes text safe inside a Markdown table cell: no line breaks, `|` escaped.
pub fn cell(s: &str) -> String {
    s.replace('\r', "").replace('\n', " ").replace('|', "\\|")
}

/// The Markdown summary of a run.
pub fn summary_markdown(summary: &RunSummary) -> String {
    let c = &summary.counts;
    let required = summary.parameters.get("require_tier").and_then(|v| v.as_str()).unwrap_or("?");
    let verdicts = capture_verdicts(&summary.rows);
    let bad = verdicts.iter().filter(|v| v.verdict != VERDICT_PASS).count();
    let mut m = String::new();
    if bad == 0 {
        let _ = writeln!(m, "# luxcheck: all {} captures pass (tier {required} required)\n", verdicts.len());
    } else {
        let _ = writeln!(m, "# luxcheck: {bad} of {} captures do not pass (tier {required} required)\n", verdicts.len());
    }
    let _ = writeln!(
        m,
        "{} rows: **{}** pass, **{}** fail, **{}** error · {} · started {} · {} s · inputs: {}\n",
        c.rows,
        c.pass,
        c.fail,
        c.error,
        cell(&summary.tool),
        cell(&summary.started),
        format::fixed(summary.seconds, 3),
        cell(&summary.inputs.join(", "))
    );
    if let Some(inc) = &summary.incomplete {
        let _ = writeln!(m, "**INCOMPLETE** ({}): {} of {} captures checked, {} not started, {} abandoned.\n", cell(&inc.reason), inc.captures_done, inc.captures_total, inc.captures_not_started, inc.captures_abandoned);
    }
    m.push_str("| capture | verdict | worst ratio (95 % CI) | worst row | tier | rows not passing | explained by |\n");
    m.push_str("|---|---|---|---|---|---|---|\n");
    for v in &verdicts {
        let w = v.worst;
        let verdict = if v.verdict == VERDICT_PASS { v.verdict.to_string() } else { format!("**{}**", v.verdict) };
        let _ = writeln!(
            m,
            "| `{}` | {verdict} | {} ({}) | {} | {} | {}/{} | {} |",
            cell(v.capture_id),
            ratio(w.clipped_ratio),
            format::interval(w.ci_low, w.ci_high),
            cell(&row_label(w)),
            cell(w.tier.as_deref().unwrap_or(format::MISSING)),
            v.not_passing,
            v.rows.len(),
            cell(&explanation(w))
        );
    }
    let failing: Vec<_> = verdicts.iter().filter(|v| v.verdict != VERDICT_PASS).collect();
    if !failing.is_empty() {
        m.push_str("\n## Failures\n");
        let mut kinds: BTreeSet<&'static str> = BTreeSet::new();
        let mut explanations: Vec<(&'static str, &'static str)> = Vec::new();
        for v in &failing {
            let _ = writeln!(m, "\n### `{}`\n\n{}\n", cell(v.capture_id), explanation(v.worst));
            for r in v.rows.iter().filter(|r| r.verdict != VERDICT_PASS) {
                let what = match &r.error {
                    Some(e) => format!("could not be checked: {e}"),
                    None => failure_message(r, required),
                };
                let _ = writeln!(m, "- **{}** ({}): {}", row_label(r), r.verdict, cell(&what));
                for f in &r.flags {
                    let _ = writeln!(m, "  - `{}`: {}", f.kind.name(), cell(&f.evidence));
                    if kinds.insert(f.kind.name()) {
                        explanations.push((f.kind.name(), f.kind.explanation()));
                    }
                }
            }
        }
        if !explanations.is_empty() {
            m.push_str("\n## What these flags mean\n\n");
            // In the order of the flag list, not of appearance.
            for kind in FlagKind::ALL {
                if let Some((name, text)) = explanations.iter().find(|(n, _)| *n == kind.name()) {
                    let _ = writeln!(m, "- `{name}`: {text}");
                }
            }
        }
    }
    m
}


#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Counts, ResultRow, VERDICT_FAIL};

    #[test]
    fn verdict_table_has_one_line_per_capture_failures_first_and_escapes_pipes() {
        let mut rows = vec![
            ResultRow { capture_id: "good".into(), frame: Some(0), method: Some("exact".into()), clipped_ratio: Some(1.0), tier: Some("A".into()), verdict: VERDICT_PASS.into(), ..Default::default() },
            ResultRow { capture_id: "bad|id".into(), frame: Some(0), method: Some("exact".into()), clipped_ratio: Some(1.14), tier: Some("C".into()), verdict: VERDICT_FAIL.into(), ..Default::default() },
        ];
        rows.push(rows[1].clone());
        rows[2].frame = Some(1);
        let mut s = RunSummary { counts: Counts::of(&rows), rows, ..Default::default() };
        s.parameters.insert("require_tier".into(), serde_json::json!("B"));
        let md = summary_markdown(&s);
        assert!(md.starts_with("# luxcheck: 1 of 2 captures do not pass (tier B required)"));
        let table: Vec<&str> = md.lines().filter(|l| l.starts_with("| `")).collect();
        assert_eq!(table.len(), 2);
        assert!(table[0].starts_with("| `bad\\|id` | **fail** | 1.1400 (—) | frame 0 · exact | C | 2/2 |"));
        assert!(table[1].starts_with("| `good` | pass |"));
        assert!(md.contains("### `bad\\|id`"));
        assert_eq!(md.matches("- **frame").count(), 2);
    }
}
