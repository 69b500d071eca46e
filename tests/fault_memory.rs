//! Memory budgets of `luxcheck run` (issue 22), end to end through the binary: a capture whose
//! estimated peak memory exceeds `--max-memory` is an `error` row naming its estimate and the
//! budget (the run goes on), `--resume` with room for it checks it, and a bad size is refused.

use std::path::PathBuf;
use std::process::Command;

const FAST: [&str; 5] = ["--no-plots", "--no-explain", "--bootstrap", "20", "-q"];

fn lux(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_luxcheck")).args(args).output().expect("run luxcheck");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn capture_over_the_budget_is_an_error_row_naming_estimate_and_budget_and_resume_checks_it() {
    let dir = tempfile::tempdir().unwrap();
    let capture = dir.path().join("cap");
    let (code, _, err) = lux(&["synth", "--height", "256", "--frame-size", "300,200", "-o", capture.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{err}");
    let manifest = capture.join("capture.toml");
    let (m, out, reference) = (manifest.to_str().unwrap(), dir.path().join("out"), dir.path().join("ref"));
    let run = |o: &PathBuf, extra: &[&str]| {
        let mut a = vec!["run", m, "-o", o.to_str().unwrap(), "--json"];
        a.extend(FAST);
        a.extend(extra);
        lux(&a)
    };
    let (ref_code, _, err) = run(&reference, &[]);
    assert!(ref_code == 0 || ref_code == 1, "reference run: exit {ref_code}: {err}");

    // 41 MiB leaves 1 MiB above the process's base: less than any capture's estimate.
    let (code, stdout, err) = run(&out, &["--max-memory", "41M"]);
    assert_eq!(code, 2, "an error row exits 2: {stdout} {err}");
    // The HDRI is 2·256 × 256 (synth's equirectangular layout); the frame's size is its DNG's.
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(csv.contains("needs an estimated") && csv.contains("HDRI 512×256") && csv.contains("largest frame ") && csv.contains("budget of 41 MiB (--max-memory 41 MiB)"), "{csv}");

    // The error row is not a result of the capture's inputs: --resume with room checks it.
    let (code, _, err) = run(&out, &["--resume"]);
    assert_eq!(code, ref_code, "{err}");
    let (code, stdout, err) = lux(&["compare", reference.to_str().unwrap(), out.to_str().unwrap(), "--tolerance", "0", "--abs-tolerance", "0"]);
    assert_eq!(code, 0, "resumed run differs from the uninterrupted one: {stdout} {err}");
}

#[test]
fn max_memory_that_is_not_a_size_is_refused_naming_the_value() {
    let (code, _, err) = lux(&["run", "--max-memory", "lots", "-o", "/nonexistent/x"]);
    assert_eq!(code, 2);
    assert!(err.contains("--max-memory") && err.contains("`lots`") && err.contains("4G"), "{err}");
}
