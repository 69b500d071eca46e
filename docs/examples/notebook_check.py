#!/usr/bin/env python3
"""What a notebook user does with luxcheck from Python (CI runs this file, scripts/test.sh).

1. Load an HDRI of the default dataset as a numpy array.
2. Compare luxcheck's upper-hemisphere illuminance with colour-hdri's on that array, then
   calibrate it to a lux reading and check the result.
3. Expose it with a camera's settings (ISO 12232) and compare with colour-hdri's exposure.
4. Check the default dataset (``luxcheck run`` on the library), look at the rows in pandas and
   plot each capture's clipped-luminance ratio with its 95 % interval.

Run after `pip install ./python` (and `pip install colour-hdri matplotlib pandas`), from
anywhere:

    python docs/examples/notebook_check.py [--out DIR]

Exits non-zero when a value disagrees with colour-hdri beyond the stated tolerance.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore", module="colour")

import colour_hdri  # noqa: E402
# Not re-exported at colour-hdri's top level (0.2.6): its module's name.
from colour_hdri.calibration.absolute_luminance import upper_hemisphere_illuminance_Lagarde2016  # noqa: E402

import luxcheck  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=REPO / "target" / "notebook_check")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. An HDRI as an array: float32, (height, width, 3).
    hdri = REPO / "datasets" / "default" / "polyhaven-venice-sunset" / "scene.exr"
    rgb = luxcheck.read_hdri(hdri)
    print(f"{hdri.relative_to(REPO)}: {rgb.shape[1]}×{rgb.shape[0]}, {rgb.dtype}")

    # 2. E_v: luxcheck's methods beside colour-hdri's (1e-9 relative: the same quadrature).
    ours = luxcheck.upper_hemisphere_illuminance(rgb, method="lagarde2016")
    theirs = float(upper_hemisphere_illuminance_Lagarde2016(rgb))
    exact = luxcheck.upper_hemisphere_illuminance(rgb, method="exact")
    print(f"E_v lagarde2016: luxcheck {ours:.12g}, colour-hdri {theirs:.12g} (rel. diff {abs(ours / theirs - 1):.1e})")
    print(f"E_v exact:       {exact:.12g} (lagarde2016 is {100 * (ours / exact - 1):+.3f} %: its ~1/h bias)")
    failures = []
    if abs(ours / theirs - 1) > 1e-9:
        failures.append("E_v differs from colour-hdri's")

    calibrated = luxcheck.absolute_luminance_calibration(rgb, 12000.0, method="exact")
    after = luxcheck.upper_hemisphere_illuminance(calibrated, method="exact")
    print(f"calibrated to 12000 lx: E_v = {after:.6f} lx, peak luminance {calibrated.max():.4g} cd/m²")
    if abs(after / 12000.0 - 1) > 1e-6:  # float32 storage of the calibrated pixels: ≤ 2⁻²⁴ each
        failures.append("the calibrated image does not have the measured illuminance")

    # 3. ISO 12232 exposure of the calibrated sky at f/8, 1/250 s, ISO 100.
    A, t, S = 8.0, 1 / 250, 100.0
    L = float(np.median(calibrated @ np.array(luxcheck.luminance_weights("sRGB"))))
    h_sbs = luxcheck.saturation_based_speed_focal_plane_exposure(L, A, t, S)
    reference = float(colour_hdri.saturation_based_speed_focal_plane_exposure(L, A, t, S))
    print(f"median luminance {L:.6g} cd/m² → H_SBS {h_sbs:.6g} (colour-hdri {reference:.6g}); "
          f"EV100 {luxcheck.exposure_value_100(A, t, S):.4f}, clips at {luxcheck.saturation_luminance(A, t, S):.6g} cd/m²")
    if abs(h_sbs / reference - 1) > 1e-9:
        failures.append("H_SBS differs from colour-hdri's")

    # 4. The default dataset, checked: one row per capture × frame × method.
    results = luxcheck.check(REPO / "datasets" / "default", bootstrap=200)
    df = results.to_pandas()
    exact = df[df["method"] == "exact"]
    print(f"checked {df['capture_id'].nunique()} captures, {len(df)} rows: {results.status}")
    print(exact[["capture_id", "frame", "clipped_ratio", "tier", "verdict"]].to_string(index=False))
    if results.summary["counts"]["rows"] != len(df) or df["clipped_ratio"].isna().any():
        failures.append("the checked rows are not all there")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{c} #{f}" for c, f in zip(exact["capture_id"], exact["frame"])]
    ratio = exact["clipped_ratio"].to_numpy()
    err = np.array([ratio - exact["ci_low"].to_numpy(), exact["ci_high"].to_numpy() - ratio])
    fig, ax = plt.subplots(figsize=(7, 0.3 * len(labels) + 1))
    ax.errorbar(ratio, range(len(labels)), xerr=err, fmt="o", capsize=3)
    for bound in (0.9, 1.1):
        ax.axvline(bound, color="grey", linestyle=":", linewidth=1)  # tier B: within 10 %
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("clipped-luminance ratio, predicted / raw (95 % CI)")
    fig.tight_layout()
    chart = args.out / "ratios.png"
    fig.savefig(chart, dpi=100)
    print(f"wrote {chart}")
    results.write_report(args.out / "report")
    print(f"wrote {args.out / 'report' / 'report.html'}")

    if failures:
        print("FAILED: " + "; ".join(failures))
        return 1
    print("all values agree with colour-hdri")
    return 0


if __name__ == "__main__":
    sys.exit(main())
