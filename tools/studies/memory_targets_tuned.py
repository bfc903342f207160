#!/usr/bin/env python3
"""Tabulate the tuned memory-targets study (tools/studies/memory_targets_tuned.sh,
docs/studies/memory-targets-tuned/PLAN.md) from exac compare's results.json of each task.

usage: memory_targets_tuned.py WORK OUT TASK...
  reads WORK/TASK/compare/results.json and the search's choice WORK/TASK/steps-N/ARM-tuned.toml; writes
  OUT/table.md and OUT/table.csv

POPGym's tasks: the tuned carried arm's MMER (computed as tools/studies/memory_targets.py computes it)
against POPGym's GRU, met where the mean over seeds, rounded to two decimals, is at least POPGym's value
(memory_targets.py's rule), with the greedy evaluation beside it. Masked CartPole: the tuned carried arm
against the tuned window arm, paired by seed and by Welch's t across seed means.
"""
import csv
import json
import math
import pathlib
import statistics
import sys

import study_stats
from memory_targets import POPGYM_GRU, fmt, interval, mmer

PREVIOUS = pathlib.Path("docs/studies/memory-targets/table.csv")  # the untuned carried arm, seeds 100-104
# Tried after seeing the registered runs (tools/studies/memory_targets_tuned.sh), each with the task whose
# target and tuned config it shares.
EXPLORATORY = {"noisypositiononly-medium-prevaction": "noisypositiononly-medium",
               "repeatfirst-medium-anneal": "repeatfirst-medium"}


def parameters(task_dir, arm):
    """The search's budget and the '# Parameters: ...' line that tools/tune.py writes atop its choice."""
    (toml,) = task_dir.glob(f"steps-*/{arm}.toml")
    for line in toml.read_text().splitlines():
        if line.startswith("# Parameters: "):
            return f"searched at {toml.parent.name[len('steps-'):]} env steps: {line[len('# Parameters: '):]}"
    return "n/a"


def previous_mmer(task):
    """The untuned carried arm's MMER per seed in study docs/studies/memory-targets (its second run)."""
    if not PREVIOUS.exists():
        return []
    with open(PREVIOUS) as f:
        return [float(r["mmer"]) for r in csv.DictReader(f)
                if r["task"] == task and r["arm"] == "carried" and r["mmer"]]


def label(task):
    return f"{task} (exploratory)" if task in EXPLORATORY else task


def main():
    work, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    tasks = sys.argv[3:]
    results = {t: json.loads((work / t / "compare" / "results.json").read_text()) for t in tasks}
    md = [
        "# #29's missed targets with the carried arm tuned per task\n",
        "Written by tools/studies/memory_targets_tuned.py from exac compare's results.json of each task "
        "(runs/studies/memory-targets-tuned/TASK/compare/, made by tools/studies/memory_targets_tuned.sh; "
        "docs/studies/memory-targets-tuned/PLAN.md). Each arm's hyperparameters were chosen by one search of "
        "tools/tune.py on that task (tuning seeds disjoint from the seeds below); the runs below are on fresh "
        "seeds. Greedy evaluation: each final model on 100 unseen episodes. Intervals: 95% Student's t across "
        "seeds unless named.\n",
    ]
    rows = []
    popgym = [t for t in tasks if EXPLORATORY.get(t, t) in POPGYM_GRU]
    if popgym:
        md.append("## MMER against POPGym's GRU\n")
        md.append(
            "MMER: the best mean return of the training episodes (actions sampled) over 65 536-step blocks, as "
            "POPGym's RLlib runs report it. POPGym's GRU: its MMER after 15 M env steps with the previous action "
            "observed; exac: 2 M env steps without it. Met: the mean MMER over seeds, rounded to two decimals, is "
            "at least POPGym's. Untuned: the carried arm with the shipped values in docs/studies/memory-targets "
            "(seeds 100-104, another study's seeds: context, not a controlled comparison).\n"
        )
        md.append(
            "| task | seeds | POPGym GRU MMER | tuned carried MMER, mean [95% CI] | per seed | seeds at or above | "
            "met | greedy evaluation, mean of seed means [95% CI] | training s (mean) | untuned MMER, mean [95% CI] "
            "| chosen values |"
        )
        md.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for t in popgym:
        c = results[t]["configs"]["carried-tuned"]
        runs = c["per_seed"]
        m = [mmer(s["training_env_steps"], s["training_rewards"]) for s in runs]
        g = [s["mean"] for s in runs]
        base = EXPLORATORY.get(t, t)
        target = POPGYM_GRU[base]
        met = round(statistics.fmean(m), 2) >= target
        at = sum(round(x, 2) >= target for x in m)
        before = previous_mmer(base)
        chosen = parameters(work / base, "carried-tuned")
        md.append(
            f"| {label(t)} | {len(runs)} | {target:.2f} | {interval(m)} | {', '.join(fmt(x) for x in m)} | "
            f"{at} of {len(runs)} | {'yes' if met else 'no'} | {interval(g)} | {fmt(c['training_time_s'], 1)} | "
            f"{interval(before) if before else 'n/a'} | {chosen} |"
        )
        for s, x in zip(runs, m):
            rows.append([t, "carried-tuned", s["seed"], fmt(x, 6), fmt(s["mean"], 6), fmt(s["training_time_s"], 3)])
    if popgym:
        md.append("")
        md.append("## Where each run ended\n")
        md.append(
            "The mean return of each run's last 100 training episodes (actions sampled) beside the greedy "
            "evaluation of its final model, per seed in the order above: where both are well below its MMER, the "
            "run learnt the task during training and lost it before the end.\n"
        )
        md.append("| task | last 100 training episodes, per seed | mean [95% CI] | greedy evaluation, per seed |")
        md.append("| --- | --- | --- | --- |")
    for t in popgym:
        runs = results[t]["configs"]["carried-tuned"]["per_seed"]
        last = [statistics.fmean(s["training_rewards"][-100:]) for s in runs]
        md.append(
            f"| {label(t)} | {', '.join(fmt(x) for x in last)} | {interval(last)} | "
            f"{', '.join(fmt(s['mean']) for s in runs)} |"
        )
    if popgym:
        md.append("")
    if "cartpole-masked" in tasks:
        t = "cartpole-masked"
        r = results[t]
        steps = r["train_steps"]
        md.append(f"## cartpole-masked: CartPole-v1, velocities masked, {steps} env steps, both arms tuned alike\n")
        md.append(
            "The target: carried model1 at least as good as window model1 on every seed, in at most 20 s of "
            "training per seed (runs one at a time).\n"
        )
        md.append(
            "| arm | seeds | greedy evaluation, mean of seed means [95% CI] | per seed | training s per seed (max) "
            "| chosen values |"
        )
        md.append("| --- | --- | --- | --- | --- | --- |")
        for arm in ("carried-tuned", "window-tuned"):
            c = r["configs"][arm]
            g = [s["mean"] for s in c["per_seed"]]
            times = [s["training_time_s"] for s in c["per_seed"]]
            chosen = parameters(work / t, arm)
            md.append(
                f"| {arm} | {len(g)} | {interval(g, 1)} | {', '.join(fmt(x, 1) for x in g)} | "
                f"{fmt(max(times), 1)} | {chosen} |"
            )
            for s in c["per_seed"]:
                rows.append([t, arm, s["seed"], "", fmt(s["mean"], 6), fmt(s["training_time_s"], 3)])
        k = next(c for c in r["comparisons"] if c["a"] == "carried-tuned" and c["b"] == "window-tuned")
        wins = sum(p["mean_difference"] >= 0 for p in k["per_seed"])
        lo, hi = k.get("mean_difference_welch_ci95_over_seeds") or (math.nan, math.nan)
        md.append(
            f"\ncarried-tuned minus window-tuned: {fmt(k['mean_difference'], 1)} [{fmt(lo, 1)}, {fmt(hi, 1)}] "
            f"(95% Welch CI), Welch p = {study_stats.pval(k['welch_t_over_seeds']['p_value'])}; carried at least "
            f"as good on {wins} of {len(k['per_seed'])} paired seeds.\n"
        )
    header = ["task", "arm", "training_seed", "mmer", "greedy_mean", "training_time_s"]
    study_stats.write_tables(out, md, [(header, rows)])


if __name__ == "__main__":
    main()
