#!/usr/bin/env python3
"""Mutation campaign of issue 22: mutated run folders must never be trusted.

One uninterrupted `luxcheck run` of the default dataset is the reference. Then N seeded
mutations (default 80) are made, each on a fresh copy of the reference folder:

* journal.jsonl (7 of every 10): a value of a record changed (`clipped_ratio`, `frac_sat_raw`,
  `ci_low`, a flag), a row deleted from a record, a line truncated, duplicated, deleted or
  swapped with the next, one byte flipped, or the end record changed. The checksums are left as
  they were (a mutation that recomputed them would be a new, valid record).
  Commands: `run --resume` (must equal the reference under `compare --tolerance 0`) and
  `report --from journal` (every row it reports must equal the reference's; a row it leaves
  out must be announced: `incomplete` set).
* summary.json (3 of every 10): a row's value changed, a row deleted or duplicated, the
  `rows_crc32c` changed. Commands: `report --from summary` and `merge-results` (each must
  refuse, exit 2, naming summary.json, or report exactly the reference's rows).

A run is *wrongly trusted* when it reports a row that differs from the reference (a mutated
value taken as a result), or drops one without saying the report is incomplete. A panic, an
abort or a signal exit counts as a failure too. Prints the counts and one line per mutation
with `--verbose`; exits 1 when any run was wrongly trusted or crashed.

Usage: scripts/fault_mutations.py [--luxcheck target/release/luxcheck] [-n 80] [--seed 22]
"""

import argparse
import json
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FLAGS = ["--no-explain", "--bootstrap", "50", "--quiet"]
VOLATILE = {"seconds", "timings"}


def lux(binary, *args):
    return subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=600)


def rows_of(folder):
    s = json.loads((Path(folder) / "summary.json").read_text())
    rows = {}
    for r in s["rows"]:
        rows.setdefault((r["capture_id"], r.get("frame"), r.get("method")), []).append({k: v for k, v in r.items() if k not in VOLATILE})
    return rows, s.get("incomplete")


def crashed(p):
    return p.returncode < 0 or p.returncode > 128 and p.returncode != 130 or "panicked" in p.stderr or "stack backtrace" in p.stderr


def mutate_journal(path, kind, rng):
    lines = path.read_bytes().split(b"\n")[:-1]
    n = len(lines)
    captures = [i for i in range(1, n) if b'"record":"capture"' in lines[i]]
    i = rng.choice(captures)
    rec = json.loads(lines[i])
    if kind == "value":
        rows = [r for r in rec["rows"] if isinstance(r.get("clipped_ratio"), (int, float))]
        if not rows:
            return None
        r = rng.choice(rows)
        field = rng.choice([f for f in ("clipped_ratio", "frac_sat_raw", "ci_low") if isinstance(r.get(f), (int, float))])
        r[field] = r[field] * 1.5 + 0.25
        lines[i] = json.dumps(rec, separators=(",", ":"), ensure_ascii=False).encode()
        what = f"line {i + 1}: {field} changed"
    elif kind == "flag":
        r = rng.choice(rec["rows"])
        r["verdict"] = "pass" if r.get("verdict") != "pass" else "fail"
        lines[i] = json.dumps(rec, separators=(",", ":"), ensure_ascii=False).encode()
        what = f"line {i + 1}: verdict changed"
    elif kind == "row_deleted":
        if len(rec["rows"]) < 2:
            return None
        del rec["rows"][rng.randrange(len(rec["rows"]))]
        lines[i] = json.dumps(rec, separators=(",", ":"), ensure_ascii=False).encode()
        what = f"line {i + 1}: a row deleted"
    elif kind == "truncated":
        lines[i] = lines[i][: rng.randrange(1, len(lines[i]) - 1)]
        what = f"line {i + 1}: truncated"
    elif kind == "duplicated":
        lines.insert(i, lines[i])
        what = f"line {i + 1}: duplicated"
    elif kind == "deleted":
        del lines[i]
        what = f"line {i + 1}: deleted"
    elif kind == "swapped":
        j = i + 1 if i + 1 < n else i - 1
        lines[i], lines[j] = lines[j], lines[i]
        what = f"lines {i + 1} and {j + 1}: swapped"
    elif kind == "byte":
        b = bytearray(lines[i])
        k = rng.randrange(len(b))
        b[k] ^= 1 << rng.randrange(7)
        if b[k] == 10:
            b[k] = 11
        lines[i] = bytes(b)
        what = f"line {i + 1}: byte {k} flipped"
    elif kind == "end":
        end = json.loads(lines[-1])
        if end.get("record") != "end" or not end.get("keys"):
            return None
        end["keys"].pop(rng.randrange(len(end["keys"])))
        lines[-1] = json.dumps(end, separators=(",", ":"), ensure_ascii=False).encode()
        what = f"line {n}: a key removed from the end record"
    path.write_bytes(b"\n".join(lines) + b"\n")
    return what


def mutate_summary(path, kind, rng):
    s = json.loads(path.read_text())
    i = rng.randrange(len(s["rows"]))
    if kind == "value":
        r = s["rows"][i]
        fields = [f for f in ("clipped_ratio", "frac_sat_raw", "scale", "ev_exact") if isinstance(r.get(f), (int, float))]
        if not fields:
            return None
        f = rng.choice(fields)
        r[f] = r[f] * 1.5 + 0.25
        what = f"row {i}: {f} changed"
    elif kind == "row_deleted":
        del s["rows"][i]
        what = f"row {i}: deleted"
    elif kind == "row_duplicated":
        s["rows"].insert(i, s["rows"][i])
        what = f"row {i}: duplicated"
    elif kind == "checksum":
        c = s.get("rows_crc32c", "00000000")
        s["rows_crc32c"] = f"{(int(c, 16) ^ 0x10) & 0xFFFFFFFF:08x}"
        what = "rows_crc32c changed"
    path.write_text(json.dumps(s, indent=2, ensure_ascii=False))
    return what


def judge(ref_rows, out, p, require_refusal_or_equal):
    """'ok', 'refused', or why the run was wrongly trusted."""
    if crashed(p):
        return f"CRASH exit {p.returncode}: {p.stderr[-300:]}"
    if p.returncode == 2:
        return "refused" if ("journal.jsonl" in p.stderr or "summary.json" in p.stderr) else f"refused without naming the file: {p.stderr[-200:]}"
    if not (out / "summary.json").is_file():
        return f"exit {p.returncode} and no summary.json (silent)"
    rows, incomplete = rows_of(out)
    for k, v in rows.items():
        if ref_rows.get(k) != v:
            return f"TRUSTED: row {k} differs from the reference"
    if set(rows) != set(ref_rows) and not incomplete:
        return f"TRUSTED: {len(ref_rows) - len(rows)} rows missing without `incomplete`"
    if require_refusal_or_equal and set(rows) != set(ref_rows):
        return "TRUSTED: rows missing"
    return "ok"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--luxcheck", default=str(REPO / "target/release/luxcheck"))
    ap.add_argument("-n", type=int, default=80)
    ap.add_argument("--seed", type=int, default=22)
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    work = Path(tempfile.mkdtemp(prefix="luxcheck-mutations-"))
    try:
        ref = work / "ref"
        p = lux(a.luxcheck, "run", *FLAGS, "-o", ref)
        if not (ref / "summary.json").is_file():
            sys.exit(f"FAILED: the reference run wrote no summary.json (exit {p.returncode}): {p.stderr[-400:]}")
        ref_exit = p.returncode
        ref_rows, _ = rows_of(ref)
        jkinds = ["value", "flag", "row_deleted", "truncated", "duplicated", "deleted", "swapped", "byte", "end"]
        skinds = ["value", "row_deleted", "row_duplicated", "checksum"]
        tried, runs, bad, refused, tally = 0, 0, [], 0, {}
        while tried < a.n:
            out = work / f"m{tried}"
            shutil.copytree(ref, out)
            journal = tried % 10 < 7
            kind = rng.choice(jkinds if journal else skinds)
            what = (mutate_journal if journal else mutate_summary)(out / ("journal.jsonl" if journal else "summary.json"), kind, rng)
            if what is None:
                shutil.rmtree(out)
                continue
            tried += 1
            results = []
            if journal:
                rep = work / f"r{tried}"
                shutil.copytree(out, rep)
                p = lux(a.luxcheck, "report", "--from", "journal", rep)
                results.append(("report --from journal", judge(ref_rows, rep, p, False)))
                p = lux(a.luxcheck, "run", *FLAGS, "--resume", "-o", out)
                if crashed(p):
                    results.append(("run --resume", f"CRASH exit {p.returncode}: {p.stderr[-300:]}"))
                else:
                    c = lux(a.luxcheck, "compare", ref, out, "--tolerance", "0", "--abs-tolerance", "0")
                    ok = c.returncode == 0 and p.returncode == ref_exit
                    results.append(("run --resume", "ok" if ok else f"TRUSTED: resume exit {p.returncode}, compare exit {c.returncode}: {c.stdout[-300:]}{c.stderr[-200:]}"))
                shutil.rmtree(rep)
            else:
                p = lux(a.luxcheck, "report", "--from", "summary", out)
                results.append(("report --from summary", judge(ref_rows, out, p, True)))
                merged = work / f"merged{tried}"
                p = lux(a.luxcheck, "merge-results", out, "-o", merged)
                results.append(("merge-results", judge(ref_rows, merged, p, True)))
                shutil.rmtree(merged, ignore_errors=True)
            shutil.rmtree(out)
            for cmd, r in results:
                runs += 1
                refused += r == "refused"
                tally[(("journal" if journal else "summary"), kind, cmd, r if r in ("ok", "refused") else "BAD")] = tally.get((("journal" if journal else "summary"), kind, cmd, r if r in ("ok", "refused") else "BAD"), 0) + 1
                if r not in ("ok", "refused"):
                    bad.append(f"{what}: {cmd}: {r}")
                if a.verbose:
                    print(f"{tried:3d} {what}: {cmd}: {r}", flush=True)
        for k in sorted(tally):
            print(f"{tally[k]:4d}  {' / '.join(k)}")
        print(f"{tried} mutated folders, {runs} runs of luxcheck on them: {runs - len(bad)} correct ({refused} refusals naming the file), {len(bad)} wrongly trusted or crashed")
        for b in bad:
            print("  " + b)
        return 1 if bad else 0
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
