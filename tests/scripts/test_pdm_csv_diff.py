#!/usr/bin/python3
"""Tests scripts/pdm_csv_diff.py on hand-written CSVs: ours (trajdiff eval columns) against a NAVSIM
run_pdm_score CSV (pandas index column, an invalid token, the "average" row)."""

import os
import subprocess
import sys
import tempfile

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "pdm_csv_diff.py")

OURS = """token,valid,no_at_fault_collisions,drivable_area_compliance,ego_progress,time_to_collision_within_bound,comfort,driving_direction_compliance,score,log_name,scenario_type
aaaa000000000001,True,1,1,0.9,1,1,1,0.95833333333333337,log_a,
aaaa000000000002,True,1,1,0.5,1,0,1,0.625,log_a,
aaaa000000000003,True,0,1,0.7,0,1,1,0,log_b,
aaaa000000000009,True,1,1,1,1,1,1,1,log_b,
"""

THEIRS = """,token,valid,no_at_fault_collisions,drivable_area_compliance,ego_progress,time_to_collision_within_bound,comfort,driving_direction_compliance,score
0,aaaa000000000001,True,1.0,1.0,0.9,1.0,1.0,1.0,0.9583333333333334
1,aaaa000000000002,True,1.0,1.0,0.5,1.0,1.0,1.0,0.7916666666666666
2,aaaa000000000003,True,1.0,1.0,0.7,0.0,1.0,1.0,0.5416666666666666
3,aaaa000000000004,False,,,,,,,
4,aaaa000000000005,True,1.0,1.0,1.0,1.0,1.0,1.0,1.0
5,average,False,1.0,1.0,0.775,0.75,1.0,1.0,0.822916
"""


def run(*args):
    p = subprocess.run([sys.executable, SCRIPT] + list(args), capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def check(cond, msg):
    if not cond:
        print("FAIL:", msg)
        sys.exit(1)


def main():
    with tempfile.TemporaryDirectory() as d:
        ours, theirs = os.path.join(d, "ours.csv"), os.path.join(d, "theirs.csv")
        open(ours, "w").write(OURS)
        open(theirs, "w").write(THEIRS)
        rc, out, err = run(ours, theirs, "--top", "2")
        check(rc == 0, "rc %d: %s" % (rc, err))
        # 3 common tokens (1, 2, 3); 9 only ours; 5 only theirs; 4 invalid.
        check("tokens: 3 common, 1 only in" in out and "1 only in %s; invalid rows: 0 ours, 1 theirs" % theirs in out,
              out)
        # Token 3: NC 0 vs 1 and score 0 vs 0.5417 -> max |diff| 1 (NC); token 2: comfort 0 vs 1 (diff 1)
        # and score 0.625 vs 0.79167 (0.1667). Both at 1; ties are listed by token.
        lines = out.splitlines()
        nc = [l for l in lines if l.startswith("no_at_fault_collisions")][0].split()
        check(nc[1] == "1" and nc[2] == "1" and nc[3] == "aaaa000000000003", nc)
        sc = [l for l in lines if l.startswith("score")][0].split()
        check(abs(float(sc[1]) - 0.541667) < 1e-5 and sc[2] == "2" and sc[3] == "aaaa000000000003", sc)
        ep = [l for l in lines if l.startswith("ego_progress")][0].split()
        check(ep[1] == "0" and ep[2] == "0", ep)
        top = [l for l in lines if l.startswith("  aaaa")]
        check(len(top) == 2 and "aaaa000000000002  C 1" in top[0] and "aaaa000000000003  NC 1" in top[1], top)
        check("mean score over common tokens: ours 0.527778, theirs 0.763889, difference -0.236111" in out, out)
        # --fail-above: the largest difference is 1.
        check(run(ours, theirs, "--fail-above", "0.5")[0] == 1, "fail-above 0.5")
        check(run(ours, theirs, "--fail-above", "1.5")[0] == 0, "fail-above 1.5")
        # Bad input names the file and the line.
        bad = os.path.join(d, "bad.csv")
        open(bad, "w").write(OURS.replace("0.625", "x"))
        rc, out, err = run(bad, theirs)
        check(rc == 1 and "bad.csv: line 3: score 'x' is not a number" in err, err)
        open(bad, "w").write("token,score\n")
        rc, out, err = run(bad, theirs)
        check(rc == 1 and "bad.csv: line 1: no column 'valid'" not in err and "no column" in err, err)
        rc, out, err = run(os.path.join(d, "missing.csv"), theirs)
        check(rc == 1 and "missing.csv: cannot read" in err, err)
        check(run(ours)[0] == 2, "usage")
    print("ok")


if __name__ == "__main__":
    main()
