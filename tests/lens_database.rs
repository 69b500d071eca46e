//! The lensfun database reader (src/lens): loading, bad input, camera and lens look-up.
//!
//! Reference values come from the database files' own bytes (read here with a plain string
//! search, not through luxcheck's parser), from lensfun's manual (its worked examples), and from
//! analytic formulas. Tests that need the installed database (Debian's liblensfun-data-v1) skip
//! outside CI when it is missing and fail under CI=true.

mod common;

use std::path::{Path, PathBuf};

use luxcheck::lens::{fuzzy_score, fuzzy_words, parse_lens_name, sensor_size_from_crop, Database, LensError};

const SYSTEM_DB: &str = "/usr/share/lensfun/version_1";

/// The installed database folder, or a skip (a failure under CI).
fn installed_db(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("LUXCHECK_LENSFUN_DB").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(SYSTEM_DB));
    if dir.join("slr-nikon.xml").is_file() {
        Some(dir)
    } else {
        common::skip(test, &dir.join("slr-nikon.xml"));
        None
    }
}

fn write_db(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

const MINI: &str = r#"<lensdatabase version="1">
    <mount><name>Test F</name><compat>Test Old</compat></mount>
    <camera>
        <maker>Test Camera Works, Ltd.</maker>
        <maker lang="en">TestCam</maker>
        <model>TestCam X1</model>
        <mount>Test F</mount>
        <cropfactor>1.5</cropfactor>
    </camera>
    <lens>
        <maker>TestCam</maker>
        <model>TestCam 18-55mm f/3.5-5.6</model>
        <mount>Test F</mount>
        <cropfactor>1.5</cropfactor>
        <calibration>
            <distortion model="ptlens" focal="18" a="0.01" b="-0.04" c="0.001"/>
        </calibration>
    </lens>
    <lens>
        <maker>TestCam</maker>
        <model>TestCam 50mm f/1.8</model>
        <mount>Test Old</mount>
        <cropfactor>1.0</cropfactor>
    </lens>
</lensdatabase>
"#;

#[test]
fn bad_xml_is_an_error_naming_the_file_and_line() {
    // Line 3 closes an element that was never opened.
    let dir = write_db(&[("broken.xml", "<lensdatabase version=\"1\">\n  <camera>\n  </lens>\n</lensdatabase>\n")]);
    let err = Database::load_folder(dir.path()).unwrap_err();
    let text = err.to_string();
    match &err {
        LensError::Xml { file, line, .. } => {
            assert!(file.ends_with("broken.xml"), "{text}");
            assert_eq!(*line, 3, "{text}");
        }
        other => panic!("expected an XML error, got {other:?}"),
    }
    assert!(text.contains("broken.xml:3:"), "{text}");
}

#[test]
fn unknown_elements_bad_numbers_and_newer_versions_are_refused_with_their_line() {
    let cases = [
        ("<lensdatabase>\n<camera>\n<maker>A</maker><model>B</model><mount>M</mount><cropfactor>1</cropfactor>\n<sensor/>\n</camera>\n</lensdatabase>", 4, "unknown element <sensor>"),
        ("<lensdatabase>\n<camera>\n<maker>A</maker><model>B</model><mount>M</mount>\n<cropfactor>one</cropfactor>\n</camera>\n</lensdatabase>", 4, "expected a number"),
        ("<lensdatabase version=\"2\">\n</lensdatabase>", 1, "database version 2"),
        ("<lensdatabase>\n<camera>\n<maker>A</maker><model>B</model><cropfactor>1.5</cropfactor>\n</camera>\n</lensdatabase>", 2, "invalid camera definition"),
        ("<lensdatabase>\n<lens>\n<model>L 50mm f/2</model><cropfactor>1</cropfactor>\n<calibration><distortion model=\"poly7\" focal=\"50\"/></calibration>\n</lens>\n</lensdatabase>", 4, "poly7"),
    ];
    for (xml, line, needle) in cases {
        let err = Database::from_xml(Path::new("case.xml"), xml).unwrap_err().to_string();
        assert!(err.starts_with(&format!("case.xml:{line}:")), "expected line {line}: {err}");
        assert!(err.contains(needle), "expected `{needle}`: {err}");
    }
}

#[test]
fn explicit_folder_without_xml_is_an_error_not_a_fallback() {
    let dir = tempfile::tempdir().unwrap();
    let err = Database::locate(Some(dir.path())).unwrap_err().to_string();
    assert!(err.contains("--lensfun-db") && err.contains("lensfun *.xml"), "{err}");
    let db = write_db(&[("mini.xml", MINI)]);
    assert_eq!(Database::locate(Some(db.path())).unwrap(), db.path());
}

#[test]
fn later_definitions_replace_earlier_ones() {
    let second = MINI.replace("<cropfactor>1.5</cropfactor>\n    </camera>", "<cropfactor>1.6</cropfactor>\n    </camera>");
    let dir = write_db(&[("a.xml", MINI), ("b.xml", &second)]);
    let db = Database::load_folder(dir.path()).unwrap();
    assert_eq!(db.cameras().len(), 1);
    assert_eq!(db.cameras()[0].crop_factor, 1.6);
    assert_eq!(db.files.len(), 2);
}

#[test]
fn camera_found_by_exact_name_case_and_whitespace_insensitive_then_by_translation() {
    let db = Database::from_xml(Path::new("mini.xml"), MINI).unwrap();
    let exact = db.find_camera("  test camera works,  LTD. ", "TESTCAM   x1").expect("exact match");
    assert_eq!(exact.crop_factor, 1.5);
    // The short maker "TestCam" is the camera's `lang="en"` maker: lensfun's fuzzy search.
    assert!(db.find_camera("TESTCAM", "TestCam X1").is_some());
    assert!(db.find_camera("Other", "TestCam X1").is_none());
    assert!(db.find_camera("TestCam", "TestCam X2").is_none());
}

#[test]
fn lens_found_by_words_mount_focal_and_crop() {
    let db = Database::from_xml(Path::new("mini.xml"), MINI).unwrap();
    let cam = db.find_camera("TestCam", "TestCam X1").unwrap();
    let l = db.find_lens("TestCam 18-55mm f/3.5-5.6", Some(cam)).expect("zoom");
    assert_eq!(l.model, "TestCam 18-55mm f/3.5-5.6");
    // The focal range was guessed from the name, as lensfun does.
    assert_eq!((l.min_focal_mm, l.max_focal_mm, l.min_aperture), (18.0, 55.0, 3.5));
    // Mount "Test Old" fits "Test F" through <compat>; crop 1.0 calibration on a 1.5 camera.
    assert_eq!(db.find_lens("50mm f/1.8", Some(cam)).map(|l| l.model.as_str()), Some("TestCam 50mm f/1.8"));
    // A wrong focal length (1 % rule) or a word the lens lacks finds nothing.
    assert!(db.find_lens("TestCam 18-70mm f/3.5-5.6", Some(cam)).is_none());
    assert!(db.find_lens("TestCam 50mm f/1.8 Macro", Some(cam)).is_none());
}

#[test]
fn fuzzy_words_and_scores_follow_lensfuns_manual() {
    // Manual, "Declaring lenses": "[IF]" is "[", "IF", "]" and the single punctuation is dropped.
    assert_eq!(fuzzy_words("smc PENTAX-DA 12-24mm F4 ED AL [IF]"), ["12", "24", "4", "al", "da", "ed", "if", "mm", "pentax", "smc"]);
    // A lone "f" is ignored; "+" and "*" are kept.
    assert_eq!(fuzzy_words("Sigma 50mm f 1.4 +"), ["+", "1.4", "50", "mm", "sigma"]);
    // Score = 200 · common / (n_pattern + n_candidate): 2 common of 2 + 3 words.
    assert_eq!(fuzzy_score("Nikon D1", "Nikon D1 H", true), 200 * 3 / (3 + 4));
    assert_eq!(fuzzy_score("Nikon D1 H", "Nikon D1", true), 0);
    assert_eq!(fuzzy_score("Nikon D1 H", "Nikon D1", false), 200 * 3 / (4 + 3));
}

#[test]
fn focal_and_aperture_read_from_names_in_the_manuals_three_patterns() {
    // Manual: "70-210mm f/4-5.6", "18-55 3.5-5.6", "50 f2", "2.8-3.5/25-45", "4.5/300".
    assert_eq!(parse_lens_name("Soligor 70-210mm f/4-5.6"), Some((Some(70.0), Some(210.0), Some(4.0))));
    assert_eq!(parse_lens_name("Some 18-55 3.5-5.6"), Some((Some(18.0), Some(55.0), Some(3.5))));
    assert_eq!(parse_lens_name("Lens 50 f2"), Some((Some(50.0), None, Some(2.0))));
    assert_eq!(parse_lens_name("Vario 2.8-3.5/25-45"), Some((Some(25.0), Some(45.0), Some(2.8))));
    assert_eq!(parse_lens_name("Tele 4.5/300"), Some((Some(300.0), None, Some(4.5))));
    assert_eq!(parse_lens_name("Zeiss Planar T* 1:1.4 50mm"), Some((Some(50.0), None, Some(1.4))));
}

/// The value of `<cropfactor>` in the `<camera>` whose `<model>` is `model`, read from the
/// file's text with plain string search (independent of luxcheck's XML reader).
fn crop_from_file_text(file: &Path, model: &str) -> f64 {
    let text = std::fs::read_to_string(file).unwrap();
    let at = text.find(&format!("<model>{model}</model>")).unwrap_or_else(|| panic!("{model} not in {}", file.display()));
    let rest = &text[at..];
    let end = rest.find("</camera>").unwrap();
    let block = &rest[..end];
    let a = block.find("<cropfactor>").unwrap() + "<cropfactor>".len();
    let b = block.find("</cropfactor>").unwrap();
    block[a..b].trim().parse().unwrap()
}

#[test]
fn installed_database_loads_without_error_and_resolves_hundreds_of_cameras_and_lenses() {
    let Some(dir) = installed_db("installed_database_loads_without_error_and_resolves_hundreds_of_cameras_and_lenses") else {
        return;
    };
    let db = Database::load_folder(&dir).unwrap_or_else(|e| panic!("{e}"));
    // Lower bounds, not counts: Debian's 0.3.3 data has 883 cameras and 1171 lenses (lensfunpy
    // agrees, scripts/crosscheck_lensfun.py); a newer package may add some.
    let camera_tags: usize = db.files.iter().map(|f| std::fs::read_to_string(f).unwrap().matches("<camera>").count()).sum();
    assert!(db.cameras().len() >= 800 && db.cameras().len() <= camera_tags, "{} cameras of {camera_tags} <camera> tags", db.cameras().len());
    assert!(db.lenses().len() >= 1000, "{} lenses", db.lenses().len());
}

#[test]
fn nikon_d1_nef_exif_names_find_its_crop_factor_and_sensor_size() {
    let Some(dir) = installed_db("nikon_d1_nef_exif_names_find_its_crop_factor_and_sensor_size") else {
        return;
    };
    let db = Database::load_folder(&dir).unwrap();
    let crop = crop_from_file_text(&dir.join("slr-nikon.xml"), "Nikon D1");
    // The make/model luxcheck reads from RAW_NIKON_D1.NEF (`luxcheck inspect --json`), and the
    // short make some tools write.
    for (make, model) in [("NIKON CORPORATION", "NIKON D1"), ("NIKON", "NIKON D1")] {
        let cam = db.find_camera(make, model).unwrap_or_else(|| panic!("{make} / {model} not found"));
        assert_eq!(cam.model, "Nikon D1", "{make} / {model}");
        assert_eq!(cam.crop_factor, crop);
    }
    let cam = db.find_camera("NIKON CORPORATION", "NIKON D1").unwrap();
    // The NEF's developed size (half of the 2000 × 1312 sensor, superpixel) keeps its aspect.
    let s = cam.sensor_size(1000, 656);
    let (w, h) = sensor_size_from_crop(crop, 2000, 1312);
    // Analytic: the 36×24 mm diagonal / crop, split 2000:1312. Tolerance 1e-12 mm (rounding).
    let diag = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt() / crop;
    assert!((s.width_mm.hypot(s.height_mm) - diag).abs() < 1e-12);
    assert!((s.width_mm / s.height_mm - 2000.0 / 1312.0).abs() < 1e-12);
    assert!((s.width_mm - w).abs() < 1e-12 && (s.height_mm - h).abs() < 1e-12);
    assert_eq!(s.source, format!("sensor: lensfun (Nikon D1, crop {crop})"));
}
