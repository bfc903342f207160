#!/usr/bin/env python3
"""Tabulate the critic-memory checks (docs/studies/memory-critic/PLAN.md, docs/studies/memory-critic-cards/PLAN.md)
from exac compare's results.json.

usage: memory_critic.py OUT COMMAND TASK=RESULTS_JSON...   (writes OUT/table.md and OUT/table.csv; COMMAND: the
study's command, as the table names it; the plan is OUT/PLAN.md)

Per task and arm: the MMER of every run (memory_targets.py's, POPGym's measure), its mean over seeds with a
95% t interval, how many seeds reach POPGym's GRU value at two decimals, whether the mean does (#29's rule),
and the greedy evaluation. Per task: carried-critic − carried in MMER, Welch's t across seeds, Holm-corrected
over the tasks where there are several.
"""
import json
import pathlib
import sys

from memory_targets import POPGYM_GRU, fmt, interval, mmer
from study_stats import holm, welch, write_tables

ARMS = ["carried-critic", "carried"]
NAMES = {"repeatprevious-easy": "RepeatPrevious Easy", "countrecall-easy": "CountRecall Easy",
         "repeatfirst-medium": "RepeatFirst Medium"}


def main(argv):
    if len(argv) < 3 or any("=" not in a for a in argv[2:]):
        sys.exit("usage: memory_critic.py OUT COMMAND TASK=RESULTS_JSON...")
    out, command = pathlib.Path(argv[0]), argv[1]
    tasks = [a.split("=", 1) for a in argv[2:]]
    one = len(tasks) == 1
    title = NAMES[tasks[0][0]] if one else "POPGym's card games"
    md = [f"# Carried model1 on {title}, the critic training the memory or not", "",
          f"Written by tools/studies/memory_critic.py from the runs of `{command}` "
          f"({out / 'PLAN.md'}). MMER: the best mean training return over 65 536-step blocks "
          "(tools/studies/memory_targets.py, POPGym's measure); greedy: the final model on 100 unseen episodes. "
          + (f"Target: POPGym's GRU MMER of {POPGYM_GRU[tasks[0][0]]:.2f}" if one else "Target: POPGym's GRU MMER")
          + "; met where the mean MMER over seeds, rounded to two decimals, is at least that.", "",
          ("" if one else "| task ") + "| arm | seeds | MMER, mean [95% t CI] | MMER per seed | seeds at "
          + (f"{POPGYM_GRU[tasks[0][0]]:.2f}" if one else "target") + " | met | greedy, mean [95% t CI] |",
          ("" if one else "| --- ") + "| --- | --- | --- | --- | --- | --- | --- |"]
    rows, diffs = [], []
    for task, path in tasks:
        res = json.loads(pathlib.Path(path).read_text())
        target = POPGYM_GRU[task]
        mmers = {}
        for arm in ARMS:
            runs = res["configs"][arm]["per_seed"]
            m = [mmer(s["training_env_steps"], s["training_rewards"]) for s in runs]
            g = [s["mean"] for s in runs]
            mmers[arm] = m
            at = sum(round(x, 2) >= target for x in m)
            met = round(sum(m) / len(m), 2) >= target
            md.append(("" if one else f"| {task} ") + f"| {arm} | {len(runs)} | {interval(m)} | "
                      f"{', '.join(fmt(x) for x in m)} | {at} of {len(runs)} | {'yes' if met else 'no'} | "
                      f"{interval(g)} |")
            rows += [([] if one else [task]) + [arm, s["seed"], x, s["mean"]] for s, x in zip(runs, m)]
        diffs.append((task, *welch(mmers["carried-critic"], mmers["carried"])))
    if one:
        _, d, lo, hi, p = diffs[0]
        md += ["", f"Secondary: carried-critic − carried in MMER {fmt(d)} [{fmt(lo)}, {fmt(hi)}], Welch p {fmt(p)}."]
    else:
        md += ["", f"Primary: carried-critic − carried in MMER per task, Welch's t across seeds, Holm over the "
               f"{len(diffs)} tasks.", "", "| task | difference [95% CI] | Welch p | Holm p |",
               "| --- | --- | --- | --- |"]
        for (task, d, lo, hi, p), ph in zip(diffs, holm([x[4] for x in diffs])):
            md.append(f"| {task} | {fmt(d)} [{fmt(lo)}, {fmt(hi)}] | {fmt(p)} | {fmt(ph)} |")
    write_tables(out, md, [(([] if one else ["task"]) + ["arm", "training_seed", "mmer", "greedy_mean"], rows)])


if __name__ == "__main__":
    main(sys.argv[1:])
