"""The GIL is released while the library computes, so Python threads run in parallel.

Two luxcheck calls in two threads (test_two_luxcheck_calls_run_concurrently): luxcheck.compare
of two large summary.json files, whose work (reading and parsing both files, matching and
comparing every row, freeing them) is sequential Rust with the GIL released. Both threads start
together. With the GIL held the calls run one after the other: the first finishes at about
half the time the second does. With it released they run at once and finish together, whether
the process gets two cores (wall ≈ one call) or shares one (wall ≈ two calls, interleaved).
Assertion: first finish / last finish > 0.75 (best of 3 runs), retried up to 3 times before
failing; each attempt's figures are in the message.

Why not "wall < 1.6 × one call": this machine is shared, and Linux's autogroup scheduling
(/proc/sys/kernel/sched_autogroup_enabled = 1) gives each session a share of the CPUs, not each
thread. With other agents' builds running, this process's two threads share one session's
share, so two concurrent calls take ≈ 2 × one call even with the GIL released (measured
2026-12-17 at load 6: 1.85–2.04×, first/last finish ≈ 1). The wall ratio is printed.

A luxcheck call beside Python code (test_python_code_runs_while_a_luxcheck_call_computes):

luxcheck's integrators are themselves parallel (rayon over rows, both cores of this machine),
so two concurrent luxcheck calls on 2 cores take about as long as two calls in a row whether
or not the GIL is released: both cores are busy either way. What the GIL decides is whether
*other Python code* runs during a call. The test therefore runs, in a fresh interpreter with
RAYON_NUM_THREADS=1 (the library on one core), a luxcheck call of ≥ 0.3 s in one thread and a
pure-Python loop of the same length in another:

* GIL released: the loop runs during the call. When the call returns, the loop has done about
  call/loop of its iterations, with two free cores (both at full speed) or on a shared one
  (both at half speed, the call taking twice as long);
* GIL held: the loop waits for the call and has done almost none of them (the interpreter hands
  the GIL over only between bytecodes, never into a running Rust call).

Assertion: the share of the loop done when the call returns is more than half of call/loop
(best of 3 runs; not a wall-time ratio, for the autogroup reason above), the whole measurement
retried up to 3 times. An earlier form asserted first finish / last finish > 0.75, which a loop
sized between 1× and 2× the call cannot reach on an idle machine (CI on a fresh runner,
2026-12-17: 0.54–0.69 with the calls overlapping). scripts/bench_python.py also measures two
E_v calls in two threads with the default thread pool.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import luxcheck
from conftest import REPO, require

SCRIPT = textwrap.dedent(
    """
    import json, threading, time
    import numpy as np
    import luxcheck

    def best(f, n=3):
        times = []
        for _ in range(n):
            t0 = time.perf_counter(); f(); times.append(time.perf_counter() - t0)
        return min(times)

    h = 1024
    while True:
        rgb = np.random.default_rng(0).random((h, 2 * h, 3), dtype=np.float32)
        call = lambda: luxcheck.absolute_luminance_calibration(rgb, 1000.0, "exact")
        t_call = best(call)
        if t_call >= 0.3 or h >= 8192:
            break
        h *= 2

    progress = [0]

    def spin(n):
        x = 0
        for k in range(n):
            x += k * k
            if k & 1023 == 0:
                progress[0] = k
        progress[0] = n
        return x

    n = 200_000
    while best(lambda: spin(n), 1) < t_call:
        n *= 2
    loop = lambda: spin(n)
    t_loop = best(loop)

    def both():
        start = threading.Barrier(3)
        done_at_call_end = []
        def run_call():
            start.wait(); call(); done_at_call_end.append(progress[0] / n)
        def run_loop():
            start.wait(); loop()
        progress[0] = 0
        threads = [threading.Thread(target=run_call), threading.Thread(target=run_loop)]
        for t in threads: t.start()
        start.wait(); t0 = time.perf_counter()
        for t in threads: t.join()
        return time.perf_counter() - t0, done_at_call_end[0]

    runs = [both() for _ in range(3)]
    print(json.dumps(dict(height=h, call=t_call, loop=t_loop, both=min(r[0] for r in runs),
                          loop_done_at_call_end=max(r[1] for r in runs), expected_if_overlapping=t_call / t_loop)))
    """
)


def test_python_code_runs_while_a_luxcheck_call_computes():
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    attempts = []
    for _ in range(3):  # the machine is shared: retry a disturbed measurement
        out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True)
        t = json.loads(out.stdout)
        assert t["call"] >= 0.3 or t["height"] >= 8192, t
        attempts.append(t)
        if t["loop_done_at_call_end"] > 0.5 * t["expected_if_overlapping"]:
            return
    raise AssertionError(f"call and Python loop did not overlap in 3 attempts: {attempts}")

def best_of(n, f) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def big_summaries(tmp_path: Path, copies: int) -> tuple[Path, Path]:
    """Two equal summary.json files of `copies` × the rows of one checked capture."""
    capture = require(REPO / "datasets" / "default" / "clean-overcast", "the bundled dataset")
    one = tmp_path / "one"
    luxcheck.check(capture, bootstrap=20).write_report(one)
    summary = json.loads((one / "summary.json").read_text(encoding="utf-8"))
    rows = summary["rows"]
    summary["rows"] = [dict(r, capture_id=f"{r['capture_id']}-{k}") for k in range(copies) for r in rows]
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(summary), encoding="utf-8")
    shutil.copy(a, b)
    return a, b


def test_two_luxcheck_calls_run_concurrently(tmp_path):
    copies = 100
    while True:
        a, b = big_summaries(tmp_path, copies)
        call = lambda: luxcheck.compare(a, b)  # noqa: E731
        assert call() == []
        if best_of(1, call) >= 0.3 or copies >= 64000:
            break
        copies *= 2

    def two() -> tuple[float, float]:
        """Wall time of two concurrent calls, and when the first one finished over when the
        second did (both timed from a common start)."""
        start = threading.Barrier(3)
        ends = []

        def worker():
            start.wait()
            call()
            ends.append(time.perf_counter())

        threads = [threading.Thread(target=worker) for _ in range(2)]
        for t in threads:
            t.start()
        start.wait()
        t0 = time.perf_counter()
        for t in threads:
            t.join()
        return max(ends) - t0, (min(ends) - t0) / (max(ends) - t0)

    attempts = []
    for _ in range(3):
        one = best_of(3, call)
        runs = [two() for _ in range(3)]
        both, overlap = min(r[0] for r in runs), max(r[1] for r in runs)
        attempts.append(dict(one=round(one, 3), two=round(both, 3), ratio=round(both / one, 2), first_over_last=round(overlap, 2)))
        if overlap > 0.75:
            print(f"compare() of {2 * copies} rows: {attempts}")
            break
    else:
        raise AssertionError(f"two compare() calls did not overlap in 3 attempts: {attempts} (rows: {2 * copies})")
