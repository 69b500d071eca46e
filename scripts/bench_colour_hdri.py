#!/usr/bin/env python3
"""Times colour-hdri 0.2.6's `upper_hemisphere_illuminance_Lagarde2016` on an 8192x4096 RGB
float32 panorama of seeded random data: the same size as `benches/illuminance.rs`.

Prints the best and median of --repeat runs. When the criterion results of
`cargo bench --bench illuminance` exist (target/criterion/...), also prints
colour-hdri / luxcheck for each luxcheck method.

Usage: python scripts/bench_colour_hdri.py [--repeat 3] [--height 4096]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")

from colour_hdri.calibration.absolute_luminance import (  # noqa: E402
    upper_hemisphere_illuminance_Lagarde2016,
)

REPO = Path(__file__).resolve().parent.parent
GROUP = "illuminance_8192x4096"


def criterion_mean_seconds(name: str) -> float | None:
    path = REPO / "target" / "criterion" / GROUP / name / "new" / "estimates.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text())["mean"]["point_estimate"] * 1e-9


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--height", type=int, default=4096, help="panorama height (width = 2 x height)")
    args = parser.parse_args()
    h, w = args.height, 2 * args.height

    rng = np.random.default_rng(2016)
    rgb = np.exp(rng.uniform(-3.0, 3.0, size=(h, w, 3)).astype(np.float32))
    print(f"colour-hdri upper_hemisphere_illuminance_Lagarde2016 on {w}x{h} RGB float32 "
          f"({rgb.nbytes / 1e6:.0f} MB), {args.repeat} runs")
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        e = upper_hemisphere_illuminance_Lagarde2016(rgb)
        times.append(time.perf_counter() - start)
    best, median = min(times), statistics.median(times)
    print(f"  E_v = {float(e):.12g}; best {best:.3f} s, median {median:.3f} s")

    if h == 4096:
        for name in ("lagarde2016", "exact", "baseline_sum_all_rows"):
            t = criterion_mean_seconds(name)
            if t is None:
                print(f"  (no criterion result for {name}: run `cargo bench --bench illuminance` first)")
                continue
            print(f"  luxcheck {name:<22} {t * 1e3:8.2f} ms   colour-hdri / luxcheck = {median / t:7.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
