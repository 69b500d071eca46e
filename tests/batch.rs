//! Durable batch runs, end to end through the binary: interruption (SIGINT, kill -9) and
//! `--resume`, the journal, `luxcheck report`, `--shard auto`, and every refusal of
//! `merge-results`. The reference for "same result" is an uninterrupted run of the same
//! inputs, compared with `luxcheck compare` (exit 0 = no metric moved).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use luxcheck::journal::{Journal, JOURNAL_FILE};
use luxcheck::results::RunSummary;

/// Captures in the fixture: enough that an interrupt after two leaves some unstarted.
const CAPTURES: usize = 12;
/// Fast flags shared by every run (the test is about batching, not the numbers).
const FAST: [&str; 5] = ["--no-plots", "--no-explain", "--bootstrap", "20", "-q"];

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_luxcheck"))
}

fn lux<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> (i32, String, String) {
    let out = Command::new(bin()).args(args).output().expect("run luxcheck");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// One small synthetic capture written by `luxcheck synth`, copied under `CAPTURES` ids
/// (the copies differ only in their id, so the runs are cheap and every row is the same
/// computation), plus the uninterrupted reference run of them.
struct Fixture {
    _dir: tempfile::TempDir,
    inputs: PathBuf,
    reference: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let inputs = dir.path().join("captures");
        let c0 = inputs.join("c00");
        let (code, _, err) = lux(&["synth", "-o", c0.to_str().unwrap(), "--scene", "uniform", "--height", "32", "--frame-size", "48,32", "--id", "c00", "-q"]);
        assert_eq!(code, 0, "synth: {err}");
        for i in 1..CAPTURES {
            let ci = inputs.join(format!("c{i:02}"));
            std::fs::create_dir_all(ci.join("frames")).unwrap();
            for f in std::fs::read_dir(c0.join("frames")).unwrap() {
                let f = f.unwrap().path();
                std::fs::copy(&f, ci.join("frames").join(f.file_name().unwrap())).unwrap();
            }
            std::fs::copy(c0.join("scene.exr"), ci.join("scene.exr")).unwrap();
            let m = std::fs::read_to_string(c0.join("capture.toml")).unwrap().replace("id = \"c00\"", &format!("id = \"c{i:02}\""));
            std::fs::write(ci.join("capture.toml"), m).unwrap();
        }
        let reference = dir.path().join("reference");
        let (code, _, err) = lux(&[&["run", inputs.to_str().unwrap(), "-o", reference.to_str().unwrap()][..], &FAST[..]].concat());
        assert_eq!(code, 0, "reference run: {err}");
        Fixture { _dir: dir, inputs, reference }
    })
}

fn spawn_run(out: &Path, extra: &[&str]) -> Child {
    Command::new(bin())
        .args([&["run", fixture().inputs.to_str().unwrap(), "-o", out.to_str().unwrap()][..], &FAST[..], extra].concat())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Capture records in `out`'s journal (0 while it does not exist or has only its header).
fn journaled(out: &Path) -> usize {
    Journal::read(&out.join(JOURNAL_FILE)).map(|j| j.captures.len()).unwrap_or(0)
}

fn wait_for_records(out: &Path, n: usize) {
    let t = Instant::now();
    while journaled(out) < n {
        assert!(t.elapsed() < Duration::from_secs(120), "no {n} journal records after 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

fn compare(base: &Path, cur: &Path) -> (i32, String) {
    // Zero tolerance: a resumed or merged run must reproduce every number exactly.
    let (code, out, err) = lux(&["compare", "--tolerance", "0", "--abs-tolerance", "0", base.to_str().unwrap(), cur.to_str().unwrap()]);
    (code, format!("{out}{err}"))
}

#[test]
fn sigint_mid_run_keeps_finished_captures_and_resume_matches_the_uninterrupted_run() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let child = spawn_run(&out, &[]);
    wait_for_records(&out, 2);
    signal(&child, libc::SIGINT);
    let res = child.wait_with_output().unwrap();
    assert_eq!(res.status.code(), Some(130), "documented exit code of an interrupted run; stderr: {}", String::from_utf8_lossy(&res.stderr));
    let s = RunSummary::read(&out).unwrap();
    let inc = s.incomplete.clone().expect("the partial summary is marked incomplete");
    assert_eq!(inc.captures_total, CAPTURES);
    assert!(inc.captures_done >= 2 && inc.captures_not_started > 0, "{inc:?}");
    assert_eq!(inc.captures_done + inc.captures_not_started, CAPTURES);
    assert_eq!(s.counts.captures, inc.captures_done, "every finished capture is in the partial report");
    assert!(out.join("results.csv").exists() && out.join("report.html").exists());

    let t = Instant::now();
    let (code, json, err) = lux(&[&["run", f.inputs.to_str().unwrap(), "-o", out.to_str().unwrap(), "--resume", "--json"][..], &FAST[..]].concat());
    let resume_s = t.elapsed().as_secs_f64();
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["reused"].as_array().unwrap().len(), inc.captures_done, "the resumed run reuses exactly the finished captures");
    assert!(RunSummary::read(&out).unwrap().incomplete.is_none());
    let (code, text) = compare(&f.reference, &out);
    assert_eq!(code, 0, "resumed run differs from the uninterrupted one: {text}");
    eprintln!("resume after SIGINT: {} reused, {} checked, {resume_s:.2} s", inc.captures_done, inc.captures_not_started);
}

#[test]
fn kill_9_loses_only_the_captures_in_flight() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = spawn_run(&out, &[]);
    wait_for_records(&out, 3);
    signal(&child, libc::SIGKILL);
    child.wait().unwrap();
    let kept = journaled(&out);
    assert!(kept >= 3, "records written before the kill survive: {kept}");
    // The folder's lock is stale now; `report` rebuilds a report of the journaled captures.
    let (code, _, err) = lux(&["report", out.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{err}");
    let partial = RunSummary::read(&out).unwrap();
    assert!(partial.incomplete.is_some(), "a journal without an end record gives an incomplete report");
    assert_eq!(partial.counts.captures, kept);

    let (code, json, err) = lux(&[&["run", f.inputs.to_str().unwrap(), "-o", out.to_str().unwrap(), "--resume", "--json"][..], &FAST[..]].concat());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["reused"].as_array().unwrap().len(), kept, "every capture journaled before kill -9 is reused, none re-run");
    let (code, text) = compare(&f.reference, &out);
    assert_eq!(code, 0, "{text}");
}

#[test]
fn report_rebuilds_summary_and_results_from_the_journal_byte_for_byte() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy");
    std::fs::create_dir_all(&out).unwrap();
    for name in ["journal.jsonl", "summary.json", "results.csv"] {
        std::fs::copy(f.reference.join(name), out.join(name)).unwrap();
    }
    let before: Vec<Vec<u8>> = ["summary.json", "results.csv"].iter().map(|n| std::fs::read(out.join(n)).unwrap()).collect();
    std::fs::remove_file(out.join("summary.json")).unwrap();
    std::fs::remove_file(out.join("results.csv")).unwrap();
    let (code, _, err) = lux(&["report", out.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{err}");
    let after: Vec<Vec<u8>> = ["summary.json", "results.csv"].iter().map(|n| std::fs::read(out.join(n)).unwrap()).collect();
    for ((b, a), name) in before.iter().zip(&after).zip(["summary.json", "results.csv"]) {
        let (b, a) = (String::from_utf8_lossy(b), String::from_utf8_lossy(a));
        let first = b.lines().zip(a.lines()).enumerate().find(|(_, (x, y))| x != y);
        assert!(b == a, "{name} rebuilt from the journal differs from the run's: first differing line {first:?}, {} vs {} lines", b.lines().count(), a.lines().count());
    }
    assert!(out.join("report.html").exists());
}

#[test]
fn report_refuses_missing_malformed_and_newer_summary_naming_the_file_and_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, _, err) = lux(&["report", empty.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains(&empty.join("summary.json").display().to_string()), "{err}");
    assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 0, "nothing written");

    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), "{\"tool\": \"luxcheck 0.1.0\", \"rows\": [").unwrap();
    let (code, _, err) = lux(&["report", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains(&bad.join("summary.json").display().to_string()) && err.contains("not a luxcheck summary.json"), "{err}");
    assert_eq!(std::fs::read_dir(&bad).unwrap().count(), 1, "nothing written beside it");
    assert_eq!(std::fs::read_to_string(bad.join("summary.json")).unwrap(), "{\"tool\": \"luxcheck 0.1.0\", \"rows\": [");

    let newer = dir.path().join("newer");
    std::fs::create_dir_all(&newer).unwrap();
    let mut s = RunSummary::read(&fixture().reference).unwrap();
    s.tool = "luxcheck 99.0.0".into();
    s.write(&newer.join("summary.json")).unwrap();
    let before = std::fs::read(newer.join("summary.json")).unwrap();
    let (code, _, err) = lux(&["report", newer.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("luxcheck 99.0.0") && err.contains("summary.json"), "{err}");
    assert_eq!(std::fs::read(newer.join("summary.json")).unwrap(), before);
    assert_eq!(std::fs::read_dir(&newer).unwrap().count(), 1);
}

#[test]
fn run_refuses_another_runs_journal_a_live_lock_and_a_journal_of_another_version() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::copy(f.reference.join(JOURNAL_FILE), out.join(JOURNAL_FILE)).unwrap();
    let args = |extra: &'static [&'static str]| -> Vec<String> {
        let mut a: Vec<String> = ["run", f.inputs.to_str().unwrap(), "-o", out.to_str().unwrap()].iter().map(|s| s.to_string()).collect();
        a.extend(FAST.iter().chain(extra).map(|s| s.to_string()));
        a
    };
    let (code, _, err) = lux(&args(&[]));
    assert_eq!(code, 2);
    assert!(err.contains("journal of another run") && err.contains("--resume"), "{err}");
    assert!(!out.join("summary.json").exists(), "the refused run wrote nothing");

    // A live pid (this test process) holds the lock.
    std::fs::write(out.join(".luxcheck.lock"), format!("{} {}\n", std::process::id(), std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap().trim())).unwrap();
    let (code, _, err) = lux(&args(&["--resume"]));
    assert_eq!(code, 2);
    assert!(err.contains("another luxcheck run") && err.contains(&std::process::id().to_string()), "{err}");
    std::fs::remove_file(out.join(".luxcheck.lock")).unwrap();

    let text = std::fs::read_to_string(out.join(JOURNAL_FILE)).unwrap().replacen("\"version\":2", "\"version\":7", 1);
    std::fs::write(out.join(JOURNAL_FILE), &text).unwrap();
    let (code, _, err) = lux(&args(&["--resume"]));
    assert_eq!(code, 2);
    assert!(err.contains(&out.join(JOURNAL_FILE).display().to_string()) && err.contains("version 7"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join(JOURNAL_FILE)).unwrap(), text, "the journal is untouched");
}

#[test]
fn shard_flag_refuses_5_of_4_and_auto_without_a_scheduler() {
    let (code, _, err) = lux(&["run", "--shard", "5/4", "-o", "/nonexistent/x"]);
    assert_eq!(code, 2);
    assert!(err.contains("--shard") && err.contains("5/4"), "{err}");
    let out = Command::new(bin())
        .args(["run", "--shard", "auto", "-o", "/nonexistent/x"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("SLURM_ARRAY_TASK_ID") && err.contains("JOB_COMPLETION_INDEX"), "{err}");
}

/// Runs shard `i` of `n` through `--shard auto` with a Slurm-like environment.
fn run_shard_auto(inputs: &Path, out: &Path, i: usize, n: usize) {
    let res = Command::new(bin())
        .args([&["run", inputs.to_str().unwrap(), "-o", out.to_str().unwrap(), "--shard", "auto"][..], &FAST[..]].concat())
        .env("SLURM_ARRAY_TASK_ID", i.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", n.to_string())
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(0), "{}", String::from_utf8_lossy(&res.stderr));
}

#[test]
fn merge_results_joins_complete_shards_and_refuses_every_bad_set() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let shard = |i: usize| dir.path().join(format!("s{i}"));
    for i in 0..3 {
        run_shard_auto(&f.inputs, &shard(i), i, 3);
        assert_eq!(RunSummary::read(&shard(i)).unwrap().parameters["shard"], serde_json::json!(format!("{i}/3")));
    }
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let merged = dir.path().join("merged");
    let (code, _, err) = lux(&["merge-results", &p(&shard(0)), &p(&shard(1)), &p(&shard(2)), "-o", &p(&merged), "-q"]);
    assert_eq!(code, 0, "{err}");
    let m = RunSummary::read(&merged).unwrap();
    let mut keys: Vec<_> = m.rows.iter().map(|r| r.key()).collect();
    keys.dedup();
    assert_eq!(keys.len(), m.rows.len(), "each row once: rows only in one shard are kept, none doubled");
    let (code, text) = compare(&f.reference, &merged);
    assert_eq!(code, 0, "merged shards differ from the unsharded run: {text}");
    let (code, _, err) = lux(&["report", &p(&merged), "-q"]);
    assert_eq!(code, 0, "`luxcheck report` re-renders a merged folder (no journal): {err}");

    let refused = |args: &[String], needle: &str| {
        let out = dir.path().join("refused");
        let mut a: Vec<&str> = vec!["merge-results"];
        a.extend(args.iter().map(|s| s.as_str()));
        a.extend(["-o", out.to_str().unwrap()]);
        let (code, _, err) = lux(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "expected `{needle}` in: {err}");
        assert!(!out.exists(), "a refused merge writes nothing");
    };
    // A missing shard is named.
    refused(&[p(&shard(0)), p(&shard(2))], "missing shard 1/3");
    // A missing or malformed summary names the file.
    let gone = dir.path().join("gone");
    std::fs::create_dir_all(&gone).unwrap();
    refused(&[p(&shard(0)), p(&gone)], &gone.join("summary.json").display().to_string());
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), "not json").unwrap();
    refused(&[p(&shard(0)), p(&bad)], &bad.join("summary.json").display().to_string());
    // A row in two shards.
    let dup = dir.path().join("dup");
    std::fs::create_dir_all(&dup).unwrap();
    let mut s = RunSummary::read(&shard(0)).unwrap();
    let stolen = RunSummary::read(&shard(1)).unwrap().rows[0].clone();
    s.rows.push(stolen);
    s.write(&dup.join("summary.json")).unwrap();
    refused(&[p(&dup), p(&shard(1)), p(&shard(2))], "is in both");
    // An interrupted shard.
    let inc = dir.path().join("inc");
    std::fs::create_dir_all(&inc).unwrap();
    let mut s = RunSummary::read(&shard(1)).unwrap();
    s.incomplete = Some(luxcheck::results::Incomplete { reason: "interrupted by SIGINT".into(), captures_total: 4, captures_done: 1, captures_not_started: 3, captures_abandoned: 0 });
    s.write(&inc.join("summary.json")).unwrap();
    refused(&[p(&shard(0)), p(&inc), p(&shard(2))], "incomplete");
    // A shard of a different input set: shard 1/3 of the captures without c00.
    let fewer = dir.path().join("fewer");
    for e in std::fs::read_dir(&f.inputs).unwrap() {
        let e = e.unwrap().path();
        if !e.ends_with("c00") {
            let to = fewer.join(e.file_name().unwrap());
            std::fs::create_dir_all(to.join("frames")).unwrap();
            for g in ["capture.toml", "scene.exr"] {
                std::fs::copy(e.join(g), to.join(g)).unwrap();
            }
            for g in std::fs::read_dir(e.join("frames")).unwrap() {
                let g = g.unwrap().path();
                std::fs::copy(&g, to.join("frames").join(g.file_name().unwrap())).unwrap();
            }
        }
    }
    let other = dir.path().join("other1");
    run_shard_auto(&fewer, &other, 1, 3);
    refused(&[p(&shard(0)), p(&other), p(&shard(2))], "different input sets");
}
