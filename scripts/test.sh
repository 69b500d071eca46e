#!/usr/bin/env bash
# luxcheck's test command (README): installs what it needs, builds once in release,
# runs the Rust test suite, then the Python cross-checks against colour-science,
# colour-hdri and rawpy, then installs the Python package (pip install ./python) and runs
# its pytest suite and the example a notebook user would run.
#
#   bash scripts/test.sh
#
# Environment: LUXCHECK_VENV (default scripts/.venv) is the Python venv to create/use;
# LUXCHECK_SHARED (default ../shared beside the checkout) holds the reference data.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${LUXCHECK_VENV:-scripts/.venv}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating Python venv $VENV"
  python3 -m venv "$VENV"
fi
echo "== installing cross-check requirements (scripts/requirements.txt)"
"$VENV/bin/pip" install --quiet --disable-pip-version-check -r scripts/requirements.txt

# Reference data (../shared/data). Under CI=true a missing folder fails the run here, naming
# it, before anything is built; outside CI the tests that need it skip, say so on stdout and
# are counted in the last line of this script.
SHARED_DATA="${LUXCHECK_SHARED:-../shared}/data"
REQUIRED_DATA=(hdri/polyhaven-1k hdri/openexr-ilm raw/exiftool raw/exiv2 raw/rawpy
  brackets/frobisher/frobisher_001 brackets/frobisher/colour_hdri brackets/radiantlab/example)
missing=()
for d in "${REQUIRED_DATA[@]}"; do
  [ -e "$SHARED_DATA/$d" ] || missing+=("$SHARED_DATA/$d")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "${CI:-}" = "true" ]; then
    echo "FAILED: CI=true and reference data is missing:" >&2
    printf '  %s\n' "${missing[@]}" >&2
    echo "Put the shared data beside the checkout (../shared/data) or set LUXCHECK_SHARED." >&2
    exit 1
  fi
  echo "== reference data missing (tests that need it will skip):"
  printf '  %s\n' "${missing[@]}"
fi
# The lensfun database (Debian's liblensfun-data-v1, CC BY-SA 3.0) for src/lens, its tests and
# scripts/crosscheck_lensfun.py. Installed with apt-get when missing (as test_browser.sh installs
# chromium); under CI=true a database that is still missing fails the run here.
LENSFUN_DB="${LUXCHECK_LENSFUN_DB:-/usr/share/lensfun/version_1}"
if ! compgen -G "$LENSFUN_DB/*.xml" >/dev/null && command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
  echo "== installing the lensfun database (apt-get install liblensfun-data-v1)"
  log="$(mktemp)"
  if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends liblensfun-data-v1; } >"$log" 2>&1; then
    tail -5 "$log"
  fi
  rm -f "$log"
fi
if ! compgen -G "$LENSFUN_DB/*.xml" >/dev/null; then
  if [ "${CI:-}" = "true" ]; then
    echo "FAILED: CI=true and the lensfun database is missing ($LENSFUN_DB/*.xml): apt-get install liblensfun-data-v1, or set LUXCHECK_LENSFUN_DB" >&2
    exit 1
  fi
  echo "== lensfun database missing ($LENSFUN_DB/*.xml): the lens tests that need it will skip"
fi
SKIP_LOG="$(pwd)/target/skipped-tests.log"
export LUXCHECK_SKIP_LOG="$SKIP_LOG"
mkdir -p target
: > "$SKIP_LOG"

# One build: `cargo test --no-run` also builds target/release/luxcheck (the integration tests
# run it), with the dependencies' features unified with the dev-dependencies'. A separate
# `cargo build --release` would compile every dependency a second time with other features.
echo "== cargo test --release --no-run (builds the tests and target/release/luxcheck)"
cargo test --release --locked --no-run
echo "== cargo test --release"
cargo test --release --locked

LUXCHECK_BIN="$(pwd)/target/release/luxcheck"
export LUXCHECK_BIN
status=0
for script in scripts/crosscheck_*.py; do
  [ -e "$script" ] || continue
  echo "== $script"
  if ! "$VENV/bin/python" "$script" --luxcheck "$LUXCHECK_BIN"; then
    echo "FAILED: $script"
    status=1
  fi
done
# The Python package, installed as a new user would (`pip install ./python`: maturin compiles
# the extension). CARGO_TARGET_DIR points the build at this checkout's target/ so the crates
# compiled above are reused where their features agree; ~30 crates whose features the
# extension changes (syn for pyo3's macros, then serde and what uses it) and luxcheck itself are
# compiled again (13 CPU-minutes on the 2-core project machine, 2026-12-17).
echo "== pip install ./python"
# --force-reinstall: a venv kept from an earlier run otherwise keeps its installed extension
# when the version number is unchanged (seen 2026-12-17: pytest ran against a stale .so).
# --no-deps: numpy is pinned by requirements.txt above.
if CARGO_TARGET_DIR="$(pwd)/target" "$VENV/bin/pip" install --quiet --disable-pip-version-check \
    --force-reinstall --no-deps ./python; then
  echo "== pytest python/tests"
  if ! "$VENV/bin/python" -m pytest -q python/tests; then
    echo "FAILED: pytest python/tests"
    status=1
  fi
  echo "== docs/examples/notebook_check.py"
  if ! MPLBACKEND=Agg "$VENV/bin/python" docs/examples/notebook_check.py --out target/notebook_check; then
    echo "FAILED: docs/examples/notebook_check.py"
    status=1
  fi
else
  echo "FAILED: pip install ./python"
  status=1
fi
echo "== scripts/test_browser.sh"
if ! LUXCHECK_PYTHON="$VENV/bin/python" bash scripts/test_browser.sh; then
  echo "FAILED: scripts/test_browser.sh"
  status=1
fi
echo "== scripts/test_slurm.sh"
if ! bash scripts/test_slurm.sh; then
  echo "FAILED: scripts/test_slurm.sh"
  status=1
fi
echo "== scripts/test_faults.sh"
if ! bash scripts/test_faults.sh; then
  echo "FAILED: scripts/test_faults.sh"
  status=1
fi
skipped=$(wc -l < "$SKIP_LOG" | tr -d ' ')
if [ "$skipped" -gt 0 ]; then
  echo "== skipped tests (reference data missing):"
  cat "$SKIP_LOG"
fi
echo "== $skipped tests skipped"
exit $status
