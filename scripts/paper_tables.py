#!/usr/bin/env python3
"""Formats the eval JSONs written by scripts/paper-tables.sh (OUT/eval/NAME.json) as the Markdown tables of
docs/results.md: one sample per scene (the paper's protocol) unless a row says otherwise. A row evaluated
with K > 1 samples reports its sample 0 (the single-sample figures) and, in Tables 2 and 4, its best of K
and spread (departures from the protocol, shown for the samples' spread).

Usage: paper_tables.py [OUT]   (default runs/tables)
"""
import json
import os
import sys

OUT = sys.argv[1] if len(sys.argv) > 1 else "runs/tables"
METRICS = {"NC": "no_at_fault_collisions", "DAC": "drivable_area_compliance",
           "TTC": "time_to_collision_within_bound", "Comf": "comfort", "EP": "ego_progress", "PDMS": "score"}


def load(name):
    p = os.path.join(OUT, "eval", name + ".json")
    if not os.path.exists(p):
        return None
    with open(p) as f:
        return json.load(f)


def single(j):
    """The single-sample figures of an evaluation: its "single" selection when it drew K > 1 samples (sample 0,
    the same draw as a K = 1 evaluation), else its summary."""
    sel = j.get("selections", {})
    return sel["single"]["overall"] if "single" in sel else j["summary"]["overall"]


def samples(j):
    """(best of K, spread, K) of an evaluation that drew K > 1 samples, else None."""
    sel = j.get("selections", {}) if j else {}
    if "oracle" not in sel:
        return None
    return sel["oracle"]["overall"]["score"], j.get("mean_sample_pdms_std", 0.0), j["ckpt"]["k"]


def table(title, rows, metrics=("NC", "DAC", "TTC", "EP", "PDMS"), first="planner", spread=False):
    """ROWS: (label, eval name[, the name of its K-sample evaluation when that is another file]). With SPREAD,
    two more columns from the row's K-sample draw: best of K and the mean standard deviation of the K
    samples' PDMS."""
    print(f"\n**{title}**\n")
    extra = " best of K | spread |" if spread else ""
    print(f"| {first} | " + " | ".join(metrics) + " | stage 1 PDMS |" + extra)
    print("|" + "---|" * (len(metrics) + 2 + (2 if spread else 0)))
    for label, name, *k_name in rows:
        j = load(name)
        if j is None:
            print(f"| {label} | " + " | ".join(["not run"] * len(metrics)) + " | |" + (" | |" if spread else ""))
            continue
        o = single(j)
        s1 = load(name + "-stage1")
        s1 = f"{100 * single(s1)['score']:.1f}" if s1 else ""
        line = f"| {label} | " + " | ".join(f"{100 * o[METRICS[m]]:.1f}" for m in metrics) + f" | {s1} |"
        if spread:
            k = samples(j) or samples(load(k_name[0]) if k_name else None)
            line += f" {100 * k[0]:.1f} (K = {k[2]}) | {k[1]:.3f} |" if k else " | |"
        print(line)


def cells(first, j, metrics, last=None):
    """One row of Table 5 or 6: FIRST, the metrics × 100, then LAST(overall, json) if given."""
    n = len(metrics) + (1 if last else 0)
    if j is None:
        print(f"| {first} | not run |" + " |" * (n - 1))
        return
    o = j["summary"]["overall"]
    vals = [f"{100 * o[METRICS[m]]:.1f}" for m in metrics] + ([last(o, j)] if last else [])
    print(f"| {first} | " + " | ".join(vals) + " |")


def main():
    n = load("expert")
    print(f"test.curated: {n['scenes_scored'] if n else '?'} scenes; one sample per scene unless a row says otherwise")
    table("Table 1", [("Constant velocity", "constant-velocity"), ("Ego-MLP (ego status only)", "ego-mlp"),
                      ("TrajDiff w/o TrajBEV", "no-trajbev"), ("TrajDiff", "trajdiff"),
                      ("PDM-Closed (privileged, map)", "pdm-closed"), ("Expert (logged future)", "expert")])
    table("Table 2 (TrajBEV / Ego-BEV interaction / BEV cross-attention)",
          [("× × ×", "none"), ("× ✓ ✓ (w/o TrajBEV)", "no-trajbev"), ("✓ × ✓ (w/o Ego-BEV interaction)", "no-ego-bev"),
           ("✓ ✓ × (w/o BEV cross-attention)", "no-bev-cross-attn"), ("✓ ✓ ✓ (TrajDiff)", "trajdiff", "oracle-k10")],
          first="design", spread=True)
    table("Table 4 (heatmap radius)", [("constant σ 2 m", "const-radius-2m"), ("constant σ 8 m", "const-radius-8m"),
                                       ("velocity-aware (Γ v)", "trajdiff", "oracle-k10")], first="radius", spread=True)
    print("\n**Table 5** (best of K; ± the mean standard deviation of the K samples' PDMS)\n")
    print("| K | NC | DAC | TTC | EP | PDMS |")
    print("|---|---|---|---|---|---|")
    for k in (1, 3, 5, 10):
        j = load("trajdiff" if k == 1 else f"oracle-k{k}")
        cells(k, j, ("NC", "DAC", "TTC", "EP"), lambda o, j: f"{100 * o['score']:.1f} (±{j.get('mean_sample_pdms_std', 0):.3f})")
    j = load("medoid-k10")
    if j is not None:
        print(f"\nMedoid of 10 samples (a departure from the paper's protocol): PDMS "
              f"{100 * j['summary']['overall']['score']:.1f}")
    print("\n**Table 6** (DDIM steps, one sample)\n")
    print("| steps | NC | DAC | Comf | PDMS |")
    print("|---|---|---|---|---|")
    for s in (3, 12, 20, 40):
        cells(s, load("trajdiff" if s == 20 else f"steps-{s}"), ("NC", "DAC", "Comf", "PDMS"))

if __name__ == "__main__":
    main()
