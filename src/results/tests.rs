//! The schema tests: every field of a row is a column (or listed with the reason it is not),
//! names are unique, and the regression gate compares every column that is not a key or a
//! path. They fail when a field or a column is left out of the one table.

use super::columns::{self, Comparison, COLUMNS, EXPLANATION_NOT_COLUMNS, NOT_COLUMNS};
use super::*;
use crate::explain::Explanation;

fn keys_of<T: Serialize>(value: &T) -> Vec<String> {
    match serde_json::to_value(value).unwrap() {
        serde_json::Value::Object(map) => map.keys().cloned().collect(),
        other => panic!("expected an object, got {other}"),
    }
}

#[test]
fn every_result_row_field_is_a_column_or_listed_as_not_one() {
    let row = ResultRow { explain: Some(Explanation::default()), ..Default::default() };
    let names = columns::header();
    for field in keys_of(&row) {
        let listed = NOT_COLUMNS.iter().any(|(n, _)| *n == field);
        assert!(names.contains(&field.as_str()) || listed, "ResultRow field `{field}` is neither a column of results::columns::COLUMNS nor in NOT_COLUMNS");
        assert!(!(names.contains(&field.as_str()) && listed), "`{field}` is both a column and listed as not one");
    }
    for (name, why) in NOT_COLUMNS {
        assert!(keys_of(&row).iter().any(|k| k == name), "NOT_COLUMNS lists `{name}`, which is not a ResultRow field");
        assert!(!why.is_empty());
    }
}

#[test]
fn every_explanation_field_is_a_column_or_listed_as_not_one() {
    let fields = keys_of(&Explanation { convention: None, ..Default::default() });
    for field in &fields {
        assert!(EXPLANATION_NOT_COLUMNS.iter().any(|(n, _)| n == field), "Explanation field `{field}` is not mapped to a column in EXPLANATION_NOT_COLUMNS");
    }
    for (name, _) in EXPLANATION_NOT_COLUMNS {
        // `convention` is skipped when absent; every other entry must be a real field.
        assert!(*name == "convention" || fields.iter().any(|f| f == name), "EXPLANATION_NOT_COLUMNS lists `{name}`, which is not an Explanation field");
    }
}

#[test]
fn column_names_are_unique_and_only_keys_and_paths_escape_the_regression_gate() {
    let mut names = columns::header();
    names.sort_unstable();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n, "a column name is repeated");
    let keys: Vec<&str> = COLUMNS.iter().filter(|c| c.comparison == Comparison::Key).map(|c| c.name).collect();
    assert_eq!(keys, ["capture_id", "frame", "method"]);
    let ignored: Vec<&str> = COLUMNS.iter().filter(|c| c.comparison == Comparison::Ignored).map(|c| c.name).collect();
    assert_eq!(ignored, ["hdri", "raw", "seconds", "manifest"], "only paths and wall time are left out of `luxcheck compare`");
}

#[test]
fn a_non_finite_number_is_an_empty_cell() {
    let row = ResultRow { clipped_ratio: Some(f64::NAN), scale: Some(f64::INFINITY), q: Some(0.65), ..Default::default() };
    let cell = |name: &str| columns::column(name).unwrap().cell(&row);
    assert_eq!(cell("clipped_ratio").to_text(), "");
    assert_eq!(cell("scale").as_f64(), None);
    assert_eq!(cell("q").as_f64(), Some(0.65));
}
