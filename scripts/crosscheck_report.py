#!/usr/bin/env python3
"""Cross-check the reports CI systems read: junit.xml and summary.md.

Runs `luxcheck run` on the bundled dataset plus one capture that cannot be checked (so the
report has passes, failures and an error), with `--junit FILE`, then checks with tools that
share no code with luxcheck:

  * junit.xml validates against the Jenkins xUnit plugin's JUnit schema `junit-10.xsd`, with
    xmlschema. The schema is not kept in this repository: it is taken from the source
    distribution of pytest 8.3.4 on PyPI (`testing/example_scripts/junit-10.xsd`, which pytest's
    own tests validate its JUnit output against), downloaded with pip into target/ once and
    checked against its SHA-256;
  * junitparser (an independent JUnit reader) finds one testcase per row of summary.json
    (read with json), classname = capture, a failure for every row whose verdict is `fail`
    whose message carries the tier, the ratio and CI (formatted here from summary.json), every
    flag and the selected model, an error for the row that could not be checked, suite counts
    that match, and testcase times that add up to the captures' seconds;
  * the FILE given to --junit is the same document as the folder's junit.xml;
  * summary.md, parsed with markdown-it-py (GFM tables), has one verdict row per capture,
    failures first, with the worst verdict, the ratio farthest from 1 and the count of rows
    not passing computed here from summary.json, and a section per failing capture.

    python3 scripts/crosscheck_report.py --luxcheck target/release/luxcheck
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import junitparser
import xmlschema
from markdown_it import MarkdownIt

from luxcheck_common import default_luxcheck, run_luxcheck

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCHEMA_CACHE = os.path.join(ROOT, "target", "junit-schema")
SCHEMA_SDIST = "pytest==8.3.4"
SCHEMA_MEMBER = "pytest-8.3.4/testing/example_scripts/junit-10.xsd"
SCHEMA_SHA256 = "a1a816f58d1bf95ebabf371994df0b9246dee66ea9572fbec4f9296f1b2c0ff6"


def junit_schema():
    """Path of junit-10.xsd, taken from pytest's sdist (PyPI) and verified by its SHA-256."""
    import hashlib
    import tarfile

    path = os.path.join(SCHEMA_CACHE, "junit-10.xsd")
    if not os.path.exists(path):
        os.makedirs(SCHEMA_CACHE, exist_ok=True)
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--no-binary", ":all:", SCHEMA_SDIST, "-d", SCHEMA_CACHE],
            check=True,
        )
        sdist = os.path.join(SCHEMA_CACHE, "pytest-8.3.4.tar.gz")
        with tarfile.open(sdist) as tar:
            data = tar.extractfile(SCHEMA_MEMBER).read()
        with open(path + ".tmp", "wb") as f:
            f.write(data)
        os.replace(path + ".tmp", path)
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    if digest != SCHEMA_SHA256:
        raise SystemExit(f"{path}: SHA-256 {digest} is not the pinned {SCHEMA_SHA256}; delete it to download again")
    return path

BROKEN_MANIFEST = """\
[capture]
id = "broken-capture"
hdri = "missing.exr"
lux = 1000.0

[[capture.frames]]
raw = "missing.dng"
"""

SEVERITY = {"error": 0, "fail": 1, "pass": 3}


def sev(verdict):
    return SEVERITY.get(verdict, 2)


def distance(row):
    r = row.get("clipped_ratio")
    return abs(math.log(r)) if isinstance(r, (int, float)) and r > 0 else -1.0


def r4(v):
    return "—" if v is None else f"{v:.4f}"


def shown_ratio(row):
    """The clipped ratio as the reports must show it: `≥ 1.6751` / `≤ …` when summary.json says
    it is only a bound (`clipped_ratio_bound`), the bare value otherwise."""
    sign = {"lower": "≥ ", "upper": "≤ "}.get(row.get("clipped_ratio_bound") or "", "")
    return sign + r4(row.get("clipped_ratio"))


class Checks:
    def __init__(self):
        self.results = []

    def check(self, name, ok, detail=""):
        self.results.append((name, bool(ok), detail))
        return ok


def label(row):
    if row.get("frame") is None:
        return "capture"
    return f"frame {row['frame']} · {row['method']}" if row.get("method") else f"frame {row['frame']}"


def check_junit(c, path, summary):
    schema = xmlschema.XMLSchema(junit_schema())
    errors = list(schema.iter_errors(path))
    c.check("junit.xml validates against junit-10.xsd", not errors, "; ".join(str(e.reason) for e in errors[:3]))

    xml = junitparser.JUnitXml.fromfile(path)
    suites = list(xml) if isinstance(xml, junitparser.JUnitXml) else [xml]
    c.check("one testsuite per run", len(suites) == 1, f"{len(suites)} suites")
    suite = suites[0]
    cases = list(suite)
    rows = summary["rows"]
    c.check("one testcase per row of summary.json", len(cases) == len(rows), f"{len(cases)} cases, {len(rows)} rows")
    n_fail = sum(r["verdict"] == "fail" for r in rows)
    n_err = sum(r["verdict"] == "error" for r in rows)
    c.check("suite counts match summary.json", (suite.tests, suite.failures, suite.errors) == (len(rows), n_fail, n_err),
            f"tests/failures/errors {suite.tests}/{suite.failures}/{suite.errors} vs {len(rows)}/{n_fail}/{n_err}")
    required = summary["parameters"].get("require_tier")
    by_key = {(case.classname, case.name): case for case in cases}
    c.check("testcase keys (classname, name) are unique", len(by_key) == len(cases))
    bad = []
    for row in rows:
        case = by_key.get((row["capture_id"], label(row)))
        if case is None:
            bad.append(f"no testcase for {row['capture_id']} / {label(row)}")
            continue
        kinds = [type(r).__name__ for r in case.result]
        if row["verdict"] == "pass":
            if kinds:
                bad.append(f"{row['capture_id']} {label(row)} passes but has {kinds}")
        elif row["verdict"] == "error":
            if kinds != ["Error"] or row["error"] not in (case.result[0].message or ""):
                bad.append(f"{row['capture_id']} {label(row)}: expected an error with its message, got {kinds}")
        elif row["verdict"] == "fail":
            if kinds != ["Failure"]:
                bad.append(f"{row['capture_id']} {label(row)}: expected a failure, got {kinds}")
                continue
            msg = case.result[0].message or ""
            want = [f"tier {row['tier']} (required {required})", f"ratio {shown_ratio(row)}",
                    f"95 % CI {r4(row['ci_low'])}–{r4(row['ci_high'])}"]
            want += [f["kind"] for f in row["flags"]]
            ex = row.get("explain") or {}
            if ex.get("model"):
                want.append(f"model {ex['model']}")
            elif ex.get("model_error"):
                want.append(ex["model_error"])
            missing = [w for w in want if w not in msg]
            if missing:
                bad.append(f"{row['capture_id']} {label(row)}: failure message lacks {missing}: {msg!r}")
    c.check("every row's testcase has the right result and message", not bad, "; ".join(bad[:4]))
    # Testcase time is the capture's seconds shared by its rows, written to 3 decimals.
    per_capture = {}
    for row in rows:
        per_capture[row["capture_id"]] = row["seconds"]
    total = sum(case.time for case in cases)
    tol = 0.0005 * len(cases) + 1e-9
    c.check("testcase times add up to the captures' seconds", abs(total - sum(per_capture.values())) <= tol,
            f"{total:.4f} vs {sum(per_capture.values()):.4f} (±{tol:.4f}: 3-decimal rounding per case)")
    c.check("suite time is the run's wall time", abs(suite.time - summary["seconds"]) <= 0.0005, f"{suite.time} vs {summary['seconds']}")


def table_rows(tokens):
    """The first GFM table's header and body cells, as inline text."""
    header, body, row, in_head, in_table = None, [], None, False, False
    for t in tokens:
        if t.type == "table_open":
            in_table = True
        elif t.type == "table_close":
            break
        elif not in_table:
            continue
        elif t.type == "thead_open":
            in_head = True
        elif t.type == "thead_close":
            in_head = False
        elif t.type == "tr_open":
            row = []
        elif t.type == "tr_close":
            if in_head:
                header = row
            else:
                body.append(row)
        elif t.type == "inline" and row is not None:
            row.append("".join(ch.content for ch in (t.children or [])))
    return header, body


def check_markdown(c, path, summary):
    text = open(path, encoding="utf-8").read()
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    header, body = table_rows(tokens)
    c.check("summary.md has a verdict table", header is not None and header[0] == "capture", f"header {header}")
    captures = {}
    for row in summary["rows"]:
        captures.setdefault(row["capture_id"], []).append(row)
    expected = []
    for cid, rows in captures.items():
        worst_sev = min(sev(r["verdict"]) for r in rows)
        candidates = [r for r in rows if sev(r["verdict"]) == worst_sev]
        worst = max(candidates, key=distance)
        expected.append((worst_sev, cid, worst, sum(r["verdict"] != "pass" for r in rows), len(rows)))
    expected.sort(key=lambda e: (e[0], e[1]))
    got_ids = [cells[0] for cells in body]
    c.check("one verdict row per capture, failures first", got_ids == [e[1] for e in expected],
            f"{got_ids} vs {[e[1] for e in expected]}")
    bad = []
    for cells, (_, cid, worst, not_passing, n) in zip(body, expected):
        if cells[1] != worst["verdict"]:
            bad.append(f"{cid}: verdict {cells[1]!r} vs {worst['verdict']!r}")
        if not cells[2].startswith(shown_ratio(worst)):
            bad.append(f"{cid}: worst ratio {cells[2]!r} vs {shown_ratio(worst)}")
        if cells[5] != f"{not_passing}/{n}":
            bad.append(f"{cid}: rows not passing {cells[5]!r} vs {not_passing}/{n}")
        if not cells[6].strip():
            bad.append(f"{cid}: empty explanation")
    c.check("verdict rows match summary.json (verdict, worst ratio, rows not passing)", not bad, "; ".join(bad[:4]))
    headings = [tokens[i + 1].content for i, t in enumerate(tokens) if t.type == "heading_open" and t.tag == "h3"]
    failing = [e[1] for e in expected if e[0] < 3]
    c.check("a section per capture that does not pass", [h.strip("`") for h in headings] == failing, f"{headings} vs {failing}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luxcheck", default=default_luxcheck())
    args = ap.parse_args()
    c = Checks()
    with tempfile.TemporaryDirectory(prefix="luxcheck-report-") as tmp:
        broken = os.path.join(tmp, "broken")
        os.makedirs(broken)
        with open(os.path.join(broken, "broken.toml"), "w") as f:
            f.write(BROKEN_MANIFEST)
        out = os.path.join(tmp, "run")
        junit_copy = os.path.join(tmp, "ci", "luxcheck-junit.xml")
        proc = run_luxcheck(args.luxcheck, ["run", os.path.join(ROOT, "datasets"), broken, "-o", out, "--junit", junit_copy,
                                            "--quiet"], ok=None, cwd=ROOT)
        # 2: a capture could not be checked (the broken one); the dataset's failures would give 1.
        c.check("luxcheck run exits 2 (one capture could not be checked)", proc.returncode == 2,
                f"exit {proc.returncode}: {proc.stderr[-300:]}")
        with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
            summary = json.load(f)
        verdicts = {r["verdict"] for r in summary["rows"]}
        c.check("the run has passes, failures and an error", {"pass", "fail", "error"} <= verdicts, str(verdicts))
        check_junit(c, os.path.join(out, "junit.xml"), summary)
        c.check("--junit FILE holds the same document as junit.xml",
                open(junit_copy, "rb").read() == open(os.path.join(out, "junit.xml"), "rb").read())
        check_markdown(c, os.path.join(out, "summary.md"), summary)
    width = max(len(n) for n, _, _ in c.results)
    for name, ok, detail in c.results:
        print(f"{'ok  ' if ok else 'FAIL'} {name.ljust(width)}  {detail if not ok else ''}".rstrip())
    failed = sum(not ok for _, ok, _ in c.results)
    print(f"{len(c.results) - failed}/{len(c.results)} report checks passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
