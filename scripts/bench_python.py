#!/usr/bin/env python3
"""Benchmark of the Python package (python/, issue 20), every figure a ratio measured in this
one run on this machine:

1. E_v of an 8192×4096 RGB float32 panorama (402 MB) from Python, luxcheck's
   ``upper_hemisphere_illuminance(method="lagarde2016")``, against colour-hdri 0.2.6's
   ``upper_hemisphere_illuminance_Lagarde2016`` on the same array (target ≥ 30×), and
   against the Rust bench of the same shape, dtype and layout (``cargo bench --bench
   illuminance``: its interleaved best-of-15 pass, the library called from Rust; target:
   Python ≤ 1.5× Rust). The values of the two arrays differ (seeded numpy vs ChaCha8); the
   integrators do the same work whatever the values.
2. Per-call overhead: the time of one call on a 1×1 array (all the argument conversion, GIL
   release, panic guard and error mapping around a computation of one pixel; target ≤ 20 µs).
3. Two E_v calls in two Python threads against one call (rayon already runs one call on
   every core, so ≈ 2 is the expectation on a fully used machine; see python/tests/test_threads.py
   for the GIL test).
4. ``luxcheck.check()`` of the default dataset against ``luxcheck run`` (the binary
   target/release/luxcheck) with the same parameters, alternated, best of --check-repeat
   (target: Python ≤ 1.2× the CLI).

Timings are the best of N (other processes share the machine; the best run is the least
disturbed). Prints a Markdown table and writes the figures as JSON (--json).

Usage: python scripts/bench_python.py [--repeat 7] [--colour-hdri-repeat 3] [--check-repeat 3]
       [--json FILE] [--no-cargo]   (skip the Rust bench; ratio 1b is then not measured)
       [--luxcheck BIN]   (default $LUXCHECK_BIN or target/release/luxcheck)
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import resource
import subprocess
import tempfile
import threading
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")

import luxcheck  # noqa: E402
from colour_hdri.calibration.absolute_luminance import upper_hemisphere_illuminance_Lagarde2016  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
HEIGHT, WIDTH = 4096, 8192


def best_of(n: int, f) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def rust_bench_seconds() -> dict[str, float]:
    """Builds benches/illuminance.rs through the test profile (`cargo test --release --bench
    illuminance --no-run`: the dependencies `cargo test --release` compiled are reused) and
    runs it with a filter that matches no criterion benchmark, so only its interleaved
    best-of-15 pass runs; returns its times (s)."""
    env = dict(os.environ)
    env.setdefault("CARGO_TARGET_DIR", str(REPO / "target"))
    build = subprocess.run(
        ["cargo", "test", "--release", "--locked", "--bench", "illuminance", "--no-run", "--message-format=json"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    executables = [
        m["executable"]
        for m in map(json.loads, build.stdout.splitlines())
        if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "illuminance"
    ]
    if not executables:
        raise RuntimeError(f"cargo built no illuminance bench:\n{build.stderr}")
    out = subprocess.run(
        [executables[-1], "--bench", "no-criterion-benchmark-has-this-name"], cwd=REPO, capture_output=True, text=True, check=True
    )
    times = {}
    for name in ("lagarde2016", "exact"):
        m = re.search(rf"^\s*{name}\s+([0-9.]+) ms", out.stdout, re.M)
        if not m:
            raise RuntimeError(f"the bench printed no `{name}` line:\n{out.stdout}\n{out.stderr}")
        times[name] = float(m.group(1)) * 1e-3
    return times


def check_and_cli_seconds(repeat: int, binary: Path) -> dict[str, float]:
    """Best-of-`repeat` wall times of luxcheck.check() and of `luxcheck run` on the default
    dataset with the same parameters (default bootstrap and explanation, no per-frame plots),
    alternated so both see the same load; also each one's least CPU time (user + system, all
    threads), which the queue of a shared machine disturbs less than wall time."""
    dataset = REPO / "datasets" / "default"
    wall = {"py": [], "cli": []}
    cpu = {"py": [], "cli": []}

    def usage(who):
        r = resource.getrusage(who)
        return r.ru_utime + r.ru_stime

    with tempfile.TemporaryDirectory(prefix="bench-python-") as tmp:
        for k in range(repeat):
            c0, t0 = usage(resource.RUSAGE_CHILDREN), time.perf_counter()
            subprocess.run([str(binary), "--quiet", "run", str(dataset), "--no-plots", "-o", f"{tmp}/cli{k}"], capture_output=True)
            wall["cli"].append(time.perf_counter() - t0)
            cpu["cli"].append(usage(resource.RUSAGE_CHILDREN) - c0)
            c0, t0 = usage(resource.RUSAGE_SELF), time.perf_counter()
            luxcheck.check(dataset)
            wall["py"].append(time.perf_counter() - t0)
            cpu["py"].append(usage(resource.RUSAGE_SELF) - c0)
    return {
        "check_default_dataset_s": min(wall["py"]),
        "cli_run_default_dataset_s": min(wall["cli"]),
        "check_over_cli": min(wall["py"]) / min(wall["cli"]),
        "check_cpu_s": min(cpu["py"]),
        "cli_run_cpu_s": min(cpu["cli"]),
        "check_over_cli_cpu": min(cpu["py"]) / min(cpu["cli"]),
    }


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--colour-hdri-repeat", type=int, default=3)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--no-cargo", action="store_true")
    parser.add_argument("--check-repeat", type=int, default=3)
    parser.add_argument("--luxcheck", type=Path, default=Path(os.environ.get("LUXCHECK_BIN", REPO / "target" / "release" / "luxcheck")))
    args = parser.parse_args()

    figures: dict[str, object] = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{platform.node()}: {cpu_name()}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "luxcheck": luxcheck.__version__,
        "numpy": np.__version__,
        "load_average_start": " ".join(f"{x:.2f}" for x in os.getloadavg()),
    }

    rust = None if args.no_cargo else rust_bench_seconds()

    rng = np.random.default_rng(2016)
    rgb = np.exp(rng.uniform(-3.0, 3.0, size=(HEIGHT, WIDTH, 3)).astype(np.float32))
    ours = luxcheck.upper_hemisphere_illuminance(rgb, "lagarde2016")
    theirs = float(upper_hemisphere_illuminance_Lagarde2016(rgb))
    assert abs(ours / theirs - 1) < 1e-9, (ours, theirs)

    t_py = {m: best_of(args.repeat, lambda m=m: luxcheck.upper_hemisphere_illuminance(rgb, m)) for m in ("lagarde2016", "exact")}
    t_hdri = best_of(args.colour_hdri_repeat, lambda: upper_hemisphere_illuminance_Lagarde2016(rgb))

    def two_threads():
        threads = [threading.Thread(target=luxcheck.upper_hemisphere_illuminance, args=(rgb, "lagarde2016")) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    t_two = best_of(args.repeat, two_threads)
    del rgb

    one = np.ones((1, 1, 3), dtype=np.float32)
    calls = 20000
    per_call = best_of(5, lambda: [luxcheck.upper_hemisphere_illuminance(one, "lagarde2016") for _ in range(calls)]) / calls
    scalar = best_of(5, lambda: [luxcheck.exposure_value_100(8.0, 0.004, 400.0) for _ in range(calls)]) / calls

    figures.update(check_and_cli_seconds(args.check_repeat, args.luxcheck))
    figures["load_average_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())

    figures.update(
        {
            "luxcheck_python_lagarde2016_s": t_py["lagarde2016"],
            "luxcheck_python_exact_s": t_py["exact"],
            "colour_hdri_lagarde2016_s": t_hdri,
            "speedup_vs_colour_hdri": t_hdri / t_py["lagarde2016"],
            "two_threads_s": t_two,
            "two_threads_over_one_call": t_two / t_py["lagarde2016"],
            "per_call_1x1_us": per_call * 1e6,
            "per_call_scalar_us": scalar * 1e6,
        }
    )
    if rust:
        figures.update(
            {
                "rust_bench_lagarde2016_s": rust["lagarde2016"],
                "rust_bench_exact_s": rust["exact"],
                "python_over_rust_lagarde2016": t_py["lagarde2016"] / rust["lagarde2016"],
                "python_over_rust_exact": t_py["exact"] / rust["exact"],
            }
        )

    print(f"luxcheck {figures['luxcheck']} Python bench, {figures['date']}, {figures['machine']}")
    print(f"load average (1, 5, 15 min) at start {figures['load_average_start']}, at end {figures['load_average_end']}")
    print()
    print("| measurement | value | target |")
    print("|---|---|---|")
    print(f"| E_v 8192×4096 f32, luxcheck from Python (lagarde2016 / exact) | {t_py['lagarde2016'] * 1e3:.1f} ms / {t_py['exact'] * 1e3:.1f} ms | |")
    print(f"| E_v 8192×4096 f32, colour-hdri upper_hemisphere_illuminance_Lagarde2016 | {t_hdri * 1e3:.0f} ms | |")
    print(f"| **colour-hdri / luxcheck-from-Python** | **{figures['speedup_vs_colour_hdri']:.1f}×** | ≥ 30× |")
    if rust:
        print(f"| E_v 8192×4096 f32, Rust bench (lagarde2016 / exact) | {rust['lagarde2016'] * 1e3:.1f} ms / {rust['exact'] * 1e3:.1f} ms | |")
        print(
            f"| **Python / Rust** (lagarde2016 / exact) | **{figures['python_over_rust_lagarde2016']:.2f}× / "
            f"{figures['python_over_rust_exact']:.2f}×** | ≤ 1.5× |"
        )
    print(f"| **per-call time, 1×1 array** | **{per_call * 1e6:.2f} µs** | ≤ 20 µs |")
    print(f"| per-call time, scalar exposure_value_100 | {scalar * 1e6:.3f} µs | |")
    print(f"| two E_v calls in two threads / one call | {figures['two_threads_over_one_call']:.2f}× | (≈ 2: one call already uses every core) |")
    print(
        f"| check() / `luxcheck run`, default dataset (no plots), wall | {figures['check_default_dataset_s']:.2f} s / "
        f"{figures['cli_run_default_dataset_s']:.2f} s = **{figures['check_over_cli']:.2f}×** | ≤ 1.2× |"
    )
    print(
        f"| check() / `luxcheck run`, CPU (user + system) | {figures['check_cpu_s']:.2f} s / "
        f"{figures['cli_run_cpu_s']:.2f} s = {figures['check_over_cli_cpu']:.2f}× | |"
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
