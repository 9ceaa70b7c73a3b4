#!/usr/bin/python3
"""Compares a `trajdiff eval` CSV with NAVSIM's run_pdm_score CSV token by token.

usage: pdm_csv_diff.py OURS.csv THEIRS.csv [--top N] [--fail-above TOL]

Both files carry NAVSIM v1.1's columns (token, valid, no_at_fault_collisions,
drivable_area_compliance, ego_progress, time_to_collision_within_bound, comfort,
driving_direction_compliance, score); NAVSIM's also has pandas' unnamed index column first and an
"average" row last, both ignored here, and rows with valid = False (failed tokens) are counted, not
compared. Prints the tokens found in only one file, per column the largest absolute difference and
how many tokens differ by more than 1e-9, and the N tokens (default 10) with the largest difference
in any column, with both rows' values. With --fail-above TOL the exit code is 1 when some common
token differs by more than TOL in a column (else 0); bad input exits 1 with the file and the problem,
bad usage 2.
"""

import argparse
import csv
import math
import sys

COLUMNS = ("no_at_fault_collisions", "drivable_area_compliance", "ego_progress",
           "time_to_collision_within_bound", "comfort", "driving_direction_compliance", "score")
SHORT = {"no_at_fault_collisions": "NC", "drivable_area_compliance": "DAC", "ego_progress": "EP",
         "time_to_collision_within_bound": "TTC", "comfort": "C", "driving_direction_compliance": "DDC",
         "score": "PDMS"}


class Failure(Exception):
    pass


def read(path):
    """token -> {column: float} for valid rows, and the number of invalid rows."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise Failure("%s: cannot read: %s" % (path, e.strerror))
    except csv.Error as e:
        raise Failure("%s: not a CSV (%s)" % (path, e))
    if not rows:
        raise Failure("%s: empty file" % path)
    header = rows[0]
    for c in ("token",) + COLUMNS:
        if c not in header:
            raise Failure("%s: line 1: no column '%s' (expected NAVSIM's run_pdm_score columns)" % (path, c))
    idx = {c: header.index(c) for c in header if c}
    out, invalid = {}, 0
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not x for x in row):
            continue
        if len(row) != len(header):
            raise Failure("%s: line %d: %d fields, the header has %d" % (path, n, len(row), len(header)))
        token = row[idx["token"]]
        if token == "average":
            continue
        if "valid" in idx and row[idx["valid"]].strip().lower() in ("false", "0"):
            invalid += 1
            continue
        if token in out:
            raise Failure("%s: line %d: token %s appears twice" % (path, n, token))
        vals = {}
        for c in COLUMNS:
            try:
                v = float(row[idx[c]])
            except ValueError:
                raise Failure("%s: line %d: %s '%s' is not a number" % (path, n, c, row[idx[c]]))
            if not math.isfinite(v):
                raise Failure("%s: line %d: %s is not finite" % (path, n, c))
            vals[c] = v
        out[token] = vals
    return out, invalid


def compare(ours, theirs):
    common = sorted(set(ours) & set(theirs))
    per_column = {c: (0.0, None, 0) for c in COLUMNS}  # max diff, its token, count > 1e-9
    per_token = []
    for t in common:
        worst, worst_col = 0.0, None
        for c in COLUMNS:
            d = abs(ours[t][c] - theirs[t][c])
            m, tok, cnt = per_column[c]
            per_column[c] = (max(m, d), t if d > m else tok, cnt + (d > 1e-9))
            if d > worst:
                worst, worst_col = d, c
        per_token.append((worst, worst_col, t))
    per_token.sort(key=lambda x: (-x[0], x[2]))
    return common, per_column, per_token


def main(argv):
    p = argparse.ArgumentParser(prog="pdm_csv_diff.py", description=__doc__.split("\n")[0])
    p.add_argument("ours")
    p.add_argument("theirs")
    p.add_argument("--top", type=int, default=10, help="tokens to list (default 10)")
    p.add_argument("--fail-above", type=float, default=None, metavar="TOL")
    a = p.parse_args(argv)
    if a.top < 0:
        p.error("--top must be >= 0")
    try:
        ours, inv_o = read(a.ours)
        theirs, inv_t = read(a.theirs)
    except Failure as e:
        sys.stderr.write("pdm_csv_diff.py: error: %s\n" % e)
        return 1
    common, per_column, per_token = compare(ours, theirs)
    print("tokens: %d common, %d only in %s, %d only in %s; invalid rows: %d ours, %d theirs"
          % (len(common), len(set(ours) - set(theirs)), a.ours, len(set(theirs) - set(ours)), a.theirs,
             inv_o, inv_t))
    for name, only in (("ours", sorted(set(ours) - set(theirs))), ("theirs", sorted(set(theirs) - set(ours)))):
        if only:
            print("  only in %s: %s%s" % (name, " ".join(only[:10]), " ..." if len(only) > 10 else ""))
    print("%-32s %12s %10s  %s" % ("column", "max |diff|", "> 1e-9", "at token"))
    for c in COLUMNS:
        m, tok, cnt = per_column[c]
        print("%-32s %12.6g %10d  %s" % (c, m, cnt, tok or "-"))
    if common:
        mean_o = sum(ours[t]["score"] for t in common) / len(common)
        mean_t = sum(theirs[t]["score"] for t in common) / len(common)
        print("mean score over common tokens: ours %.6f, theirs %.6f, difference %+.6f"
              % (mean_o, mean_t, mean_o - mean_t))
    shown = [x for x in per_token if x[0] > 0][:a.top]
    if shown:
        print("largest per-token differences (ours / theirs):")
        for d, col, t in shown:
            o, th = ours[t], theirs[t]
            print("  %s  %s %.6g  " % (t, SHORT[col], d) +
                  " ".join("%s %.4g/%.4g" % (SHORT[c], o[c], th[c]) for c in COLUMNS))
    if a.fail_above is not None and per_token and per_token[0][0] > a.fail_above:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
