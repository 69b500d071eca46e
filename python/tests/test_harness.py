"""check() and compare() against the command line they bind (luxcheck::run::run and
luxcheck::report::regression::compare_runs).

The reference of check() is the CLI's own run of the same inputs (the built binary
target/release/luxcheck, `luxcheck run`), compared with `luxcheck compare --tolerance 0
--abs-tolerance 0` (every computed column equal to the last bit) and cell by cell against its
results.csv. Both runs use --bootstrap 200 to be quick; both skip per-frame plots, which change
no result (`compare` leaves the `plots` switch out of its parameter check).
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import luxcheck
from conftest import REPO, require

DATASET = REPO / "datasets" / "default"
BOOTSTRAP = 200


def luxcheck_binary() -> Path:
    """The CLI built from this checkout (`cargo test --release --no-run` builds it)."""
    path = Path(os.environ.get("LUXCHECK_BIN", REPO / "target" / "release" / "luxcheck"))
    return require(path, "the luxcheck binary: cargo test --release --no-run")


def dataset_counts() -> tuple[int, int]:
    """(captures, rows) of the bundled dataset, read from its manifests: a row per frame and
    each of the two default methods."""
    manifests = sorted(DATASET.glob("*/capture.toml"))
    try:
        import tomllib  # CPython >= 3.11
    except ImportError:  # the manifests write one [[capture.frames]] table per frame
        frames = sum(m.read_text(encoding="utf-8").count("[[capture.frames]]") for m in manifests)
    else:
        frames = sum(len(tomllib.loads(m.read_text(encoding="utf-8"))["capture"]["frames"]) for m in manifests)
    return len(manifests), 2 * frames


def typed(text: str, like):
    """A results.csv cell as the type the Python row holds (the CSV writes None as "")."""
    if text == "":
        return None
    if isinstance(like, bool):
        raise AssertionError("no column is boolean")
    if isinstance(like, int):
        return int(text)
    if isinstance(like, float):
        return float(text)
    return text


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    proc = subprocess.run(
        [str(luxcheck_binary()), "--quiet", "run", str(DATASET), "--bootstrap", str(BOOTSTRAP), "--no-plots", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    # Exit 1: a row failed its tier, as several of the dataset's captures are built to.
    assert proc.returncode in (0, 1), proc.stderr
    return out


@pytest.fixture(scope="module")
def py_results() -> luxcheck.Results:
    require(DATASET, "the bundled dataset")
    return luxcheck.check(DATASET, bootstrap=BOOTSTRAP)


def test_check_written_with_write_report_equals_the_clis_run_under_compare_tolerance_0(cli_run, py_results, tmp_path):
    out = tmp_path / "py"
    py_results.write_report(out)
    for name in ("results.csv", "summary.json", "summary.md", "junit.xml", "report.html"):
        assert (out / name).is_file(), name
    proc = subprocess.run(
        [str(luxcheck_binary()), "--json", "compare", str(cli_run), str(out), "--tolerance", "0", "--abs-tolerance", "0"],
        capture_output=True,
        text=True,
    )
    verdict = json.loads(proc.stdout)
    assert proc.returncode == 0, verdict["changes"]
    assert verdict["changes"] == [] and verdict["parameters_differ"] == []
    assert verdict["rows_matched"] == len(py_results.rows) == dataset_counts()[1]


def test_check_rows_are_the_clis_results_csv_cell_for_cell(cli_run, py_results):
    with open(cli_run / "results.csv", newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        cli_rows = list(reader)
    assert header == py_results.columns
    assert len(cli_rows) == len(py_results.rows)
    for cli_row, row in zip(cli_rows, py_results.rows):
        assert list(row) == header
        for name, text in zip(header, cli_row):
            if name == "seconds":  # wall time of the row: differs between any two runs
                continue
            value = row[name]
            assert typed(text, value) == value, (row["capture_id"], row["frame"], row["method"], name, text, value)
            if isinstance(value, float):
                assert math.isfinite(value)


def test_summary_is_the_summary_json_object(cli_run, py_results, tmp_path):
    py_results.write_report(tmp_path)
    written = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert py_results.summary == written
    cli = json.loads((cli_run / "summary.json").read_text(encoding="utf-8"))
    assert set(py_results.summary) == set(cli)
    assert py_results.summary["counts"] == cli["counts"]
    assert py_results.summary["parameters"]["plots"] is False


def test_results_to_pandas_has_the_csv_columns(py_results):
    pd = pytest.importorskip("pandas") if os.environ.get("CI") != "true" else __import__("pandas")
    df = py_results.to_pandas()
    assert list(df.columns) == py_results.columns
    assert len(df) == len(py_results) == dataset_counts()[1]
    assert df["clipped_ratio"].dtype.kind == "f"
    assert df["frame"].dtype.kind == "i"
    assert sorted(df["capture_id"].unique()) == sorted({r["capture_id"] for r in py_results.rows})
    assert isinstance(df, pd.DataFrame)


def test_results_status_and_repr(py_results):
    # Several default captures are built to fail their tier (bias-1.14, sun-clipped, vignetting-cos4).
    assert py_results.status == "failed"
    captures, rows = dataset_counts()
    assert repr(py_results) == f"<luxcheck.Results: {rows} rows, {captures} captures, failed>"
    assert py_results.output is None


def test_check_keeps_the_run_folder_when_given_output(tmp_path):
    manifest = next(DATASET.glob("clean-overcast/*.toml"))
    r = luxcheck.check(manifest, bootstrap=50, explain=False, methods="exact", output=tmp_path / "run")
    assert Path(r.output) == tmp_path / "run"
    assert (tmp_path / "run" / "journal.jsonl").is_file() and (tmp_path / "run" / "results.csv").is_file()
    assert {row["method"] for row in r.rows} == {"exact"} and len(r) == 2
    assert r.summary["parameters"]["explain"] is False and r.summary["parameters"]["bootstrap"] == 50
    assert r.rows[0]["model"] is None  # no explanation stage: empty cells are None


def test_compare_of_a_run_with_itself_is_empty_and_names_a_moved_metric(py_results, tmp_path):
    assert luxcheck.compare(py_results, py_results, tolerance=0, abs_tolerance=0) == []
    base, cur = tmp_path / "base", tmp_path / "cur"
    py_results.write_report(base)
    py_results.write_report(cur)
    summary = json.loads((cur / "summary.json").read_text(encoding="utf-8"))
    summary["rows"][0]["clipped_ratio"] *= 1.01
    (cur / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    changes = luxcheck.compare(base, cur)
    assert [(c["metric"], c["why"]) for c in changes] == [("clipped_ratio", "relative change 1.00e-2 > 2.0e-3")]
    assert luxcheck.compare(base, cur, tolerance=0.02) == []
    # The same changes as the CLI's gate on the same folders.
    proc = subprocess.run([str(luxcheck_binary()), "--json", "compare", str(base), str(cur)], capture_output=True, text=True)
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["changes"] == changes
    assert luxcheck.compare(py_results, cur / "summary.json") == changes


def test_compare_errors(tmp_path, py_results):
    with pytest.raises(FileNotFoundError, match=str(tmp_path / "nope")):
        luxcheck.compare(tmp_path / "nope", py_results)
    (tmp_path / "summary.json").write_text("{}", encoding="utf-8")
    with pytest.raises(ValueError, match=r"summary.json: not a luxcheck summary.json"):
        luxcheck.compare(py_results, tmp_path)
    with pytest.raises(ValueError, match=r"tolerance -1: expected a finite number ≥ 0"):
        luxcheck.compare(py_results, py_results, tolerance=-1)
    with pytest.raises(ValueError, match=r"current: expected a luxcheck.Results, a run folder or a summary.json path"):
        luxcheck.compare(py_results, 42)


def broken_copy(tmp_path: Path) -> Path:
    """The clean-overcast capture beside a copy whose manifest has a misspelt key."""
    root = tmp_path / "data"
    shutil.copytree(DATASET / "clean-overcast", root / "clean-overcast")
    good = next((root / "clean-overcast").glob("*.toml"))
    text = good.read_text(encoding="utf-8")
    broken = root / "clean-overcast" / "broken.toml"
    broken.write_text(text.replace("lux =", "luks =", 1).replace('id = "clean-overcast"', 'id = "broken"', 1), encoding="utf-8")
    return root


def test_a_broken_manifest_is_a_value_error_naming_it_with_the_results_attached(tmp_path):
    root = broken_copy(tmp_path)
    with pytest.raises(ValueError, match=r"1 of 3 rows could not be checked:\n  broken \(.*broken.toml\): .*luks") as e:
        luxcheck.check(root, bootstrap=20, explain=False, methods="exact")
    results = e.value.results
    assert [r["verdict"] for r in results.rows].count("error") == 1
    assert results.status == "error"


def test_errors_rows_returns_a_broken_manifest_as_an_error_row_as_the_cli_does(tmp_path):
    root = broken_copy(tmp_path)
    r = luxcheck.check(root, bootstrap=20, explain=False, methods="exact", errors="rows")
    errors = [row for row in r.rows if row["verdict"] == "error"]
    assert len(errors) == 1 and errors[0]["capture_id"] == "broken" and "luks" in errors[0]["error"]
    assert len(r) == 3


def test_check_argument_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match=str(tmp_path / "missing")):
        luxcheck.check(tmp_path / "missing")
    with pytest.raises(ValueError, match=r"no \*.toml capture manifests found"):
        luxcheck.check(tmp_path)
    with pytest.raises(ValueError, match=r"require_tier: `D` is not a tier: expected A, B or C"):
        luxcheck.check(DATASET, require_tier="D")
    with pytest.raises(ValueError, match=r"methods: unknown illuminance method `simpson`"):
        luxcheck.check(DATASET, methods=["exact", "simpson"])
    with pytest.raises(ValueError, match=r"plots: per-frame plots need output="):
        luxcheck.check(DATASET, plots=True)
    with pytest.raises(ValueError, match=r"errors: `ignore`"):
        luxcheck.check(DATASET, errors="ignore")
    with pytest.raises(ValueError, match=r"paths: an empty list"):
        luxcheck.check([])


def test_sigterm_ends_the_interpreter_after_check_returns(tmp_path):
    # luxcheck::run installs SIGINT/SIGTERM handlers for the run (the CLI's "finish the captures
    # in flight"); check() puts Python's dispositions back, so SIGTERM ends the process again.
    script = (
        "import sys, time, luxcheck\n"
        f"luxcheck.check({str(DATASET / 'clean-overcast')!r}, bootstrap=10, explain=False, methods='exact')\n"
        "print('checked', flush=True)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "checked"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == -signal.SIGTERM
    finally:
        proc.kill()
