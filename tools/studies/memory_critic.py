#!/usr/bin/env python3
"""Tabulate the critic-memory target check (docs/studies/memory-critic/PLAN.md) from exac compare's results.json.

usage: memory_critic.py RESULTS_JSON OUT   (writes OUT/table.md and OUT/table.csv)

Per arm: the MMER of every run (memory_targets.py's, POPGym's measure), its mean over seeds with a 95% t
interval, how many seeds reach POPGym's GRU value of 1.00 at two decimals, whether the mean does (#29's
rule), and the greedy evaluation. Secondary: carried-critic − carried in MMER, Welch's t across seeds.
"""
import json
import pathlib
import sys

from memory_targets import POPGYM_GRU, fmt, interval, mmer
from study_stats import welch, write_tables

ARMS = ["carried-critic", "carried"]
TARGET = POPGYM_GRU["repeatprevious-easy"]


def main(argv):
    if len(argv) != 2:
        sys.exit("usage: memory_critic.py RESULTS_JSON OUT")
    res = json.loads(pathlib.Path(argv[0]).read_text())
    out = pathlib.Path(argv[1])
    md = ["# Carried model1 on RepeatPrevious Easy, the critic training the memory or not", "",
          "Written by tools/studies/memory_critic.py from the runs of `bash tools/studies/memory_critic.sh` "
          "(docs/studies/memory-critic/PLAN.md). MMER: the best mean training return over 65 536-step blocks "
          "(tools/studies/memory_targets.py, POPGym's measure); greedy: the final model on 100 unseen episodes. "
          f"Target: POPGym's GRU MMER of {TARGET:.2f}; met where the mean MMER over seeds, rounded to two "
          "decimals, is at least that.", "",
          "| arm | seeds | MMER, mean [95% t CI] | MMER per seed | seeds at 1.00 | met | greedy, mean [95% t CI] |",
          "| --- | --- | --- | --- | --- | --- | --- |"]
    rows, mmers = [], {}
    for arm in ARMS:
        runs = res["configs"][arm]["per_seed"]
        m = [mmer(s["training_env_steps"], s["training_rewards"]) for s in runs]
        g = [s["mean"] for s in runs]
        mmers[arm] = m
        at = sum(round(x, 2) >= TARGET for x in m)
        met = round(sum(m) / len(m), 2) >= TARGET
        md.append(f"| {arm} | {len(runs)} | {interval(m)} | {', '.join(fmt(x) for x in m)} | {at} of {len(runs)} | "
                  f"{'yes' if met else 'no'} | {interval(g)} |")
        rows += [[arm, s["seed"], x, s["mean"]] for s, x in zip(runs, m)]
    d, lo, hi, p = welch(mmers["carried-critic"], mmers["carried"])
    md += ["", f"Secondary: carried-critic − carried in MMER {fmt(d)} [{fmt(lo)}, {fmt(hi)}], Welch p {fmt(p)}."]
    write_tables(out, md, [(["arm", "training_seed", "mmer", "greedy_mean"], rows)])


if __name__ == "__main__":
    main(sys.argv[1:])
