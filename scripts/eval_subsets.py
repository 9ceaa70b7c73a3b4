#!/usr/bin/env python3
# PDMS of `trajdiff eval` CSVs over scene subsets: all, stationary ego, moving ego, per scenario type.
"""Usage: eval_subsets.py --data DIR A.csv [B.csv ...] [--stationary-speed 0.5] [--json OUT]

Joins each CSV row's token with the current frame's ego state in DIR/log_*/log.json (docs/data-format.md)
and prints, per CSV, the mean score (and NC, DAC, EP) over:
  all         every row
  stationary  scenes whose ego stands still in the current frame (|v| < --stationary-speed m/s):
              stopped behind a car or at a junction, where the ego-status shortcut says "stay"
  moving      the rest
  <scenario>  each scenario type
Only Python's standard library is needed.
"""
import argparse
import csv
import glob
import json
import math
import os
import sys


def ego_speeds(data_dir):
    speeds = {}
    for path in sorted(glob.glob(os.path.join(data_dir, "log_*", "log.json"))):
        with open(path) as f:
            log = json.load(f)
        for fr in log["frames"]:
            e = fr["ego"]
            speeds[fr["token"]] = math.hypot(e["vx"], e["vy"])
    return speeds


def mean(rows, col):
    return sum(float(r[col]) for r in rows) / len(rows) if rows else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--stationary-speed", type=float, default=0.5)
    ap.add_argument("--json")
    ap.add_argument("csv", nargs="+")
    a = ap.parse_args()
    speeds = ego_speeds(a.data)
    report = {}
    cols = [("score", "PDMS"), ("no_at_fault_collisions", "NC"), ("drivable_area_compliance", "DAC"),
            ("ego_progress", "EP")]
    for path in a.csv:
        with open(path) as f:
            rows = list(csv.DictReader(f))
        missing = [r["token"] for r in rows if r["token"] not in speeds]
        if missing:
            sys.exit(f"{path}: token {missing[0]} is not a frame of {a.data} ({len(missing)} unknown)")
        groups = {"all": rows,
                  "stationary": [r for r in rows if speeds[r["token"]] < a.stationary_speed],
                  "moving": [r for r in rows if speeds[r["token"]] >= a.stationary_speed]}
        for st in sorted({r["scenario_type"] for r in rows}):
            groups[st] = [r for r in rows if r["scenario_type"] == st]
        print(f"{path}")
        print(f"  {'subset':<20} {'scenes':>6} " + " ".join(f"{n:>7}" for _, n in cols))
        report[path] = {}
        for name, g in groups.items():
            vals = {n: mean(g, c) for c, n in cols}
            report[path][name] = dict(scenes=len(g), **vals)
            print(f"  {name:<20} {len(g):>6} " + " ".join(f"{vals[n]:7.4f}" for _, n in cols))
    if a.json:
        tmp = a.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(report, f, indent=2)
        os.replace(tmp, a.json)


if __name__ == "__main__":
    main()
