#!/usr/bin/env bash
# Regenerates the bundled default dataset in datasets/default/ with `luxcheck synth`.
# Every capture is seeded, so the output is bit-reproducible; the truth of each capture
# (exact illuminance, injected faults, expected ratio) is in its truth.json.
#
#   bash scripts/make_default_dataset.sh [path/to/luxcheck]
#
# The two real HDRIs are CC0 Poly Haven panoramas (see datasets/README.md); they are read
# from ../shared/data/hdri/polyhaven-1k when regenerating.
set -euo pipefail
cd "$(dirname "$0")/.."
LUX="${1:-target/release/luxcheck}"
SHARED="${LUXCHECK_SHARED:-../shared}"
OUT=datasets/default
rm -rf "$OUT"
mkdir -p "$OUT"
# Small frames keep the dataset a few MB: 360×240 px of a 36×24 mm sensor behind a 24 mm lens.
FRAMES=(--frame-size 360,240 --sensor-mm 36,24 --focal-length-mm 24 --view 0,25,0 --view 140,40,0)
common=(--height 512 --quiet)

# 1. Clean: CIE standard overcast sky, nothing injected. Expected: ratio 1, tier A.
"$LUX" synth "${common[@]}" --scene cie-overcast --id clean-overcast --meter-class B --seed 11 "${FRAMES[@]}" -o "$OUT/clean-overcast"
# 2. Global bias: the raw frames are 1/1.14 of what the camera model predicts. Expected 1.14.
"$LUX" synth "${common[@]}" --scene gradient --id bias-1.14 --bias 0.8771929824561403 --seed 12 "${FRAMES[@]}" -o "$OUT/bias-1.14"
# 3. A small sun the HDRI clipped at 4e7 cd/m² (true 2e8): calibration to the true lux scales
#    the sky up to replace the lost sun energy. Expected: clipped_hdri + sun_unresolved, fail.
"$LUX" synth "${common[@]}" --scene sun --id sun-clipped --luminance 3000 --sun-luminance 2e8 --sun-radius-deg 0.5 --sun-zenith-deg 40 --hdri-clip 4e7 --seed 13 "${FRAMES[@]}" -o "$OUT/sun-clipped"
# 4. ND filter of 3 stops whose transmission rises by 15 % towards the corners. Expected: nd_flat_field.
"$LUX" synth "${common[@]}" --scene gradient --id nd-flat-field --nd-stops 3 --nd-flat-field 0.15 --seed 14 "${FRAMES[@]}" -o "$OUT/nd-flat-field"
# 5. Real HDRI (CC0), clean simulated frames. Expected: tier A.
"$LUX" synth --quiet --hdri "$SHARED/data/hdri/polyhaven-1k/royal_esplanade_1k.hdr" --lux 20000 --id polyhaven-royal-esplanade --seed 15 "${FRAMES[@]}" -o "$OUT/polyhaven-royal-esplanade"
# 6. Real HDRI (CC0), meter reading 8 % high, class B meter. Expected: ratio 1.08, meter_precision.
"$LUX" synth --quiet --hdri "$SHARED/data/hdri/polyhaven-1k/venice_sunset_1k.hdr" --lux 5000 --meter-error 0.08 --meter-class B --id polyhaven-venice-sunset --seed 16 "${FRAMES[@]}" -o "$OUT/polyhaven-venice-sunset"
# 7. Natural vignetting: the frames fall off as cos⁴θ per pixel (θ off the optical axis), which the
#    constant-q ISO model does not include. Expected: the explanatory model M0+cos4, γ = 1.
"$LUX" synth "${common[@]}" --scene gradient --id vignetting-cos4 --vignetting --seed 17 "${FRAMES[@]}" -o "$OUT/vignetting-cos4"
# 8. Veiling glare: H_f = 0.012 lx·s on every pixel (0.0154 of saturation at ISO 100, +2.5 to +8 % on
#    this sky). Expected: the explanatory model M0+flare, b = H_f · S / 78.
"$LUX" synth "${common[@]}" --scene gradient --id flare --flare 0.012 --seed 18 "${FRAMES[@]}" -o "$OUT/flare"
# 9. A renderer's frames (issue 14): Mitsuba 3 renders of the Royal Esplanade HDRI (calibrated by
#    colour-hdri) with the engine exposure pixel = L / (1.2 · 2^EV100), as `render` frames.
#    Expected: ratio q(F/i)²/0.65 on the same render (truth.json), tier A, convention `q_0.65`.
"${PYTHON:-${LUXCHECK_VENV:-scripts/.venv}/bin/python}" scripts/crosscheck_mitsuba.py --luxcheck "$LUX" --dataset-out "$OUT/render-mitsuba"
# 10. The 14 % bias again, exposed so long (1/38 s on a steep gradient sky, a = b) that 52 % / 70 % of the
#    predicted and 37 % / 55 % of the raw pixels saturate: the clipped ratio reads only 1.066 / 1.045
#    (tier B), the scale over pixels unsaturated in both frames 1.14 (tier C). Expected:
#    saturation_masks_error, fail. Independent truth: scripts/crosscheck_saturated_bias.py --write.
"$LUX" synth "${common[@]}" --scene gradient --gradient-a 3000 --gradient-b 3000 --id bias-1.14-saturated --bias 0.8771929824561403 --exposure-time 1/38 --seed 19 --frame-size 360,240 --sensor-mm 36,24 --focal-length-mm 24 --view 0,0,0 --view 140,10,0 -o "$OUT/bias-1.14-saturated"
"${LUXCHECK_VENV:-scripts/.venv}/bin/python" scripts/crosscheck_saturated_bias.py --write
du -sh "$OUT"
# The expected values of every capture come from the independent route, not from luxcheck's
# code: scripts/crosscheck_harness.py (colour-hdri + rawpy + its own numpy reprojection)
# writes truth_crosscheck.json beside each manifest (and checks luxcheck's rows against it).
VENV="${LUXCHECK_VENV:-scripts/.venv}"
# A capture through a real lens (issue 25): synth's ideal frames, distorted and vignetted by the
# lens's lensfun profile in lensfun's own C library (not luxcheck), with the lens's EXIF model.
"$VENV/bin/python" scripts/crosscheck_lensfun.py --luxcheck "$LUX" --make-default-capture "$OUT/lensfun-nikon-dx-18-55"
"$VENV/bin/python" scripts/crosscheck_harness.py --luxcheck "$LUX" --write-truth --no-selftest "$OUT"
