use super::*;

fn header() -> Header {
    Header {
        format: JOURNAL_FORMAT.into(),
        version: JOURNAL_VERSION,
        tool: "luxcheck test".into(),
        started: "2026-01-01T00:00:00Z".into(),
        inputs: vec!["in".into()],
        parameters: BTreeMap::new(),
    }
}

fn record(id: &str, ratio: f64) -> Record {
    let mut row = ResultRow::failed(id, "m.toml", String::new());
    row.error = None;
    row.verdict = "pass".into();
    row.clipped_ratio = Some(ratio);
    Record::Capture(CaptureRecord { capture: id.into(), manifest: "m.toml".into(), fingerprint: None, rows: vec![row] })
}

fn written(records: &[Record]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(JOURNAL_FILE);
    let mut w = Writer::create(&path, &header()).unwrap();
    for r in records {
        w.append(r).unwrap();
    }
    (dir, path)
}

#[test]
fn appended_records_read_back_equal_and_later_record_replaces_earlier() {
    let (_d, path) = written(&[record("a", 1.0), record("b", 2.0), record("a", 3.0)]);
    let j = Journal::read(&path).unwrap();
    assert_eq!(j.header, header());
    assert_eq!(j.captures.len(), 3);
    assert_eq!(j.torn, 0);
    let latest = j.latest();
    assert_eq!(latest.len(), 2);
    assert_eq!(latest[&("a".to_string(), "m.toml".to_string())].rows[0].clipped_ratio, Some(3.0));
}

#[test]
fn torn_last_record_is_dropped_and_cut_before_the_next_append() {
    let (_d, path) = written(&[record("a", 1.0), record("b", 2.0)]);
    let full = std::fs::read(&path).unwrap();
    // Cut the last record in the middle, as a crash during its write would.
    std::fs::write(&path, &full[..full.len() - 10]).unwrap();
    let j = Journal::read(&path).unwrap();
    assert_eq!(j.captures.len(), 1, "only the intact record survives");
    assert!(j.torn > 0);
    let mut w = Writer::reopen(&path, &j).unwrap();
    w.append(&record("c", 4.0)).unwrap();
    let j2 = Journal::read(&path).unwrap();
    assert_eq!(j2.torn, 0);
    assert_eq!(j2.captures.iter().map(|c| c.capture.as_str()).collect::<Vec<_>>(), ["a", "c"]);
}

#[test]
fn corrupt_record_before_the_last_is_an_error_naming_file_and_line() {
    let (_d, path) = written(&[record("a", 1.0), record("b", 2.0)]);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[1] = "{\"record\":\"capture\",\"capture\":".into();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let err = Journal::read(&path).unwrap_err().to_string();
    assert!(err.contains(&path.display().to_string()) && err.contains("line 2"), "{err}");
}

#[test]
fn journal_of_another_format_version_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(JOURNAL_FILE);
    let mut h = serde_json::to_value(Record::Header(header())).unwrap();
    h["version"] = serde_json::json!(JOURNAL_VERSION + 1);
    h["tool"] = serde_json::json!("luxcheck 9.0.0");
    std::fs::write(&path, format!("{h}\n")).unwrap();
    let err = Journal::read(&path).unwrap_err().to_string();
    assert!(err.contains(&path.display().to_string()) && err.contains("version 2") && err.contains("luxcheck 9.0.0"), "{err}");
}

#[test]
fn file_that_is_not_a_journal_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(JOURNAL_FILE);
    std::fs::write(&path, "{\"hello\": 1}\n{\"x\": 2}\n").unwrap();
    let err = Journal::read(&path).unwrap_err().to_string();
    assert!(err.contains("line 1") && err.contains("header"), "{err}");
}

#[test]
fn create_refuses_an_existing_journal() {
    let (_d, path) = written(&[record("a", 1.0)]);
    assert!(Writer::create(&path, &header()).is_err());
    assert_eq!(Journal::read(&path).unwrap().captures.len(), 1, "the existing journal is untouched");
}

#[test]
fn fingerprint_changes_with_file_size_and_is_not_reusable_for_missing_files() {
    let dir = tempfile::tempdir().unwrap();
    let (m, raw) = (dir.path().join("m.toml"), dir.path().join("a.raw"));
    std::fs::write(&m, "lux = 1").unwrap();
    std::fs::write(&raw, "1234").unwrap();
    let a = Fingerprint::of(&m, &"entry", std::slice::from_ref(&raw));
    assert!(a.reusable_for(&Fingerprint::of(&m, &"entry", std::slice::from_ref(&raw))));
    std::fs::write(&raw, "12345").unwrap();
    assert!(!a.reusable_for(&Fingerprint::of(&m, &"entry", std::slice::from_ref(&raw))));
    let missing = Fingerprint::of(&m, &"entry", &[dir.path().join("none")]);
    assert!(!missing.reusable_for(&missing.clone()));
    assert_ne!(a.manifest, Fingerprint::of(&m, &"other entry", &[raw]).manifest, "the entry is hashed");
}
