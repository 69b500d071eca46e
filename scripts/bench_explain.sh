#!/usr/bin/env bash
# Cost of the explanation stage (model selection + uncertainty budget) on the default dataset:
# runs `luxcheck run` N times with and without `--no-explain`, interleaved in the same session,
# and prints the median CPU (user + sys) and wall times and their ratio.
#
#   bash scripts/bench_explain.sh [path/to/luxcheck] [N]
set -euo pipefail
cd "$(dirname "$0")/.."
LUX="${1:-target/release/luxcheck}"
N="${2:-5}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
for i in $(seq 1 "$N"); do
  for mode in explain noexplain; do
    extra=()
    [ "$mode" = noexplain ] && extra=(--no-explain)
    /usr/bin/time -f "$mode %e %U %S" -a -o "$TMP/times" "$LUX" run -q -o "$TMP/out" --bootstrap 200 "${extra[@]}" >/dev/null || true
  done
done
python3 - "$TMP/times" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1]) if l.split() and l.split()[0] in ("explain", "noexplain")]
t = {m: [(float(w), float(u) + float(s)) for k, w, u, s in rows if k == m] for m in ("explain", "noexplain")}
for i, name in ((1, "cpu"), (0, "wall")):
    a, b = (statistics.median(x[i] for x in t[m]) for m in ("explain", "noexplain"))
    print(f"{name:4}  with explain {a:6.2f} s   --no-explain {b:6.2f} s   ratio {a / b:.3f}")
PY
