#!/usr/bin/env bash
# Fault injection for `luxcheck run` (issue 22): disk full, read-only folders, a read-only
# remount in mid-run, kill -9 during the report write and corrupted journal records. After each
# fault the run must exit with its documented code and message (never a panic, an abort or a
# silent exit); a memory budget below a capture's need and `ulimit -v` give error rows (exit 2), and after the fault is removed `luxcheck run --resume` must equal an
# uninterrupted run under `luxcheck compare --tolerance 0 --abs-tolerance 0`.
#
# Needs root for tmpfs mounts (CI runs as root). Outside root it says so and skips the mount
# cases; under CI=true not being able to run them is a failure. The journal cases run always.
#
#   bash scripts/test_faults.sh            # uses target/release/luxcheck (or $LUXCHECK_BIN)
set -u
cd "$(dirname "$0")/.."
BIN="${LUXCHECK_BIN:-$(pwd)/target/release/luxcheck}"
[ -x "$BIN" ] || { echo "FAILED: $BIN not built (cargo test --release builds it)"; exit 1; }
FLAGS=(--no-explain --bootstrap 50 --quiet)
WORK="$(mktemp -d /tmp/luxcheck-faults.XXXXXX)"
MNT="$WORK/mnt"
status=0
TABLE="$WORK/table.md"
echo "| fault | exit | message seen | after --resume |" > "$TABLE"
echo "|---|---|---|---|" >> "$TABLE"
cleanup() { mountpoint -q "$MNT" 2>/dev/null && umount "$MNT"; rm -rf "$WORK"; }
trap cleanup EXIT

fail() { echo "FAILED: $*"; status=1; }

# An uninterrupted run: the reference every resumed run is compared against.
"$BIN" run "${FLAGS[@]}" -o "$WORK/ref" > /dev/null 2>&1
REF_EXIT=$?
[ -f "$WORK/ref/summary.json" ] || { echo "FAILED: the reference run wrote no summary.json (exit $REF_EXIT)"; exit 1; }
echo "reference run: exit $REF_EXIT"

# check NAME EXPECTED_EXIT PATTERN OUT_DIR STDERR_FILE EXIT: the fault's exit code and message.
check() {
  local name=$1 want=$2 pattern=$3 err=$5 got=$6
  if grep -q -E "panicked|stack backtrace|internal error" "$err"; then fail "$name: a panic: $(head -c 300 "$err")"; fi
  [ "$got" = "$want" ] || fail "$name: exit $got, expected $want: $(head -c 400 "$err")"
  grep -q -E "$pattern" "$err" || fail "$name: message does not match /$pattern/: $(head -c 400 "$err")"
}

# resume NAME OUT_DIR MESSAGE EXIT: resume, compare with the reference, add a table row.
resume() {
  local name=$1 out=$2 msg=$3 code=$4 result
  "$BIN" run "${FLAGS[@]}" --resume -o "$out" > "$WORK/resume.out" 2> "$WORK/resume.err"
  local rexit=$?
  if [ "$rexit" != "$REF_EXIT" ]; then fail "$name: --resume exit $rexit, expected $REF_EXIT: $(head -c 400 "$WORK/resume.err")"; fi
  if "$BIN" compare "$WORK/ref" "$out" --tolerance 0 --abs-tolerance 0 > "$WORK/compare.out" 2>&1; then
    result="equal (compare --tolerance 0: exit 0)"
  else
    result="DIFFERS: $(head -c 200 "$WORK/compare.out" | tr '\n' ' ')"
    fail "$name: --resume differs from the uninterrupted run: $(head -c 600 "$WORK/compare.out")"
  fi
  echo "| $name | $code | $(echo "$msg" | head -c 160 | tr '\n|' ' /') | $result |" >> "$TABLE"
  echo "== $name: exit $code; resume: $result"
}

# ---- journal records corrupted at the start, middle and end (no root needed) ----
lines=$(wc -l < "$WORK/ref/journal.jsonl")
for where in start middle end; do
  out="$WORK/corrupt-$where"
  cp -r "$WORK/ref" "$out"
  rm -f "$out/.luxcheck.lock"
  case $where in
    start) n=2 ;;                       # the first capture record
    middle) n=$(( (lines + 1) / 2 )) ;;
    end) n=$(( lines - 1 )) ;;          # the last capture record (before the end record)
  esac
  # Change one digit of a value, leaving the checksum as it was.
  sed -i "${n}s/\"clipped_ratio\":\([0-9]\)/\"clipped_ratio\":9\1/" "$out/journal.jsonl"
  "$BIN" report --from journal "$out" > "$WORK/report.out" 2> "$WORK/report.err"
  code=$?
  # A damaged record makes the rebuilt report incomplete (exit 130) and names the line.
  grep -q "line $n" "$WORK/report.out" "$WORK/report.err" "$out/summary.json" || fail "journal-$where: the report does not name line $n"
  msg="report --from journal: exit $code, $(grep -o "line $n[^;]*" "$out/summary.json" | head -1)"
  resume "journal record changed ($where, line $n)" "$out" "$msg" "$code"
done

# ---- a memory budget below one capture's need (no root needed) ----
out="$WORK/budget"
"$BIN" run "${FLAGS[@]}" --max-memory 48M -o "$out" > "$WORK/out" 2> "$WORK/err"; code=$?
check "memory budget" 2 "needs an estimated" "$out" "$out/results.csv" $code
grep -q "needs an estimated .* more than the run's budget of 48 MiB (--max-memory" "$out/results.csv" || fail "memory budget: no error row naming the estimate and the budget: $(head -c 400 "$out/results.csv")"
resume "memory budget 48M below every capture's estimate" "$out" "$(grep -o -m1 'needs an estimated[^,]*' "$out/results.csv")" $code

# ---- ulimit -v on a large capture (a 2048x1024 HDRI, one 3000x2000 DNG frame) ----
big="$WORK/big-capture"
"$BIN" synth --scene cie-clear --height 1024 --view 0,10,0 --frame-size 3000,2000 -o "$big" --quiet > /dev/null
"$BIN" run "${FLAGS[@]}" "$big/capture.toml" -o "$WORK/big-ref" > /dev/null 2>&1; BIG_EXIT=$?
out="$WORK/big"
( ulimit -v 400000; exec "$BIN" run "${FLAGS[@]}" "$big/capture.toml" -o "$out" ) > "$WORK/out" 2> "$WORK/err"; code=$?
check "ulimit -v 400000" 2 "needs an estimated" "$out" "$out/results.csv" $code
grep -q "needs an estimated .* address-space limit" "$out/results.csv" || fail "ulimit -v: no error row naming the estimate and the limit: $(head -c 400 "$out/results.csv")"
msg="$(grep -o -m1 'needs an estimated[^)]*)' "$out/results.csv")"
"$BIN" run "${FLAGS[@]}" --resume "$big/capture.toml" -o "$out" > /dev/null 2> "$WORK/resume.err"; rexit=$?
[ "$rexit" = "$BIG_EXIT" ] || fail "ulimit -v: --resume exit $rexit, expected $BIG_EXIT: $(head -c 300 "$WORK/resume.err")"
if "$BIN" compare "$WORK/big-ref" "$out" --tolerance 0 --abs-tolerance 0 > "$WORK/compare.out" 2>&1; then r="equal (compare --tolerance 0: exit 0)"; else r="DIFFERS"; fail "ulimit -v: --resume differs: $(head -c 400 "$WORK/compare.out")"; fi
echo "| ulimit -v 400000 on a 2048×1024 + 3000×2000 capture | $code | $(echo "$msg" | head -c 160 | tr '|' '/') | $r |" >> "$TABLE"
echo "== ulimit -v: exit $code; resume: $r"
# ... and under a limit it fits in, the same capture is checked, with the uninterrupted result.
out="$WORK/big-fits"
( ulimit -v 1500000; exec "$BIN" run "${FLAGS[@]}" "$big/capture.toml" -o "$out" ) > /dev/null 2> "$WORK/err"; code=$?
grep -q -E "panicked|stack backtrace|memory allocation" "$WORK/err" && fail "ulimit -v 1500000: $(head -c 300 "$WORK/err")"
[ "$code" = "$BIG_EXIT" ] || fail "ulimit -v 1500000: exit $code, expected $BIG_EXIT: $(head -c 300 "$WORK/err")"
if "$BIN" compare "$WORK/big-ref" "$out" --tolerance 0 --abs-tolerance 0 > "$WORK/compare.out" 2>&1; then r="equal (compare --tolerance 0: exit 0)"; else r="DIFFERS"; fail "ulimit -v 1500000: differs from the run without a limit: $(head -c 400 "$WORK/compare.out")"; fi
echo "| ulimit -v 1500000 on the same capture (fits) | $code | (checked normally) | $r (no --resume needed) |" >> "$TABLE"
echo "== ulimit -v 1500000: exit $code; $r"

if [ "$(id -u)" != 0 ]; then
  if [ "${CI:-}" = "true" ]; then echo "FAILED: CI=true but not root: the tmpfs fault cases cannot run"; exit 1; fi
  echo "== not root: skipping the tmpfs cases (disk full, read-only, remount); run as root to include them"
  cat "$TABLE"; exit $status
fi
mkdir -p "$MNT"

# ---- disk full at the first plot: a 3 MB tmpfs (one capture's plots are ~2.5 MB) ----
mount -t tmpfs -o size=3m tmpfs "$MNT"
"$BIN" run "${FLAGS[@]}" -o "$MNT/out" > /dev/null 2> "$WORK/err"; code=$?
check "disk full (3 MB)" 5 "ENOSPC.*--resume" "$MNT/out" "$WORK/err" $code
mount -o remount,size=512m "$MNT"
resume "disk full at the plots (3 MB tmpfs)" "$MNT/out" "$(grep error: "$WORK/err" | head -1)" $code
umount "$MNT"

# ---- disk full later: journal append / report staging (sizes bracket what a run writes) ----
total_kb=$(du -sk "$WORK/ref" | cut -f1)
for frac in 60 95; do
  kb=$(( total_kb * frac / 100 ))
  mount -t tmpfs -o size=${kb}k tmpfs "$MNT"
  "$BIN" run "${FLAGS[@]}" -o "$MNT/out" > /dev/null 2> "$WORK/err"; code=$?
  check "disk full (${kb} kB)" 5 "ENOSPC.*--resume" "$MNT/out" "$WORK/err" $code
  mount -o remount,size=512m "$MNT"
  resume "disk full at ${frac} % of a run's ${total_kb} kB" "$MNT/out" "$(grep error: "$WORK/err" | head -1)" $code
  umount "$MNT"
done

# ---- a read-only output folder ----
mount -t tmpfs -o size=512m tmpfs "$MNT"; mkdir -p "$MNT/out"; mount -o remount,ro "$MNT"
"$BIN" run "${FLAGS[@]}" -o "$MNT/out" > /dev/null 2> "$WORK/err"; code=$?
check "read-only folder" 5 "EROFS.*writable" "$MNT/out" "$WORK/err" $code
mount -o remount,rw "$MNT"
resume "read-only output folder" "$MNT/out" "$(grep error: "$WORK/err" | head -1)" $code
umount "$MNT"

# ---- a read-only remount in mid-run (after the second journal record) ----
mount -t tmpfs -o size=512m tmpfs "$MNT"
"$BIN" run "${FLAGS[@]}" -o "$MNT/out" > /dev/null 2> "$WORK/err" & pid=$!
for _ in $(seq 600); do [ "$( { wc -l < "$MNT/out/journal.jsonl"; } 2>/dev/null || echo 0)" -ge 3 ] && break; sleep 0.1; done
# The journal is closed between appends; a plot being written makes the remount busy: retry.
for _ in $(seq 500); do mount -o remount,ro "$MNT" 2>/dev/null && break; sleep 0.01; done
findmnt -n -o OPTIONS "$MNT" | grep -q '^ro' || fail "read-only remount: the tmpfs could not be remounted read-only mid-run"
wait $pid; code=$?
check "read-only remount" 5 "EROFS" "$MNT/out" "$WORK/err" $code
mount -o remount,rw "$MNT"
resume "read-only remount in mid-run" "$MNT/out" "$(grep error: "$WORK/err" | head -1)" $code
umount "$MNT"

# ---- kill -9 during the report write (when the staging folder appears) ----
out="$WORK/kill9"
"$BIN" run "${FLAGS[@]}" -o "$out" > /dev/null 2> "$WORK/err" & pid=$!
seen=no
for _ in $(seq 20000); do
  if compgen -G "$out/.luxcheck-staging-*" > /dev/null; then kill -9 $pid; seen=yes; break; fi
  kill -0 $pid 2>/dev/null || break
  sleep 0.005
done
wait $pid; code=$?
[ "$seen" = yes ] || echo "note: the report write finished before kill -9 could hit it"
[ "$seen" = yes ] && [ "$code" != 137 ] && fail "kill -9: exit $code, expected 137"
resume "kill -9 during the report write (staging folder seen: $seen)" "$out" "killed (exit $code)" $code
ls -d "$out"/.luxcheck-staging-* 2>/dev/null && fail "kill -9: a stale staging folder was left after --resume"

cat "$TABLE"
exit $status
