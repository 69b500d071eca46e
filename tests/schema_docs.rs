//! The documentation's column reference and flag glossary are tested against the code's one
//! column table and one flag list, so a column or flag added in code and left out of the docs
//! (or the other way round) fails here.

use std::path::Path;

use luxcheck::compare::FlagKind;
use luxcheck::results::columns::COLUMNS;

fn read_doc(rel: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The first backticked cell of each row of the table under `heading`.
fn table_names(doc: &str, heading: &str) -> Vec<String> {
    let start = doc.find(heading).unwrap_or_else(|| panic!("no `{heading}` section"));
    let section = &doc[start + heading.len()..];
    let end = section.find("\n## ").unwrap_or(section.len());
    section[..end]
        .lines()
        .filter(|l| l.trim_start().starts_with('|'))
        .filter_map(|l| {
            let first = l.trim_start().trim_start_matches('|').split('|').next()?.trim();
            first.strip_prefix('`')?.strip_suffix('`').map(str::to_string)
        })
        .collect()
}

#[test]
fn the_column_reference_lists_every_results_csv_column_in_order() {
    let doc = read_doc("docs/reference/outputs.md");
    let documented = table_names(&doc, "## results.csv columns");
    let code: Vec<String> = COLUMNS.iter().map(|c| c.name.to_string()).collect();
    let missing: Vec<&String> = code.iter().filter(|c| !documented.contains(c)).collect();
    let extra: Vec<&String> = documented.iter().filter(|c| !code.contains(c)).collect();
    assert!(missing.is_empty() && extra.is_empty(), "docs/reference/outputs.md: missing columns {missing:?}, columns not in results.csv {extra:?}");
    assert_eq!(documented, code, "docs/reference/outputs.md lists the columns in another order than results.csv");
}

#[test]
fn the_flag_glossary_explains_every_flag() {
    let doc = read_doc("docs/reference/flags.md");
    for kind in FlagKind::ALL {
        let heading = format!("### `{}`", kind.name());
        assert!(doc.contains(&heading), "docs/reference/flags.md has no `{heading}` section");
        assert!(!kind.explanation().is_empty(), "{} has no explanation text for the reports", kind.name());
    }
    let headings = doc.lines().filter(|l| l.starts_with("### `")).count();
    assert_eq!(headings, FlagKind::ALL.len(), "docs/reference/flags.md has a flag heading that is not a FlagKind");
}
