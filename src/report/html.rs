//! `report.html`: one self-contained page (images inlined). It opens with one verdict per
//! capture (failures first, each linking to its section), then the run's charts, every row, one
//! section per capture with its flags explained, and what the flags mean.
//!
//! Each part of the page is one function that appends to the page ([`header`],
//! [`verdict_table`], [`run_charts`], [`rows_table`], [`capture_section`], [`flag_glossary`]),
//! so further sections can be added beside them. Numbers are in fixed notation with units
//! ([`super::format`]).

use std::fmt::Write as _;
use std::path::Path;

use super::format::{self, ratio};
use crate::compare::FlagKind;
use super::verdicts::{capture_verdicts, explanation, row_label, worst_first, CaptureVerdict};
use super::{ReportError, ResultRow, RunSummary};
use crate::photometry::exposure::SATURATION_SPEED_CONSTANT;
use crate::util::atomic_write_bytes;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Plot files relative to the run folder, looked up in each folder in turn.
pub struct PlotDirs<'a>(pub &'a [&'a Path]);

impl PlotDirs<'_> {
    fn read(&self, rel: &str) -> Option<Vec<u8>> {
        self.0.iter().find_map(|d| std::fs::read(d.join(rel)).ok())
    }

    fn exists(&self, rel: &str) -> bool {
        self.0.iter().any(|d| d.join(rel).is_file())
    }

    /// Inlines a PNG as a data URI `<img>` (with `class` if not empty), or says it is missing.
    pub fn inline_png(&self, rel: &str, alt: &str, class: &str) -> String {
        match self.read(rel) {
            Some(bytes) => format!(
                "<img{} alt=\"{}\" src=\"data:image/png;base64,{}\">",
                if class.is_empty() { String::new() } else { format!(" class=\"{class}\"") },
                escape(alt),
                base64::Engine::encode(&base64::engine::general_purpose::STANDARD, bytes)
            ),
            None => format!("<p class=\"missing\">plot {} missing</p>", escape(rel)),
        }
    }
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:2em;color:#222;max-width:1400px}
table{border-collapse:collapse;margin:0.6em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right;font-size:13px}
th{background:#f0f0f0}td.l,th.l{text-align:left}.error{background:#fde2e2}.fail{background:#fff0d6}.pass{background:#e4f5e4}
.inconclusive{background:#eeeeee}section{border-top:2px solid #888;margin-top:2em;padding-top:0.5em}
img{max-width:100%;margin:4px;border:1px solid #ddd}.flag{margin:0.3em 0}.flag b{font-family:monospace}
.err{background:#fde2e2;padding:0.6em;border-left:4px solid #c00;white-space:pre-wrap}.missing{color:#a00}
img.frames{image-rendering:pixelated}figure{margin:4px 0}.small{color:#666;font-size:12px}
table.verdicts td,table.verdicts th{font-size:14px;padding:4px 10px}td.v{font-weight:bold;text-transform:uppercase}td.n{white-space:nowrap}";

/// Writes the report for `summary` (plots are read from `run_dir`).
pub fn write_report(path: &Path, run_dir: &Path, summary: &RunSummary) -> Result<(), ReportError> {
    let html = report_html(summary, &[run_dir]);
    atomic_write_bytes(path, html.as_bytes()).map_err(|e| ReportError::io(path, e))
}

/// The report page of `summary`; plots (paths relative to the run folder) are read from the
/// first of `plot_dirs` that has them.
pub fn report_html(summary: &RunSummary, plot_dirs: &[&Path]) -> String {
    let plots = PlotDirs(plot_dirs);
    let mut h = String::new();
    let _ = write!(h, "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>luxcheck report</title><style>{STYLE}</style></head><body>");
    header(&mut h, summary);
    let verdicts = capture_verdicts(&summary.rows);
    verdict_table(&mut h, &verdicts);
    parameters(&mut h, summary);
    run_charts(&mut h, &plots);
    rows_table(&mut h, &worst_first(&summary.rows));
    for v in &verdicts {
        capture_section(&mut h, v, &plots);
    }
    flag_glossary(&mut h);
    h.push_str("</body></html>\n");
    h
}

/// Title, tool, start, wall time, inputs and the counts.
pub fn header(h: &mut String, summary: &RunSummary) {
    let c = &summary.counts;
    let _ = write!(
        h,
        "<h1>luxcheck report</h1><p class=\"small\">{} · started {} · {} s · inputs: {}</p>\
         <p><b>{}</b> captures, <b>{}</b> rows: <b>{}</b> pass, <b>{}</b> fail, <b>{}</b> error.</p>",
        escape(&summary.tool),
        escape(&summary.started),
        format::fixed(summary.seconds, 3),
        escape(&summary.inputs.join(", ")),
        c.captures,
        c.rows,
        c.pass,
        c.fail,
        c.error
    );
    if let Some(inc) = &summary.incomplete {
        let _ = write!(h, "<div class=\"err\"><b>INCOMPLETE</b> ({}): {} of {} captures checked, {} not started, {} abandoned. The verdicts below cover only the captures checked.</div>", escape(&inc.reason), inc.captures_done, inc.captures_total, inc.captures_not_started, inc.captures_abandoned);
    }
}

/// One row per capture, failures first: verdict, worst ratio with its CI and row, tier, how
/// many rows do not pass, and the model or flag that explains it; each links to its section.
pub fn verdict_table(h: &mut String, verdicts: &[CaptureVerdict<'_>]) {
    h.push_str(
        "<h2>Verdicts (one line per capture, failures first)</h2><table class=\"verdicts\"><tr><th class=\"l\">capture</th><th class=\"l\">verdict</th>\
         <th>worst ratio pred/raw</th><th>95 % CI</th><th class=\"l\">worst row</th><th>tier</th><th>rows not passing</th><th class=\"l\">explained by</th></tr>",
    );
    for v in verdicts {
        let w = v.worst;
        let _ = write!(
            h,
            "<tr class=\"{cls}\"><td class=\"l\"><a href=\"#{id}\">{cid}</a></td><td class=\"l v\">{verdict}</td><td>{ratio}</td><td class=\"n\">{ci}</td><td class=\"l n\">{label}</td><td>{tier}</td><td>{bad} of {n}</td><td class=\"l\">{why}</td></tr>",
            cls = escape(v.verdict),
            id = anchor(v.capture_id),
            cid = escape(v.capture_id),
            verdict = escape(v.verdict),
            ratio = ratio(w.clipped_ratio),
            ci = format::interval(w.ci_low, w.ci_high),
            label = escape(&row_label(w)),
            tier = escape(w.tier.as_deref().unwrap_or(format::MISSING)),
            bad = v.not_passing,
            n = v.rows.len(),
            why = escape(&explanation(w)),
        );
    }
    h.push_str("</table>");
}

/// The parameters that change results, in one small line.
pub fn parameters(h: &mut String, summary: &RunSummary) {
    let params: Vec<String> = summary.parameters.iter().map(|(k, v)| format!("{}={}", escape(k), escape(&v.to_string()))).collect();
    let _ = write!(h, "<p class=\"small\">parameters: {}</p>", params.join(" · "));
}

/// The run-level charts (ratio of every row, rows per tier).
pub fn run_charts(h: &mut String, plots: &PlotDirs<'_>) {
    for plot in ["plots/run_ratio_by_capture.png", "plots/run_tiers.png"] {
        if plots.exists(plot) {
            h.push_str(&plots.inline_png(plot, plot, ""));
        }
    }
}

/// Every row, worst first.
pub fn rows_table(h: &mut String, rows: &[&ResultRow]) {
    h.push_str("<h2>All rows (failures first)</h2><table><tr><th class=\"l\">capture</th><th>frame</th><th class=\"l\">method</th><th>ratio</th><th>95 % CI</th><th>log2 median</th><th>tier</th><th class=\"l\">verdict</th><th class=\"l\">flags / error</th></tr>");
    for r in rows {
        let note = match &r.error {
            Some(e) => escape(e),
            None => escape(&r.flag_names().replace(';', ", ")),
        };
        let _ = write!(
            h,
            "<tr class=\"{v}\"><td class=\"l\"><a href=\"#{id}\">{cid}</a></td><td>{f}</td><td class=\"l\">{m}</td><td>{ratio}</td><td class=\"n\">{ci}</td><td>{med}</td><td>{t}</td><td class=\"l\">{v}</td><td class=\"l\">{note}</td></tr>",
            v = escape(&r.verdict),
            id = anchor(&r.capture_id),
            cid = escape(&r.capture_id),
            f = r.frame.map(|f| f.to_string()).unwrap_or_default(),
            m = escape(r.method.as_deref().unwrap_or("")),
            ratio = ratio(r.clipped_ratio),
            ci = format::interval(r.ci_low, r.ci_high),
            med = format::decimals(r.log2_median, 4),
            t = escape(r.tier.as_deref().unwrap_or("")),
        );
    }
    h.push_str("</table>");
}

/// `8` for 8.0, `5.6` for 5.6: an f-number or ISO as marked on the camera (4 significant digits).
fn marked(v: Option<f64>) -> String {
    let s = format::opt_fixed(v, 4);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// One capture: its files and meter reading, then each row.
pub fn capture_section(h: &mut String, v: &CaptureVerdict<'_>, plots: &PlotDirs<'_>) {
    let first = v.rows[0];
    let _ = write!(h, "<section id=\"{}\"><h2>{} · {}</h2><p class=\"small\">manifest {}", anchor(v.capture_id), escape(v.capture_id), escape(v.verdict), escape(&first.manifest));
    if let Some(hdri) = &first.hdri {
        let _ = write!(
            h,
            " · HDRI {} · metered {} · E_v of the uncalibrated HDRI (HDRI units): {} exact, {} lagarde2016",
            escape(hdri),
            format::lux(first.lux_measured),
            format::opt_fixed(first.ev_exact, 5),
            format::opt_fixed(first.ev_lagarde2016, 5)
        );
    }
    h.push_str("</p>");
    stage_timings_html(h, &first.timings);
    // Frame by frame; rows of one frame share its plot files, which are shown once.
    let mut rows = v.rows.clone();
    rows.sort_by_key(|r| r.key());
    let mut shown: Vec<&str> = Vec::new();
    for r in rows {
        row_block(h, r, plots, &mut shown);
    }
    h.push_str("</section>");
}

/// The capture's stage timings (wall seconds, from `summary.json`'s `timings`) as one table
/// row of stages and one of seconds, slowest stage in bold; nothing when there are none.
fn stage_timings_html(h: &mut String, timings: &std::collections::BTreeMap<String, f64>) {
    if timings.is_empty() {
        return;
    }
    let slowest = timings.values().copied().fold(f64::NEG_INFINITY, f64::max);
    let total: f64 = timings.values().sum();
    let (mut head, mut cells) = (String::new(), String::new());
    for (stage, &seconds) in timings {
        let _ = write!(head, "<th>{}</th>", escape(stage));
        if seconds == slowest {
            let _ = write!(cells, "<td><b>{seconds:.3}</b></td>");
        } else {
            let _ = write!(cells, "<td>{seconds:.3}</td>");
        }
    }
    let _ = write!(h, "<p class=\"small\">stage timings, s (sum {total:.2}):</p><table class=\"small\"><tr>{head}</tr><tr>{cells}</tr></table>");
}

/// One row: verdict line, exposure settings, statistics, flags, explanation and the plots that
/// are not in `shown` yet (their paths are added to it).
pub fn row_block<'r>(h: &mut String, r: &'r ResultRow, plots: &PlotDirs<'_>, shown: &mut Vec<&'r str>) {
    if let Some(err) = &r.error {
        let _ = write!(h, "<div class=\"err\"><b>could not be checked:</b> {}</div>", escape(err));
        return;
    }
    let h_sat = r.iso.filter(|s| *s > 0.0).map(|s| SATURATION_SPEED_CONSTANT / s);
    let _ = write!(
        h,
        "<h3 class=\"{v}\">{label} · ratio {ratio} (95 % CI {ci}) · tier {t} · {v}</h3>\
         <p class=\"small\">{raw} · f/{n} · {et} · ISO {iso} · ND {nd} stops · q = {q} · saturation exposure 78/S = {hsat} · \
         calibration scale × {scale} (HDRI value → cd/m²) · {conv}{src}</p>\
         <table><tr><th>log2 mean</th><th>median</th><th>MAD</th><th>p05</th><th>p95</th><th>sat. pred</th><th>sat. raw</th><th>seconds</th></tr>\
         <tr><td>{mean}</td><td>{med}</td><td>{mad}</td><td>{p05}</td><td>{p95}</td><td>{sp}</td><td>{sr}</td><td>{sec}</td></tr></table>",
        v = escape(&r.verdict),
        label = escape(&row_label(r)),
        ratio = ratio(r.clipped_ratio),
        ci = format::interval(r.ci_low, r.ci_high),
        t = escape(r.tier.as_deref().unwrap_or("")),
        raw = escape(r.raw.as_deref().unwrap_or("")),
        n = marked(r.f_number),
        et = format::exposure_time(r.exposure_time),
        iso = marked(r.iso),
        nd = marked(r.nd_stops),
        q = format::opt_fixed(r.q, 4),
        hsat = format::exposure(h_sat),
        scale = format::opt_fixed(r.scale, 5),
        conv = escape(r.convention.as_deref().unwrap_or("")),
        src = r.sources.as_deref().map(|s| format!(" · {}", escape(s))).unwrap_or_default(),
        mean = format::decimals(r.log2_mean, 4),
        med = format::decimals(r.log2_median, 4),
        mad = format::decimals(r.log2_mad, 4),
        p05 = format::decimals(r.log2_p05, 4),
        p95 = format::decimals(r.log2_p95, 4),
        sp = format::percent(r.frac_sat_pred, 3),
        sr = format::percent(r.frac_sat_raw, 3),
        sec = format::fixed(r.seconds, 3),
    );
    if r.flags.is_empty() {
        h.push_str("<p class=\"flag\">No QA flags.</p>");
    }
    for flag in &r.flags {
        let _ = write!(h, "<div class=\"flag\"><b>{}</b>: {} <br><span class=\"small\">{}</span></div>", flag.kind.name(), escape(&flag.evidence), escape(flag.kind.explanation()));
    }
    if let Some(ex) = &r.explain {
        explanation_html(h, ex);
    }
    for plot in r.plots.iter().filter(|p| p.ends_with(".png")) {
        if shown.contains(&plot.as_str()) {
            continue;
        }
        shown.push(plot);
        if plot.contains("pred_vs_raw") {
            // Developed frames are small (superpixel): the PNG is enlarged and labelled itself.
            let _ = write!(
                h,
                "<figure>{}<figcaption class=\"small\">predicted (left) and raw frame (right) at the same display mapping: 1.0 = saturation = white, gamma 2.2; dark red: outside the view</figcaption></figure>",
                plots.inline_png(plot, plot, "frames")
            );
        } else {
            h.push_str(&plots.inline_png(plot, plot, ""));
        }
    }
}

/// What every flag means.
pub fn flag_glossary(h: &mut String) {
    h.push_str("<section><h2>What the flags mean</h2>");
    for kind in FlagKind::ALL {
        let _ = write!(h, "<div class=\"flag\"><b>{}</b>: {}</div>", kind.name(), escape(kind.explanation()));
    }
    h.push_str("</section>");
}

/// The explanation block of a row: the selected model with its terms, the candidates' AIC/BIC
/// and the uncertainty budget's inputs.
fn explanation_html(h: &mut String, ex: &crate::explain::Explanation) {
    h.push_str("<div class=\"explain\"><h4>Explanation</h4>");
    match (&ex.model, &ex.model_error) {
        (Some(model), _) => {
            let _ = write!(
                h,
                "<p>Selected model (BIC): <b>{}</b> · AIC picks <b>{}</b> · explains {} of the discrepancy · n = {} tile × channel observations, design effect {} (n_eff = {}) · σ(ln) = {}</p>",
                escape(model),
                escape(ex.model_aic.as_deref().unwrap_or(format::MISSING)),
                format::percent(ex.explained, 3),
                ex.n_observations,
                format::opt_fixed(ex.design_effect, 3),
                format::decimals(ex.design_effect.map(|d| ex.n_observations as f64 / d), 0),
                format::opt_fixed(ex.sigma, 3),
            );
            h.push_str("<table><tr><th class=\"l\">term</th><th class=\"l\">parameter</th><th>estimate</th><th>SE</th><th>unique share explained</th></tr>");
            for t in &ex.terms {
                let _ = write!(
                    h,
                    "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(&t.term),
                    escape(&t.parameter),
                    format::fixed(t.estimate, 5),
                    format::fixed(t.se, 3),
                    format::percent(Some(t.explained), 3)
                );
            }
            h.push_str("</table><details><summary class=\"small\">all candidates</summary><table><tr><th class=\"l\">model</th><th>params</th><th>AIC</th><th>BIC</th></tr>");
            for c in &ex.candidates {
                let _ = write!(h, "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>", escape(&c.model), c.n_params, format::decimals(Some(c.aic), 1), format::decimals(Some(c.bic), 1));
            }
            h.push_str("</table></details>");
        }
        (None, Some(err)) => {
            let _ = write!(h, "<p class=\"small\">No explanatory model: {}</p>", escape(err));
        }
        (None, None) => {}
    }
    if let Some(c) = &ex.convention {
        let _ = write!(
            h,
            "<p>Renderer convention: <b>{}</b> (pred/render × {}, {} SE from the fitted scale): {}</p>",
            escape(&c.name),
            format::fixed(c.factor, 5),
            format::decimals(Some(c.z), 2),
            escape(&c.description)
        );
    }
    if let Some(b) = &ex.budget {
        let _ = write!(
            h,
            "<p>Uncertainty budget: pred/raw explained by the stated inputs <b>{}–{}</b> (median {}, 95 %, {} Monte Carlo samples, seed {})</p>",
            ratio(Some(b.low)),
            ratio(Some(b.high)),
            ratio(Some(b.median)),
            b.samples,
            b.seed
        );
        h.push_str("<table><tr><th class=\"l\">input</th><th>low</th><th>high</th><th class=\"l\">what</th></tr>");
        for c in &b.contributions {
            let _ = write!(h, "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>", escape(&c.input), ratio(Some(c.low)), ratio(Some(c.high)), escape(&c.description));
        }
        h.push_str("</table>");
    }
    h.push_str("</div>");
}

/// An id usable as an HTML anchor.
pub fn anchor(id: &str) -> String {
    let s: String = id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("c-{s}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Counts, VERDICT_FAIL, VERDICT_PASS};

    #[test]
    fn verdict_table_comes_before_charts_and_numbers_are_fixed_with_units() {
        let rows = vec![
            ResultRow { capture_id: "ok".into(), frame: Some(0), method: Some("exact".into()), clipped_ratio: Some(0.99971), tier: Some("A".into()), verdict: VERDICT_PASS.into(), hdri: Some("h.exr".into()), lux_measured: Some(12000.0), ev_exact: Some(13.613572), scale: Some(881.4786), iso: Some(100.0), f_number: Some(8.0), exposure_time: Some(0.004), ..Default::default() },
            ResultRow { capture_id: "bad".into(), frame: Some(0), method: Some("exact".into()), clipped_ratio: Some(1.67612), tier: Some("fail".into()), verdict: VERDICT_FAIL.into(), ..Default::default() },
        ];
        let s = RunSummary { counts: Counts::of(&rows), rows, ..Default::default() };
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("plots")).unwrap();
        std::fs::write(dir.path().join("plots/run_tiers.png"), b"png").unwrap();
        let html = report_html(&s, &[dir.path()]);
        let verdicts = html.find("<h2>Verdicts").unwrap();
        assert!(verdicts < html.find("data:image/png").unwrap());
        assert!(html.find("href=\"#c-bad\"").unwrap() < html.find("href=\"#c-ok\"").unwrap());
        assert!(html.contains("metered 12000 lx") && html.contains("13.614 exact") && html.contains("× 881.48") && html.contains("0.7800 lx·s") && html.contains("1/250 s") && html.contains("f/8 "));
        assert!(html.contains("<td>1.6761</td>"));
        let numbers_with_exponent = regex_like_exponent(&html);
        assert!(numbers_with_exponent.is_empty(), "{numbers_with_exponent:?}");
    }

    /// Substrings like `1.36e1` or `6.5e-4` in the body, outside the inlined images (the
    /// style sheet's colours such as `#fde2e2` are not numbers).
    fn regex_like_exponent(html: &str) -> Vec<String> {
        let html = html.split_once("</head>").map_or(html, |p| p.1);
        let text: String = html.split("data:image/png;base64,").enumerate().map(|(i, s)| if i == 0 { s } else { s.split_once('"').map_or("", |p| p.1) }).collect();
        let b = text.as_bytes();
        let mut out = Vec::new();
        for i in 1..b.len().saturating_sub(2) {
            if b[i] == b'e' && b[i - 1].is_ascii_digit() && (b[i + 1].is_ascii_digit() || (b[i + 1] == b'-' && b[i + 2].is_ascii_digit())) {
                out.push(text[i.saturating_sub(6)..(i + 4).min(text.len())].to_string());
            }
        }
        out
    }
}
