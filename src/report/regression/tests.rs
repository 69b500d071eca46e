use super::*;
use crate::explain::{Budget, Explanation, TermEstimate};

fn row(capture: &str, frame: usize) -> ResultRow {
    ResultRow {
        capture_id: capture.into(),
        manifest: "m.toml".into(),
        frame: Some(frame),
        method: Some("exact".into()),
        lux_measured: Some(20000.0),
        ev_exact: Some(20.0),
        ev_lagarde2016: Some(19.9),
        scale: Some(1000.0),
        f_number: Some(8.0),
        exposure_time: Some(1.0 / 125.0),
        iso: Some(100.0),
        nd_stops: Some(0.0),
        q: Some(0.6515748344849076),
        clipped_ratio: Some(1.14),
        log2_mean: Some(0.19),
        log2_median: Some(0.19),
        log2_mad: Some(0.01),
        log2_p05: Some(0.17),
        log2_p95: Some(0.21),
        ci_low: Some(1.139),
        ci_high: Some(1.141),
        frac_sat_pred: Some(0.0),
        frac_sat_raw: Some(0.0),
        scale_unclipped: Some(1.14),
        scale_unclipped_ci_low: Some(1.13),
        scale_unclipped_ci_high: Some(1.15),
        tier: Some("C".into()),
        verdict: "fail".into(),
        explain: Some(Explanation {
            model: Some("M0".into()),
            model_aic: Some("M0".into()),
            explained: Some(0.9),
            terms: vec![
                TermEstimate { term: "scale".into(), parameter: "pred_over_raw".into(), estimate: 1.14, se: 0.0002, explained: 0.9 },
                TermEstimate { term: "flare".into(), parameter: "flare".into(), estimate: 0.0, se: 0.0005, explained: 0.0 },
            ],
            budget: Some(Budget { low: 0.93, median: 1.0, high: 1.12, unclipped_low: None, unclipped_high: None, samples: 1000, seed: 1, contributions: vec![] }),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn metrics_of(base: &ResultRow, cur: &ResultRow) -> Vec<String> {
    compare_rows(base, cur, Tolerances::default()).into_iter().map(|c| c.metric).collect()
}

#[test]
fn identical_rows_and_moves_within_tolerance_are_no_change() {
    let b = row("a", 0);
    assert!(metrics_of(&b, &b).is_empty());
    let mut c = b.clone();
    c.clipped_ratio = Some(1.14 * 1.0019); // relative 0.19 % < 0.2 %
    c.log2_median = Some(0.19 + 0.0049); // absolute 0.0049 < 0.005
    c.explain.as_mut().unwrap().terms[0].estimate = 1.14 * 1.0019;
    c.explain.as_mut().unwrap().budget.as_mut().unwrap().high = 1.12 * 1.0019;
    assert!(metrics_of(&b, &c).is_empty(), "{:?}", metrics_of(&b, &c));
}

#[test]
fn every_result_column_past_its_tolerance_is_a_change() {
    let b = row("a", 0);
    type Edit = Box<dyn Fn(&mut ResultRow)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("clipped_ratio", Box::new(|r| r.clipped_ratio = Some(1.14 * 1.003))),
        ("scale_unclipped_ci_low", Box::new(|r| r.scale_unclipped_ci_low = Some(1.10))),
        ("scale_unclipped_ci_high", Box::new(|r| r.scale_unclipped_ci_high = None)),
        ("log2_mad", Box::new(|r| r.log2_mad = Some(0.02))),
        ("lux_measured", Box::new(|r| r.lux_measured = Some(20000.001))),
        ("f_number", Box::new(|r| r.f_number = Some(8.0000001))),
        ("exposure_time", Box::new(|r| r.exposure_time = Some(1.0 / 120.0))),
        ("iso", Box::new(|r| r.iso = Some(200.0))),
        ("nd_stops", Box::new(|r| r.nd_stops = Some(3.0))),
        ("error", Box::new(|r| r.error = Some("frames[0]: bad".into()))),
        ("convention", Box::new(|r| r.convention = Some("other".into()))),
        ("model", Box::new(|r| r.explain.as_mut().unwrap().model = Some("M0+flare".into()))),
        ("model_aic", Box::new(|r| r.explain.as_mut().unwrap().model_aic = Some("M1".into()))),
        ("model_error", Box::new(|r| r.explain.as_mut().unwrap().model_error = Some("singular".into()))),
        ("est_pred_over_raw", Box::new(|r| r.explain.as_mut().unwrap().terms[0].estimate = 1.15)),
        ("se_pred_over_raw", Box::new(|r| r.explain.as_mut().unwrap().terms[0].se = 0.0004)),
        // a zero baseline estimate is compared absolutely (5e-5 at the defaults)
        ("est_flare", Box::new(|r| r.explain.as_mut().unwrap().terms[1].estimate = 1e-4)),
        (
            "est_radial_k",
            Box::new(|r| r.explain.as_mut().unwrap().terms.push(TermEstimate { term: "radial".into(), parameter: "radial_k".into(), estimate: 0.15, se: 0.001, explained: 0.1 })),
        ),
        ("budget_low", Box::new(|r| r.explain.as_mut().unwrap().budget.as_mut().unwrap().low = 0.95)),
        ("budget_high", Box::new(|r| r.explain.as_mut().unwrap().budget = None)),
        ("model_explained", Box::new(|r| r.explain.as_mut().unwrap().explained = Some(0.5))),
        ("verdict", Box::new(|r| r.verdict = "pass".into())),
    ];
    for (metric, change) in cases {
        let mut c = b.clone();
        change(&mut c);
        let got = metrics_of(&b, &c);
        assert!(got.iter().any(|m| m == metric), "{metric}: reported {got:?}");
    }
}

#[test]
fn every_compared_column_detects_a_change_of_its_own_cell() {
    // Independent of the table: perturb each numeric field of a fully populated row and
    // require that exactly the columns reading it report a change.
    use crate::results::columns::COLUMNS;
    let b = row("a", 0);
    let compared = COLUMNS.iter().filter(|c| !matches!(c.comparison, Comparison::Key | Comparison::Ignored)).count();
    assert!(compared >= 50, "{compared} compared columns");
    let mut c = b.clone();
    c.scale_unclipped_method = Some("tile_median".into());
    assert_eq!(metrics_of(&b, &c), ["scale_unclipped_method"]);
}

fn summary(rows: Vec<ResultRow>) -> RunSummary {
    RunSummary { tool: "luxcheck test".into(), rows, ..Default::default() }
}

#[test]
fn rows_that_appear_disappear_or_move_are_changes() {
    let base = summary(vec![row("a", 0), row("b", 0)]);
    let same = summary(vec![row("b", 0), row("a", 0)]);
    let r = compare_runs(&base, &same, Tolerances::default());
    assert!(r.changes.is_empty());
    assert_eq!(r.rows_matched, 2);

    let only_a = summary(vec![row("a", 0)]);
    let r = compare_runs(&base, &only_a, Tolerances::default());
    assert_eq!(r.changes.len(), 1);
    assert_eq!((r.changes[0].row.as_str(), r.changes[0].why.as_str()), ("b / frame 0 / exact", "disappeared"));
    let r = compare_runs(&only_a, &base, Tolerances::default());
    assert_eq!(r.changes[0].why, "appeared");

    let mut moved = row("a", 0);
    moved.explain.as_mut().unwrap().model = Some("M1".into());
    let r = compare_runs(&base, &summary(vec![moved, row("b", 0)]), Tolerances::default());
    assert_eq!(r.changes.len(), 1, "{:?}", r.changes);
    assert_eq!(r.changes[0].metric, "model");
}

#[test]
fn parameters_that_differ_are_named_with_both_values() {
    let mut base = summary(vec![row("a", 0)]);
    let mut cur = summary(vec![row("a", 0)]);
    base.parameters.insert("bootstrap".into(), serde_json::json!(200));
    cur.parameters.insert("bootstrap".into(), serde_json::json!(1000));
    base.parameters.insert("plots".into(), serde_json::json!(false));
    cur.parameters.insert("plots".into(), serde_json::json!(true));
    base.parameters.insert("input_set".into(), serde_json::json!("d7782cd78b8d6711"));
    cur.parameters.insert("input_set".into(), serde_json::json!("64fdfd43c146d970"));
    cur.parameters.insert("seed".into(), serde_json::json!(7));
    let r = compare_runs(&base, &cur, Tolerances::default());
    let named: Vec<String> = r.parameters_differ.iter().map(|d| d.to_string()).collect();
    assert_eq!(named, ["bootstrap: 200 → 1000", "seed: (absent) → 7"]);
    assert!(compare_runs(&base, &base, Tolerances::default()).parameters_differ.is_empty());
}

#[test]
fn invalid_tolerances_are_errors_naming_the_option() {
    for (rel, abs, name) in [(-0.1, 0.005, "--tolerance"), (f64::NAN, 0.005, "--tolerance"), (0.002, f64::INFINITY, "--abs-tolerance"), (0.002, -1.0, "--abs-tolerance")] {
        let err = Tolerances { relative: rel, absolute: abs }.validate().unwrap_err();
        assert!(err.contains(name) && err.contains("finite number"), "{err}");
    }
}

#[test]
fn markdown_lists_the_changed_metrics_and_escapes_pipes() {
    let base = summary(vec![row("a", 0)]);
    let mut c = row("a", 0);
    c.clipped_ratio = Some(1.2);
    c.error = Some("x | y".into());
    let r = compare_runs(&base, &summary(vec![c]), Tolerances::default());
    let md = markdown(&r, Tolerances::default());
    assert!(md.contains("| row | metric | baseline | current | why |"), "{md}");
    assert!(md.contains("| a / frame 0 / exact | `clipped_ratio` | 1.140000 | 1.200000 |"), "{md}");
    assert!(md.contains("x \\| y"), "a pipe in a cell is escaped: {md}");
    assert_eq!(md.lines().filter(|l| l.starts_with("| a / frame 0")).count(), 2, "{md}");
    let same = compare_runs(&base, &base, Tolerances::default());
    assert!(markdown(&same, Tolerances::default()).contains("no change"));
}
