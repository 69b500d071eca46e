#!/usr/bin/env bash
# Mutation testing of the maths modules on a seeded random sample (issue 23 item 6).
#
# cargo-mutants (https://mutants.rs) makes one small change at a time to the code (an operator
# flipped, a return value replaced, a condition negated), runs the tests, and counts the mutant
# "caught" when a test fails. src/photometry, src/geometry, src/compare and
# src/explain/budget.rs hold 2110 mutants (cargo-mutants 27.1), one to two minutes each on 2 cores, so this
# script tests a seeded random sample of PER_MODULE of each module, each against the test
# binaries that exercise that module (below), and writes the outcome of every sampled mutant
# and the kill rate per module with its 95 % Wilson interval.
#
# Not part of CI (an hour or more). Usage:
#   scripts/mutants.sh [--seed N] [--per-module K] [--modules a,b] [--work DIR] [--out FILE.json]
# Defaults: seed 23, 15 per module (60 in all), work folder target/mutants, summary
# target/mutants/summary.json; --modules runs only the named ones (photometry, geometry,
# compare, budget), keeping the others' outcomes in the work folder; MUTANTS_SUMMARY_ONLY=1
# re-summarises the outcomes already there. Needs `cargo install cargo-mutants` (27.x), python3.
# The run is made on a clone of the committed tree (the working tree is never mutated), built
# with the test profile (opt-level 1, dependencies at 2); ../shared/data is found through
# LUXCHECK_SHARED.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"

SEED=23
PER_MODULE=15
WORK="$ROOT/target/mutants"
OUT=""
ONLY=""
while [ $# -gt 0 ]; do
  case "$1" in
    --seed) SEED="$2"; shift 2 ;;
    --per-module) PER_MODULE="$2"; shift 2 ;;
    --work) WORK="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --modules) ONLY="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "mutants.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
OUT="${OUT:-$WORK/summary.json}"

if ! cargo mutants --version > /dev/null 2>&1; then
  echo "mutants.sh: cargo-mutants is not installed: cargo install cargo-mutants --locked" >&2
  exit 2
fi
export LUXCHECK_SHARED="${LUXCHECK_SHARED:-$(cd "$ROOT/.." && pwd)/shared}"
[ -d "$LUXCHECK_SHARED/data" ] || echo "mutants.sh: warning: $LUXCHECK_SHARED/data is missing; tests that need it skip" >&2

# Module name, the files cargo-mutants may mutate, and the test binaries that exercise them
# (besides the library's unit tests).
MODULES=(
  "photometry|src/photometry/**/*.rs|--test oracle --test hemisphere_analytic --test illuminance_stream"
  "geometry|src/geometry/**/*.rs|--test geometry --test render_frame --test lens_render"
  "compare|src/compare/**/*.rs|--test flag_evidence --test saturation_verdict --test identifiability"
  "budget|src/explain/budget.rs|--test explain --test explain_coverage"
)

if [ -n "$ONLY" ]; then
  kept=()
  for spec in "${MODULES[@]}"; do
    case ",$ONLY," in *",${spec%%|*},"*) kept+=("$spec") ;; esac
  done
  [ ${#kept[@]} -gt 0 ] || { echo "mutants.sh: --modules $ONLY names none of photometry, geometry, compare, budget" >&2; exit 2; }
  MODULES=("${kept[@]}")
fi

mkdir -p "$WORK"
TREE="$WORK/tree"
if [ "${MUTANTS_SUMMARY_ONLY:-0}" = 1 ]; then MODULES=(); fi
if [ ${#MODULES[@]} -gt 0 ]; then
  rm -rf "$TREE"
  git clone --quiet "$ROOT" "$TREE"
  echo "== tree: $(git -C "$TREE" log --oneline -1)"
fi
export CARGO_TARGET_DIR="$WORK/target"
if [ ${#MODULES[@]} -gt 0 ]; then
  # Build the dependencies and every test binary once, so no mutant's build (or timeout)
  # includes them.
  all_tests="$(for spec in "${MODULES[@]}"; do IFS='|' read -r _ _ t <<< "$spec"; echo "$t"; done | tr '\n' ' ')"
  echo "== warm-up build: cargo test --no-run --lib $all_tests"
  # shellcheck disable=SC2086
  (cd "$TREE" && cargo test --no-run --lib $all_tests)
fi

for spec in "${MODULES[@]}"; do
  IFS='|' read -r name files tests <<< "$spec"
  echo "== $name: listing the mutants of $files"
  (cd "$TREE" && cargo mutants --list --json --file "$files") > "$WORK/$name.list.json"
  regex="$(python3 - "$WORK/$name.list.json" "$SEED" "$PER_MODULE" "$name" <<'EOF'
import json, random, re, sys
listing, seed, k, name = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
names = sorted(m["name"] for m in json.load(open(listing)))
sample = random.Random(f"{seed}:{name}").sample(names, min(k, len(names)))
json.dump({"module": name, "mutants": len(names), "sample": sample}, open(listing.replace(".list.json", ".sample.json"), "w"), indent=1)
print("^(" + "|".join(re.escape(n) for n in sample) + ")$")
EOF
)"
  echo "== $name: $(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(len(d["sample"]), "of", d["mutants"])' "$WORK/$name.sample.json") mutants sampled (seed $SEED); tests: --lib $tests"
  rm -rf "$WORK/$name.out"
  # --in-place: the clone is the scratch tree, and its target/ stays warm between mutants.
  # Exit 2 means some mutant survived, 3 a timeout: both are results, not failures.
  set +e
  # shellcheck disable=SC2086
  (cd "$TREE" && cargo mutants --in-place --no-shuffle --baseline skip \
      --timeout 600 --build-timeout 900 --output "$WORK/$name.out" \
      --file "$files" --re "$regex" -- --lib $tests)
  rc=$?
  set -e
  case $rc in 0|2|3) ;; *) echo "mutants.sh: cargo mutants failed on $name (exit $rc)" >&2; exit $rc ;; esac
done

python3 - "$WORK" "$OUT" "$SEED" <<'EOF'
import json, math, sys
from pathlib import Path
work, out, seed = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])

def wilson(k, n, z=1.959963984540054):
    """95 % Wilson score interval of a proportion k/n (Wilson 1927)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)

modules, totals = [], {"caught": 0, "missed": 0, "timeout": 0, "unviable": 0}
for sample_file in sorted(work.glob("*.sample.json")):
    sample = json.load(open(sample_file))
    name = sample["module"]
    outcome_file = work / f"{name}.out" / "mutants.out" / "outcomes.json"
    if not outcome_file.is_file():
        print(f"{name}: not run (no {outcome_file})")
        continue
    outcomes = json.load(open(outcome_file))
    rows = []
    for o in outcomes["outcomes"]:
        scenario = o.get("scenario")
        if not isinstance(scenario, dict) or "Mutant" not in scenario:
            continue
        m = scenario["Mutant"]
        summary = o["summary"]
        kind = {"CaughtMutant": "caught", "MissedMutant": "missed", "Timeout": "timeout", "Unviable": "unviable"}.get(summary, summary)
        phases = o.get("phase_results", [])
        seconds = sum(p.get("duration", 0) for p in phases)
        rows.append({"mutant": m.get("name") or f'{m["file"]}:{m["span"]["start"]["line"]}: {m.get("replacement", "")}', "outcome": kind, "seconds": seconds})
    counts = {k: sum(r["outcome"] == k for r in rows) for k in totals}
    for k in totals:
        totals[k] += counts[k]
    viable = counts["caught"] + counts["missed"] + counts["timeout"]
    killed = counts["caught"] + counts["timeout"]
    lo, hi = wilson(killed, viable)
    modules.append({"module": name, "mutants": sample["mutants"], "sampled": len(sample["sample"]), **counts,
                    "kill_rate": killed / viable if viable else None, "kill_rate_95": [lo, hi],
                    "seconds_per_mutant": sum(r["seconds"] for r in rows) / max(len(rows), 1), "outcomes": rows})
viable = totals["caught"] + totals["missed"] + totals["timeout"]
killed = totals["caught"] + totals["timeout"]
summary = {"seed": seed, "modules": modules, "totals": totals,
           "kill_rate": killed / viable if viable else None, "kill_rate_95": list(wilson(killed, viable))}
out.parent.mkdir(parents=True, exist_ok=True)
out.write_text(json.dumps(summary, indent=1) + "\n")
print(f"{'module':<12}{'mutants':>8}{'sampled':>8}{'caught':>7}{'missed':>7}{'timeout':>8}{'unviable':>9}  kill rate (95 %)      s/mutant")
for m in modules:
    rate = "—" if m["kill_rate"] is None else f'{m["kill_rate"]:.2f} ({m["kill_rate_95"][0]:.2f}–{m["kill_rate_95"][1]:.2f})'
    print(f'{m["module"]:<12}{m["mutants"]:>8}{m["sampled"]:>8}{m["caught"]:>7}{m["missed"]:>7}{m["timeout"]:>8}{m["unviable"]:>9}  {rate:<20}{m["seconds_per_mutant"]:>8.0f}')
if summary["kill_rate"] is not None:
    print(f'all: {killed} of {viable} viable mutants killed, {summary["kill_rate"]:.2f} (95 % {summary["kill_rate_95"][0]:.2f}–{summary["kill_rate_95"][1]:.2f})')
for m in modules:
    for r in m["outcomes"]:
        if r["outcome"] == "missed":
            print(f'missed: {r["mutant"]}')
print(f"summary: {out}")
EOF
