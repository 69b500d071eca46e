"""The GIL is released while the library computes, so Python threads run in parallel.

luxcheck's integrators are themselves parallel (rayon over rows, both cores of this machine),
so two concurrent luxcheck calls on 2 cores take about as long as two calls in a row whether
or not the GIL is released: both cores are busy either way. What the GIL decides is whether
*other Python code* runs during a call. The test therefore runs, in a fresh interpreter with
RAYON_NUM_THREADS=1 (the library on one core), a luxcheck call of ≥ 0.3 s in one thread and a
pure-Python loop of the same length in another:

* GIL released: they overlap, wall ≈ max(call, loop);
* GIL held: the loop waits for the call, wall ≈ call + loop ≈ 2 × max.

Assertion: wall < 1.6 × max(call, loop), each time the best of 3 (other processes share the
machine; the best run is the least disturbed one). scripts/bench_python.py also measures two
luxcheck calls in two threads with the default thread pool.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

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

    def spin(n):
        x = 0
        for k in range(n):
            x += k * k
        return x

    n = 200_000
    while best(lambda: spin(n), 1) < t_call:
        n *= 2
    loop = lambda: spin(n)
    t_loop = best(loop)

    def both():
        threads = [threading.Thread(target=call), threading.Thread(target=loop)]
        for t in threads: t.start()
        for t in threads: t.join()

    t_both = best(both)
    print(json.dumps(dict(height=h, call=t_call, loop=t_loop, both=t_both)))
    """
)


def test_python_code_runs_while_a_luxcheck_call_computes():
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True)
    t = json.loads(out.stdout)
    assert t["call"] >= 0.3 or t["height"] >= 8192, t
    longer = max(t["call"], t["loop"])
    assert t["both"] < 1.6 * longer, f"call and Python loop did not overlap: {t}"
