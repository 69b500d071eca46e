use super::*;

fn header() -> Header {
    Header { format: JOURNAL_FORMAT.into(), version: JOURNAL_VERSION, tool: "luxcheck test".into(), started: "2026-01-01T00:00:00Z".into(), inputs: vec!["in".into()], parameters: BTreeMap::new() }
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

/// Rewrites line `n` (0-based) of the journal with `f`.
fn mutate_line(path: &Path, n: usize, f: impl Fn(&str) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[n] = f(&lines[n]);
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn crc32c_matches_the_rfc_3720_b4_test_vectors() {
    // RFC 3720 §B.4 gives the CRC as transmitted, least significant byte first:
    // 32 bytes of zeros → aa 36 91 8a, of 0xff → 43 ab a8 62, 00..1f → 4e 79 dd 46,
    // 1f..00 → 5c db 3f 11. Exact integer results: tolerance none.
    assert_eq!(crc32c(&[0u8; 32]), 0x8a91_36aa);
    assert_eq!(crc32c(&[0xffu8; 32]), 0x62a8_ab43);
    assert_eq!(crc32c(&(0u8..32).collect::<Vec<_>>()), 0x46dd_794e);
    assert_eq!(crc32c(&(0u8..32).rev().collect::<Vec<_>>()), 0x113f_db5c);
    // The catalogue's check value of CRC-32/ISCSI for "123456789".
    assert_eq!(crc32c(b"123456789"), 0xe306_9283);
}

#[test]
fn checksummed_line_verifies_and_any_changed_byte_fails() {
    let json = br#"{"record":"end","seconds":1.5}"#;
    let line = with_checksum(json);
    assert!(line.ends_with(b"\"}") && line.windows(8).any(|w| w == b"\"crc32c\""));
    assert_eq!(verify_checksum(&line).unwrap(), json.to_vec());
    for i in 0..line.len() {
        let mut bad = line.clone();
        bad[i] ^= 0x01;
        assert!(verify_checksum(&bad).is_err(), "flipping a bit of byte {i} went unnoticed");
    }
    assert!(verify_checksum(json).unwrap_err().contains("no \"crc32c\""));
}

#[test]
fn record_with_a_changed_value_is_skipped_naming_its_line_and_capture_at_start_middle_and_end() {
    for n in [1usize, 2, 3] {
        let (_d, path) = written(&[record("a", 1.0), record("b", 2.0), record("c", 3.0)]);
        // A value changed on disk (the checksum is left as it was).
        mutate_line(&path, n, |l| l.replacen("\"clipped_ratio\":", "\"clipped_ratio\":9", 1));
        let j = Journal::read(&path).unwrap();
        let id = ["a", "b", "c"][n - 1];
        assert_eq!(j.skipped.len(), 1, "line {}", n + 1);
        assert_eq!(j.skipped[0].line, n + 1);
        assert_eq!(j.skipped[0].capture, Some((id.to_string(), "m.toml".to_string())));
        assert!(j.skipped[0].reason.contains("checksum mismatch"), "{}", j.skipped[0].reason);
        assert!(!j.latest().contains_key(&(id.to_string(), "m.toml".to_string())));
        assert_eq!(j.latest().len(), 2, "the other records are still read");
    }
}

#[test]
fn unparseable_line_anywhere_is_skipped_and_the_next_append_reads_back() {
    let (_d, path) = written(&[record("a", 1.0), record("b", 2.0)]);
    mutate_line(&path, 1, |_| "{\"record\":\"capture\",\"capture\":".into());
    let j = Journal::read(&path).unwrap();
    assert_eq!(j.skipped.len(), 1);
    assert_eq!((j.skipped[0].line, j.skipped[0].capture.clone()), (2, None));
    assert_eq!(j.captures.len(), 1);
    let mut w = Writer::reopen(&path, &j).unwrap();
    w.append(&record("a", 5.0)).unwrap();
    let j2 = Journal::read(&path).unwrap();
    assert_eq!(j2.latest().len(), 2);
    assert_eq!(j2.skipped.len(), 1);
}

#[test]
fn a_damaged_later_record_also_retires_the_earlier_record_of_its_capture() {
    let (_d, path) = written(&[record("a", 1.0), record("a", 2.0)]);
    mutate_line(&path, 2, |l| l.replacen("\"clipped_ratio\":2", "\"clipped_ratio\":7", 1));
    let j = Journal::read(&path).unwrap();
    assert!(j.latest().is_empty(), "the stale first record must not stand in for the damaged one");
}

#[test]
fn damaged_header_is_an_error_naming_file_and_line_1() {
    let (_d, path) = written(&[record("a", 1.0)]);
    mutate_line(&path, 0, |l| l.replacen("luxcheck test", "luxcheck tesT", 1));
    let err = Journal::read(&path).unwrap_err().to_string();
    assert!(err.contains(&path.display().to_string()) && err.contains("line 1") && err.contains("checksum mismatch"), "{err}");
}

#[test]
fn version_1_journal_is_refused_saying_it_has_no_checksums() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(JOURNAL_FILE);
    let mut h = serde_json::to_value(Record::Header(header())).unwrap();
    h["version"] = serde_json::json!(1);
    std::fs::write(&path, format!("{h}\n")).unwrap();
    let err = Journal::read(&path).unwrap_err().to_string();
    assert!(err.contains("version 1") && err.contains("no checksums") && err.contains("new folder"), "{err}");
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
