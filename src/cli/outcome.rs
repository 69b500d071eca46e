//! The outcome of a run folder as `run`, `report` and `merge-results` print it: a table for
//! people, a JSON summary of counts, and the exit code of the rows ([`crate::run::status`]).

use std::path::Path;

use super::Outcome;
use crate::results::{RunSummary, REPORT_FILE};
use crate::run::Status;

/// Exit code: everything checked passed.
pub const EXIT_OK: u8 = 0;
/// Exit code: the run completed but a capture failed its tier, or `compare` found a regression.
pub const EXIT_CHECK_FAILED: u8 = 1;
/// Exit code: bad input (unreadable file, invalid value, bad manifest) or usage error.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: luxcheck itself failed (a bug); the message says so.
pub const EXIT_INTERNAL: u8 = 3;
/// Exit code of `luxcheck run` stopped by SIGINT or SIGTERM (128 + SIGINT, the shell's
/// convention): the report in the folder holds the finished captures and is marked
/// incomplete; `--resume` completes it.
pub const EXIT_INTERRUPTED: u8 = crate::run::EXIT_INTERRUPTED;
/// Exit code: the run completed and nothing failed, but a capture was `inconclusive` (no pixel
/// unsaturated in both frames, so clipping may hide any error). Codes 2 and 1 take precedence.
pub const EXIT_INCONCLUSIVE: u8 = 4;
/// Exit code: an environment fault (disk full, quota, read-only file system, permission, I/O
/// error) stopped the command while writing its outputs; see [`crate::util::fault`].
pub const EXIT_ENVIRONMENT: u8 = crate::util::fault::EXIT_ENVIRONMENT;

/// The exit code of a run's rows: 2 when a capture could not be checked, 1 when one failed its
/// tier, 4 when none failed but one was inconclusive, else 0.
pub fn exit_code(status: Status) -> u8 {
    match status {
        Status::Error => EXIT_BAD_INPUT,
        Status::Failed => EXIT_CHECK_FAILED,
        Status::Inconclusive => EXIT_INCONCLUSIVE,
        Status::Passed => EXIT_OK,
    }
}

/// The outcome of a run folder: the rows as a table, the counts and where the report is.
pub fn run_outcome(summary: &RunSummary, out_dir: &Path, seconds: f64) -> anyhow::Result<Outcome> {
    let c = &summary.counts;
    let exit_code = exit_code(crate::run::status(summary));
    let mut human = format!("{:<34} {:>5} {:<12} {:>8} {:>19} {:>9} {:>5} {:<7} flags / error\n", "capture", "frame", "method", "ratio", "95 % CI", "unclipped", "tier", "verdict");
    for r in &summary.rows {
        let f = |v: Option<f64>| v.filter(|x| x.is_finite()).map(|x| format!("{x:.4}")).unwrap_or_else(|| "—".into());
        human.push_str(&format!(
            "{:<34} {:>5} {:<12} {:>8} {:>19} {:>9} {:>5} {:<7} {}\n",
            r.capture_id,
            r.frame.map(|f| f.to_string()).unwrap_or_default(),
            r.method.as_deref().unwrap_or(""),
            crate::report::format::clipped_ratio(r),
            format!("{} – {}", f(r.ci_low), f(r.ci_high)),
            f(r.scale_unclipped),
            r.tier.as_deref().unwrap_or(""),
            r.verdict,
            r.error.clone().unwrap_or_else(|| r.flag_names().replace(';', ", "))
        ));
    }
    human.push_str(&format!(
        "\n{} captures, {} rows: {} pass, {} fail, {} inconclusive, {} error ({seconds:.1} s)\nreport: {}\n",
        c.captures,
        c.rows,
        c.pass,
        c.fail,
        c.inconclusive,
        c.error,
        out_dir.join(REPORT_FILE).display()
    ));
    let json = serde_json::json!({
        "output": out_dir.display().to_string(),
        "report": out_dir.join(REPORT_FILE).display().to_string(),
        "counts": c,
        "seconds": seconds,
        "exit_code": exit_code,
    });
    Ok(Outcome { json, human, exit_code })
}

/// The outcome of `luxcheck run`: the rows ([`run_outcome`]), the captures reused from the
/// journal, and (exit [`EXIT_INTERRUPTED`]) what an interrupted run left undone.
pub fn of_run(outcome: &crate::run::RunOutcome) -> anyhow::Result<Outcome> {
    let mut out = run_outcome(&outcome.summary, &outcome.out_dir, outcome.seconds)?;
    out.json["reused"] = serde_json::json!(outcome.reused);
    if !outcome.reused.is_empty() {
        out.human.push_str(&format!("reused from the journal ({}): {}\n", outcome.reused.len(), outcome.reused.join(", ")));
    }
    if let Some(inc) = &outcome.summary.incomplete {
        out.exit_code = EXIT_INTERRUPTED;
        out.json["incomplete"] = serde_json::to_value(inc)?;
        out.json["exit_code"] = serde_json::json!(EXIT_INTERRUPTED);
        let (done, total, left, dir) = (inc.captures_done, inc.captures_total, inc.captures_not_started, outcome.out_dir.display());
        out.human.push_str(&format!("INCOMPLETE ({}): {done} of {total} captures checked, {left} not started; `luxcheck run --resume -o {dir}` with the same inputs and flags completes it\n", inc.reason));
    }
    Ok(out)
}

/// `err` as the outcome of an environment fault ([`environment_outcome`]) when one is behind
/// it (found by [`crate::run::fault::find`]), else `err` itself (exit 2).
pub fn environment_fault(err: anyhow::Error, during: &str, out_dir: &Path, retry: &str) -> anyhow::Result<Outcome> {
    match crate::run::fault::find(&err, during) {
        Some(f) => Ok(environment_outcome(&err, &f, out_dir, retry)),
        None => Err(err),
    }
}

/// The outcome of a command stopped by an environment fault: the whole message on stderr
/// (path, errno, what to do, the command that continues), the fields in JSON, exit
/// [`EXIT_ENVIRONMENT`].
pub fn environment_outcome(err: &anyhow::Error, fault: &crate::util::fault::EnvFault, out_dir: &Path, retry: &str) -> Outcome {
    eprintln!("error: {err:#}\nto continue: `{retry}` once the fault is fixed");
    let json = serde_json::json!({
        "output": out_dir.display().to_string(),
        "error": format!("{err:#}"),
        "errno": fault.errno,
        "path": fault.path.display().to_string(),
        "exit_code": EXIT_ENVIRONMENT,
    });
    Outcome { json, human: String::new(), exit_code: EXIT_ENVIRONMENT }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::ResultRow;

    #[test]
    fn the_table_prints_a_bounded_ratio_with_its_sign() {
        // sun-clipped's rows: the prediction saturates everywhere, so 1.6751 is a lower bound.
        let row = |bound: Option<&str>| ResultRow { capture_id: "c".into(), clipped_ratio: Some(1.6751), clipped_ratio_bound: bound.map(String::from), ..Default::default() };
        let summary = RunSummary { rows: vec![row(Some("lower")), row(None)], ..Default::default() };
        let human = run_outcome(&summary, Path::new("out"), 1.0).unwrap().human;
        let lines: Vec<&str> = human.lines().collect();
        assert!(lines[1].contains("≥ 1.6751"), "{}", lines[1]);
        assert!(lines[2].contains(" 1.6751") && !lines[2].contains('≥'), "{}", lines[2]);
    }
}
