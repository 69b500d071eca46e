use super::*;

fn folder_with(files: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for f in files {
        let p = dir.path().join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"x").unwrap();
    }
    dir
}

fn parse(dir: &tempfile::TempDir, text: &str) -> Vec<Entry> {
    parse_manifest(&dir.path().join("m.toml"), text)
}

const GOOD: &str = r#"
[capture]
id = "a"
hdri = "scene.exr"
lux = 1000.0
meter_class = "B"
[[capture.frames]]
raw = "raw/f.dng"
exposure_time = "1/250"
view = { pitch_deg = 30 }
lens = { projection = "equisolid", focal_length_mm = 8 }
"#;

#[test]
fn good_manifest_resolves_paths_and_fractions() {
    let dir = folder_with(&["scene.exr", "raw/f.dng"]);
    let entries = parse(&dir, GOOD);
    assert_eq!(entries.len(), 1);
    let c = entries[0].as_ref().unwrap();
    assert_eq!(c.spec.id, "a");
    assert_eq!(c.spec.frames[0].exposure_time, Some(1.0 / 250.0));
    assert_eq!(c.spec.frames[0].view.pitch_deg, 30.0);
    assert_eq!(c.spec.meter_class, Some(MeterClass::B));
    assert!(c.spec.hdri.as_ref().unwrap().ends_with("scene.exr"));
}

fn only_error(entries: Vec<Entry>) -> ManifestError {
    assert_eq!(entries.len(), 1, "{entries:?}");
    entries.into_iter().next().unwrap().unwrap_err()
}

#[test]
fn unknown_key_is_named_with_its_path() {
    let dir = folder_with(&["scene.exr", "raw/f.dng"]);
    let e = only_error(parse(&dir, &GOOD.replace("nd_stops", "x").replace("view =", "shutter = 1\nview =")));
    let msg = e.to_string();
    assert!(msg.contains("capture.frames[0].shutter") || msg.contains("shutter"), "{msg}");
    assert!(msg.contains("m.toml") && msg.contains("capture `a`"), "{msg}");
}

#[test]
fn missing_file_escaping_path_and_absolute_path_are_rejected() {
    let dir = folder_with(&["scene.exr"]);
    let e = only_error(parse(&dir, GOOD));
    assert_eq!(e.key, "capture.frames[0].raw");
    assert!(e.expected.contains("existing file"), "{e}");
    let e = only_error(parse(&dir, &GOOD.replace("raw/f.dng", "../outside.dng")));
    assert!(e.expected.contains("escapes"), "{e}");
    let e = only_error(parse(&dir, &GOOD.replace("raw/f.dng", "/etc/passwd")));
    assert!(e.expected.contains("absolute"), "{e}");
}

#[test]
fn non_positive_and_non_finite_values_are_rejected() {
    let dir = folder_with(&["scene.exr", "raw/f.dng"]);
    for (from, to, key) in [
        ("lux = 1000.0", "lux = 0.0", "capture.lux"),
        ("lux = 1000.0", "lux = -5.0", "capture.lux"),
        ("lux = 1000.0", "lux = nan", "capture.lux"),
        ("\"1/250\"", "-0.01", "capture.frames[0].exposure_time"),
        ("focal_length_mm = 8", "focal_length_mm = 0", "capture.frames[0].lens.focal_length_mm"),
    ] {
        let e = only_error(parse(&dir, &GOOD.replace(from, to)));
        assert_eq!(e.key, key, "{e}");
    }
}

#[test]
fn conflicting_overrides_are_rejected() {
    let dir = folder_with(&["scene.exr", "raw/f.dng"]);
    let e = only_error(parse(&dir, &GOOD.replace("focal_length_mm = 8", "focus_distance_m = 2, image_distance_m = 0.05")));
    assert!(e.expected.contains("not both"), "{e}");
}

#[test]
fn one_bad_capture_does_not_hide_the_good_one() {
    let dir = folder_with(&["scene.exr", "raw/f.dng"]);
    let text = r#"
[[captures]]
id = "good"
hdri = "scene.exr"
lux = 10
[[captures.frames]]
raw = "raw/f.dng"
[[captures]]
id = "bad"
hdri = "missing.exr"
lux = 10
[[captures.frames]]
raw = "raw/f.dng"
"#;
    let entries = parse(&dir, text);
    assert_eq!(entries.len(), 2);
    assert!(entries[0].is_ok());
    let e = entries[1].as_ref().unwrap_err();
    assert_eq!(e.capture.as_deref(), Some("bad"));
    assert_eq!(e.key, "captures[1].hdri");
}

#[test]
fn syntax_error_is_one_failed_entry() {
    let dir = folder_with(&[]);
    let e = only_error(parse(&dir, "[capture\nlux = "));
    assert_eq!(e.key, "(syntax)");
}

#[test]
fn shards_partition_ids() {
    let ids: Vec<String> = (0..200).map(|i| format!("capture-{i}")).collect();
    let mut seen = 0;
    for shard in 0..4 {
        seen += ids.iter().filter(|id| in_shard(id, shard, 4)).count();
    }
    assert_eq!(seen, 200);
    // Roughly balanced: every shard gets something.
    for shard in 0..4 {
        assert!(ids.iter().any(|id| in_shard(id, shard, 4)));
    }
}
