#!/usr/bin/python3
"""Tests scripts/paper_tables.py on hand-written eval JSONs: a row evaluated with K = 10 samples reports its
sample 0 (the "single" selection) as the row, its best of 10 and spread beside it; a single-sample row keeps
its summary; a row never run says so; Table 5's K = 10 row is the best of 10."""

import json
import os
import subprocess
import sys
import tempfile

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "paper_tables.py")


def overall(nc, dac, ttc, ep, score):
    return {"no_at_fault_collisions": nc, "drivable_area_compliance": dac, "time_to_collision_within_bound": ttc,
            "comfort": 1.0, "ego_progress": ep, "score": score, "scenes": 4}


def single_run(o):  # trajdiff eval, one sample: the summary is the single sample
    return {"scenes_scored": 4, "ckpt": {"k": 1, "select": "single"}, "summary": {"overall": o}}


def k_run(single, oracle, std, k=10):  # trajdiff eval --k 10 --select oracle: the summary is the best of K
    return {"scenes_scored": 4, "ckpt": {"k": k, "select": "oracle"}, "summary": {"overall": oracle},
            "mean_sample_pdms_std": std,
            "selections": {"single": {"overall": single}, "oracle": {"overall": oracle},
                           "medoid": {"overall": single}}}


def row(text, label):
    lines = [l for l in text.splitlines() if l.startswith("| " + label + " |")]
    if not lines:
        raise AssertionError(f"no row '{label}' in:\n{text}")
    return [c.strip() for c in lines[0].strip("|").split("|")]


def main():
    with tempfile.TemporaryDirectory() as out:
        os.makedirs(os.path.join(out, "eval"))

        def put(name, j):
            with open(os.path.join(out, "eval", name + ".json"), "w") as f:
                json.dump(j, f)

        put("expert", single_run(overall(1, 1, 1, 0.9, 0.96)))
        put("trajdiff", single_run(overall(0.96, 0.972, 0.913, 0.843, 0.877)))
        put("oracle-k10", k_run(overall(0.96, 0.972, 0.913, 0.843, 0.877), overall(0.99, 0.99, 0.97, 0.9, 0.935), 0.062))
        put("no-trajbev", k_run(overall(0.947, 0.954, 0.886, 0.817, 0.844), overall(0.993, 0.99, 0.98, 0.929, 0.955),
                                0.108))
        put("no-trajbev-stage1", single_run(overall(0.8, 0.86, 0.7, 0.58, 0.597)))
        p = subprocess.run([sys.executable, SCRIPT, out], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        t = p.stdout
        t2 = t[t.index("**Table 2"):t.index("**Table 4")]
        # The K = 10 row: sample 0's figures, not the best of 10's; stage 1 beside it; best of 10 and spread.
        assert row(t2, "× ✓ ✓ (w/o TrajBEV)") == ["× ✓ ✓ (w/o TrajBEV)", "94.7", "95.4", "88.6", "81.7", "84.4",
                                                  "59.7", "95.5 (K = 10)", "0.108"], row(t2, "× ✓ ✓ (w/o TrajBEV)")
        # The demo row: its single-sample evaluation, best of 10 and spread from oracle-k10.
        assert row(t2, "✓ ✓ ✓ (TrajDiff)")[5:] == ["87.7", "", "93.5 (K = 10)", "0.062"], row(t2, "✓ ✓ ✓ (TrajDiff)")
        assert row(t2, "× × ×")[1] == "not run"
        t1 = t[t.index("**Table 1"):t.index("**Table 2")]
        assert row(t1, "TrajDiff w/o TrajBEV")[5] == "84.4", row(t1, "TrajDiff w/o TrajBEV")
        t5 = t[t.index("**Table 5"):t.index("**Table 6")]
        assert row(t5, "10")[5] == "93.5 (±0.062)", row(t5, "10")
        assert row(t5, "1")[5] == "87.7 (±0.000)", row(t5, "1")
    print("paper_tables OK")


if __name__ == "__main__":
    main()
