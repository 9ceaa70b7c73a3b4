#!/usr/bin/env python3
"""Formats the eval JSONs written by scripts/paper-tables.sh as the Markdown tables of docs/results.md."""
import json
import os
import sys

OUT = sys.argv[1] if len(sys.argv) > 1 else "runs/bench"


def load(name):
    p = os.path.join(OUT, "eval", name + ".json")
    if not os.path.exists(p):
        return None
    with open(p) as f:
        return json.load(f)


def cols(j):
    o = j["summary"]["overall"]
    return [100 * o[k] for k in ("no_at_fault_collisions", "drivable_area_compliance",
                                 "time_to_collision_within_bound", "comfort", "ego_progress", "score")]


def table(title, rows, header="| planner | NC | DAC | TTC | Comf | EP | PDMS |"):
    print(f"\n**{title}**\n")
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for label, name in rows:
        j = load(name)
        if j is None:
            print(f"| {label} | " + " | ".join(["not run"] * (header.count("|") - 2)) + " |")
            continue
        print(f"| {label} | " + " | ".join(f"{v:.1f}" for v in cols(j)) + " |")


n = load("expert")
scenes = n["scenes_scored"] if n else "?"
print(f"test split: {scenes} scenes")
print("One sample per scene (the paper's protocol) unless a row says otherwise.")
table("Table 1", [("Constant velocity", "constant-velocity"), ("Ego-MLP (ego status only)", "ego-mlp"),
                  ("TrajDiff w/o TrajBEV", "no-trajbev"), ("TrajDiff", "trajdiff"),
                  ("PDM-Closed (privileged, map)", "pdm-closed"), ("Expert (logged future)", "expert")])
table("Table 2", [("w/o TrajBEV", "no-trajbev"), ("w/o Ego-BEV interaction", "no-ego-bev"),
                  ("w/o BEV cross-attention", "no-bev-cross-attn"), ("TrajDiff (all)", "trajdiff")])
table("Table 4", [("constant sigma 2 m", "const-radius"), ("constant sigma 8 m", "const-radius-8m"),
                  ("velocity-aware (Gamma v)", "trajdiff")])
print("\n**Table 5** (best-of-K oracle)\n")
print("| K | NC | DAC | TTC | EP | PDMS (± mean std of the K samples' PDMS) |")
print("|---|---|---|---|---|---|")
for k in (1, 3, 5, 10):
    j = load("trajdiff" if k == 1 else f"oracle-k{k}")  # K = 1: the single-sample evaluation
    if j is None:
        print(f"| {k} | not run | | | | |")
        continue
    c = cols(j)
    print(f"| {k} | {c[0]:.1f} | {c[1]:.1f} | {c[2]:.1f} | {c[4]:.1f} | {c[5]:.1f} (±{j.get('mean_sample_pdms_std', 0):.3f}) |")
j = load("medoid-k10")
if j is not None:
    c = cols(j)
    print(f"\nMedoid of 10 samples (a departure from the paper's protocol): PDMS {c[5]:.1f}, NC {c[0]:.1f}, "
          f"DAC {c[1]:.1f}, EP {c[4]:.1f}")
print("\n**Table 6** (DDIM steps, one sample per scene)\n")
print("| steps | NC | DAC | Comf | PDMS | plans/s (plan only, this CPU) | ms per plan |")
print("|---|---|---|---|---|---|---|")
for s in (3, 5, 10, 20, 40):
    j = load(f"steps-{s}")
    if j is None:
        print(f"| {s} | not run | | | | | |")
        continue
    c = cols(j)
    print(f"| {s} | {c[0]:.1f} | {c[1]:.1f} | {c[3]:.1f} | {c[5]:.1f} | {j['ckpt']['plans_per_second']:.1f} | {j['ckpt']['plan_ms_mean']:.0f} |")
