//! Every value a run computes can be written and read back (issue 24): rows with NaN, ±∞,
//! subnormal and huge values in every float field, and empty or non-ASCII text in every text
//! field, round-trip through the journal and `summary.json` unchanged, and through
//! `results.csv` as documented (a non-finite number is an empty cell, a finite one is exact).

use luxcheck::compare::{Flag, FlagKind};
use luxcheck::explain::{Budget, Contribution, Explanation, TermEstimate};
use luxcheck::journal::{CaptureRecord, Header, Journal, Record, Writer, JOURNAL_FORMAT, JOURNAL_VERSION};
use luxcheck::results::{ResultRow, RunSummary};
use proptest::prelude::*;

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(5e-324),
        Just(f64::MIN_POSITIVE / 3.0),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(-0.0),
        any::<f64>(),
        -1e6..1e6f64,
    ]
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![Just(String::new()), Just("NaN".to_string()), Just("ün\u{1F4F7} \"q\" ,;\n|".to_string()), "\\PC{0,12}"]
}

/// A row whose every float field takes the next value of `f` and every text field of `t`.
fn row(f: &[f64], t: &[String]) -> ResultRow {
    let mut i = 0;
    let mut next = || {
        i += 1;
        f[(i - 1) % f.len()]
    };
    let mut j = 0;
    let mut word = || {
        j += 1;
        t[(j - 1) % t.len()].clone()
    };
    let explain = Explanation {
        model: Some(word()),
        model_aic: Some(word()),
        aic: Some(next()),
        bic: Some(next()),
        n_observations: 7,
        sigma: Some(next()),
        design_effect: Some(next()),
        explained: Some(next()),
        terms: vec![TermEstimate { term: word(), parameter: "flare".into(), estimate: next(), se: next(), explained: next() }],
        m0_pred_over_raw: Some(next()),
        m0_pred_over_raw_se: Some(next()),
        model_error: Some(word()),
        budget: Some(Budget { low: next(), median: next(), high: next(), unclipped_low: Some(next()), unclipped_high: Some(next()), samples: 3, seed: 9, contributions: vec![Contribution { input: word(), description: word(), low: next(), high: next() }] }),
        ..Default::default()
    };
    ResultRow {
        capture_id: word(),
        manifest: word(),
        frame: Some(2),
        method: Some(word()),
        hdri: Some(word()),
        raw: Some(word()),
        lux_measured: Some(next()),
        ev_lagarde2016: Some(next()),
        ev_exact: Some(next()),
        scale: Some(next()),
        f_number: Some(next()),
        exposure_time: Some(next()),
        iso: Some(next()),
        nd_stops: Some(next()),
        q: Some(next()),
        convention: Some(word()),
        sources: Some(word()),
        lens_profile_used: Some(word()),
        clipped_ratio: Some(next()),
        log2_mean: Some(next()),
        log2_median: Some(next()),
        log2_mad: Some(next()),
        log2_p05: Some(next()),
        log2_p95: Some(next()),
        ci_low: Some(next()),
        ci_high: Some(next()),
        frac_sat_pred: Some(next()),
        frac_sat_raw: Some(next()),
        scale_unclipped: Some(next()),
        scale_unclipped_ci_low: Some(next()),
        scale_unclipped_ci_high: Some(next()),
        scale_unclipped_method: Some(word()),
        tier: Some(word()),
        verdict: word(),
        flags: vec![Flag { kind: FlagKind::Misaligned, evidence: word() }],
        seconds: next(),
        timings: [(word(), next())].into_iter().collect(),
        error: Some(word()),
        plots: vec![word()],
        explain: Some(explain),
    }
}

/// Equality that holds for NaN: both rows written the same way.
fn same(a: &ResultRow, b: &ResultRow) -> bool {
    serde_json::to_string(a).unwrap() == serde_json::to_string(b).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn rows_round_trip_through_the_journal_and_summary_json_unchanged(f in prop::collection::vec(float(), 1..40), t in prop::collection::vec(text(), 1..8)) {
        let original = row(&f, &t);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        let header = Header { format: JOURNAL_FORMAT.into(), version: JOURNAL_VERSION, tool: "luxcheck test".into(), started: String::new(), inputs: vec![], parameters: Default::default() };
        let mut w = Writer::create(&path, &header).unwrap();
        w.append(&Record::Capture(CaptureRecord { capture: original.capture_id.clone(), manifest: original.manifest.clone(), fingerprint: None, rows: vec![original.clone()] })).unwrap();
        let journal = Journal::read(&path).unwrap();
        prop_assert_eq!(journal.torn, 0);
        prop_assert!(same(&journal.captures[0].rows[0], &original), "journal changed the row");

        let summary = RunSummary { tool: "luxcheck test".into(), seconds: f[0], rows: vec![original.clone()], ..Default::default() };
        let file = dir.path().join("summary.json");
        summary.write(&file).unwrap();
        let back = RunSummary::read(&file).unwrap();
        prop_assert!(same(&back.rows[0], &original), "summary.json changed the row");
        prop_assert_eq!(back.seconds.to_bits() == summary.seconds.to_bits(), !summary.seconds.is_nan() || back.seconds.is_nan());
    }

    #[test]
    fn csv_cells_are_exact_for_finite_numbers_and_empty_otherwise(f in prop::collection::vec(float(), 1..40), t in prop::collection::vec(text(), 1..8)) {
        let original = row(&f, &t);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        luxcheck::report::csv_out::write_results_csv(&path, std::slice::from_ref(&original)).unwrap();
        let mut reader = csv::Reader::from_path(&path).unwrap();
        let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
        let record = reader.records().next().unwrap().unwrap();
        for (name, text) in header.iter().zip(record.iter()) {
            let column = luxcheck::results::columns::column(name).unwrap();
            match column.cell(&original) {
                luxcheck::results::columns::Cell::Float(Some(v)) if v.is_finite() => prop_assert_eq!(text.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{}", name),
                luxcheck::results::columns::Cell::Float(_) => prop_assert_eq!(text, "", "{}: a non-finite or absent number is an empty cell", name),
                luxcheck::results::columns::Cell::Text(v) => {
                    let expected = v.unwrap_or_default();
                    prop_assert_eq!(text, expected.as_str(), "{}", name)
                }
                luxcheck::results::columns::Cell::Count(v) => {
                    let expected = v.map(|n| n.to_string()).unwrap_or_default();
                    prop_assert_eq!(text, expected.as_str(), "{}", name)
                }
            }
        }
    }
}
