#!/usr/bin/env python3
"""Soak benchmark of `luxcheck run` (issue #13): N small synthetic captures in one run.

Samples the run's resident set size (VmRSS, /proc/PID/status), its open file descriptors
(/proc/PID/fd) and the captures finished (records in journal.jsonl) every --interval seconds,
and reports them against the captures done: peak RSS must stay flat (bounded by the thread
count, not the capture count), fds bounded, and time linear (the rate in the last quarter of
the run over the rate in the second quarter ≈ 1; the first is left out as warm-up).

    python3 scripts/soak.py --luxcheck target/release/luxcheck [--captures 1000] [--out DIR]

A benchmark, not a test: it prints numbers (with the load average) and writes soak.csv.
Only the standard library is used.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from luxcheck_common import default_luxcheck, run_luxcheck


def sample(pid, journal):
    try:
        with open(f"/proc/{pid}/status") as f:
            status = dict(line.split(":", 1) for line in f if ":" in line)
        rss = int(status["VmRSS"].split()[0]) / 1024.0
        hwm = int(status["VmHWM"].split()[0]) / 1024.0
        fds = len(os.listdir(f"/proc/{pid}/fd"))
        threads = int(status["Threads"])
    except (FileNotFoundError, ProcessLookupError, KeyError):
        return None
    try:
        with open(journal, "rb") as f:
            done = sum(1 for line in f if line.startswith(b'{"record":"capture"'))
    except FileNotFoundError:
        done = 0
    return rss, hwm, fds, threads, done


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luxcheck", default=default_luxcheck())
    ap.add_argument("--captures", type=int, default=1000)
    ap.add_argument("--interval", type=float, default=0.1)
    ap.add_argument("--height", type=int, default=64, help="HDRI height of the synthetic capture, px")
    ap.add_argument("--frame-size", default="96,64", help="raw frame size W,H of the synthetic capture, px")
    ap.add_argument("--out", help="keep the inputs and the run here (default: a temporary folder)")
    ap.add_argument("run_args", nargs="*", default=["--no-plots", "--no-explain", "--bootstrap", "20"],
                    help="extra `luxcheck run` arguments (default: --no-plots --no-explain --bootstrap 20)")
    a = ap.parse_args()
    bin_ = os.path.abspath(a.luxcheck)
    base = a.out or tempfile.mkdtemp(prefix="luxcheck-soak.")
    inputs, run = os.path.join(base, "captures"), os.path.join(base, "run")
    shutil.rmtree(inputs, ignore_errors=True)
    shutil.rmtree(run, ignore_errors=True)
    first = os.path.join(inputs, "s0000")
    run_luxcheck(bin_, ["synth", "-q", "-o", first, "--scene", "gradient", "--height", a.height,
                        "--frame-size", a.frame_size, "--view", "0,30,0", "--id", "s0000"])
    manifest = open(os.path.join(first, "capture.toml")).read()
    for i in range(1, a.captures):
        d = os.path.join(inputs, f"s{i:04d}")
        shutil.copytree(first, d)
        with open(os.path.join(d, "capture.toml"), "w") as f:
            f.write(manifest.replace('id = "s0000"', f'id = "s{i:04d}"'))

    load0 = open("/proc/loadavg").read().split()[:3]
    t0 = time.monotonic()
    p = subprocess.Popen([bin_, "run", "-q", inputs, "-o", run, *a.run_args], stdout=subprocess.DEVNULL)
    samples = []
    while p.poll() is None:
        s = sample(p.pid, os.path.join(run, "journal.jsonl"))
        if s:
            samples.append((time.monotonic() - t0, *s))
        time.sleep(a.interval)
    wall = time.monotonic() - t0
    load1 = open("/proc/loadavg").read().split()[:3]
    if p.returncode not in (0, 1):
        sys.exit(f"luxcheck run exited {p.returncode}")
    with open(os.path.join(base, "soak.csv"), "w") as f:
        f.write("seconds,rss_mib,peak_rss_mib,open_fds,threads,captures_done\n")
        for s in samples:
            f.write("%.2f,%.1f,%.1f,%d,%d,%d\n" % s)

    def at(frac):
        """The last sample with at least frac of the captures done."""
        want = frac * a.captures
        hits = [s for s in samples if s[5] >= want]
        return hits[0] if hits else samples[-1]

    def time_at(n):
        hits = [s[0] for s in samples if s[5] >= n]
        return hits[0] if hits else wall

    print(f"soak: {a.captures} captures in {wall:.1f} s ({a.captures / wall:.1f} captures/s), "
          f"load average {' '.join(load0)} at start, {' '.join(load1)} at end; {len(samples)} samples")
    print(f"{'done':>6} {'t (s)':>7} {'RSS MiB':>8} {'peak MiB':>9} {'fds':>4} {'threads':>7}")
    for frac in (0.1, 0.25, 0.5, 0.75, 0.9, 1.0):
        s = at(frac)
        print(f"{s[5]:>6} {s[0]:>7.1f} {s[1]:>8.1f} {s[2]:>9.1f} {s[3]:>4} {s[4]:>7}")
    run_end = time_at(a.captures)
    print(f"capture phase {run_end:.1f} s; report phase (journal read back, results.csv, summary.json, "
          f"report.html) {wall - run_end:.1f} s; peak RSS {samples[-1][2]:.1f} MiB at the end")
    q = a.captures // 4
    r2 = q / max(time_at(2 * q) - time_at(q), 1e-9)
    r4 = q / max(time_at(4 * q) - time_at(3 * q), 1e-9)
    summary = {
        "captures": a.captures,
        "wall_s": wall,
        "peak_rss_mib_at_25pct_captures": at(0.25)[2],
        "peak_rss_mib_when_all_captures_done": at(1.0)[2],
        "peak_rss_mib_at_end_incl_report": samples[-1][2],
        "capture_phase_s": run_end,
        "max_open_fds": max(s[3] for s in samples),
        "rate_q2_per_s": r2,
        "rate_q4_per_s": r4,
        "rate_ratio_q4_over_q2": r4 / r2,
        "load_start": load0,
        "load_end": load1,
    }
    print(json.dumps(summary))
    print(f"samples: {os.path.join(base, 'soak.csv')}")


if __name__ == "__main__":
    main()
