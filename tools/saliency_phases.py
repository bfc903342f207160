#!/usr/bin/env python3
"""Policy saliency by phase of the episode, from an explain report's steps.csv.

Splits the recorded steps by one column at the given thresholds and prints,
per phase, the steps, each variable's share of the policy's saliency (by
|gradient| and by |integrated gradients|, summed over the window as
steps.csv holds them) and the mean |action| (continuous actions).

usage: /usr/bin/python3 tools/saliency_phases.py REPORT/steps.csv COLUMN T1[,T2...]
e.g.   /usr/bin/python3 tools/saliency_phases.py runs/why/steps.csv obs_cos_theta 0,0.95
"""
import csv
import sys

if len(sys.argv) != 4:
    sys.exit(__doc__.strip().splitlines()[-2].strip())
path, column, cuts = sys.argv[1], sys.argv[2], [float(v) for v in sys.argv[3].split(",")]
rows = list(csv.DictReader(open(path)))
if not rows or column not in rows[0]:
    sys.exit(f"{path}: no column '{column}' (its columns: {', '.join(rows[0]) if rows else 'none'})")
names = [c[len("saliency_grad_policy_"):] for c in rows[0] if c.startswith("saliency_grad_policy_")]
actions = [c for c in rows[0] if c.startswith("action_")]
edges = [float("-inf")] + sorted(cuts) + [float("inf")]
print(f"| {column} | steps | " + " | ".join(f"{n} (grad, ig)" for n in names) + " | mean abs action |")
print("|" + " --- |" * (len(names) + 3))
for lo, hi in zip(edges, edges[1:]):
    phase = [r for r in rows if lo <= float(r[column]) < hi]
    if not phase:
        continue
    shares = []
    for method in ("grad", "ig"):
        sums = [sum(abs(float(r[f"saliency_{method}_policy_{n}"])) for r in phase) for n in names]
        total = sum(sums) or 1.0
        shares.append([s / total for s in sums])
    act = (sum(abs(float(r[a])) for r in phase for a in actions) / (len(phase) * len(actions))) if actions else float("nan")
    cells = " | ".join(f"{g:.2f}, {i:.2f}" for g, i in zip(*shares))
    print(f"| [{lo:g}, {hi:g}) | {len(phase)} | {cells} | {act:.3g} |")
