#!/usr/bin/env python3
"""Tabulate issue #29's targets from exac compare's results.json (tools/studies/memory_targets.sh).

usage: memory_targets.py WORK OUT TASK...   (reads WORK/TASK/results.json, writes OUT/table.md and OUT/table.csv)

MMER, POPGym's "maximum mean episodic reward", is computed here from each run's training episodes as
POPGym's baselines measure it (popgym/baselines/ppo.py runs RLlib's PPO, which reports
episode_reward_mean once per iteration of train_batch_size = 1024 x 4 workers x 16 envs = 65 536
env steps, over that iteration's finished episodes, topped up to RLlib's smoothing window of 100
from the ones before): the mean return of the training episodes that end in each complete block of
65 536 env steps (at least the last 100 episodes), and its maximum over the run. Training episodes
sample their actions; the greedy evaluation of the final model is reported beside it.
"""
import csv
import json
import math
import pathlib
import statistics
import sys

import study_stats

BLOCK = 65536
SMOOTHING = 100
# POPGym's GRU after 15 M env steps (Morad et al., ICLR 2023), the values issue #29 quotes.
POPGYM_GRU = {
    "repeatfirst-easy": 1.00,
    "repeatfirst-medium": 1.00,
    "repeatprevious-easy": 1.00,
    "countrecall-easy": 0.18,
    "positiononly-easy": 1.00,
    "noisypositiononly-medium": 0.64,
}
# Variants tried after seeing the planned runs' results (tools/studies/memory_targets.sh), each with the
# task whose target it is measured against.
EXPLORATORY = {"repeatfirst-medium-whole": "repeatfirst-medium", "cartpole-masked-scaled": "cartpole-masked"}
# A uniformly random agent's expected return (docs/memory_tasks.md, "Chance level").
CHANCE = {"repeatfirst-medium": -0.5, "countrecall-easy": -12 / 13}


def mmer(env_steps, rewards):
    """Max over complete 65 536-step blocks of the mean training return (RLlib's smoothing)."""
    if not env_steps:
        return math.nan
    blocks = int(env_steps[-1] // BLOCK)
    best = -math.inf
    end = 0  # episodes[:end] finished by the end of the current block
    for k in range(1, blocks + 1):
        start = end
        while end < len(env_steps) and env_steps[end] <= k * BLOCK:
            end += 1
        first = min(start, max(0, end - SMOOTHING))
        if end > first:
            best = max(best, statistics.fmean(rewards[first:end]))
    return best if best > -math.inf else math.nan


def t_interval(xs):
    return study_stats.t_interval(xs, min_n=3)


def fmt(x, digits=3):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def interval(xs, digits=3):
    m, lo, hi = t_interval(xs)
    return f"{fmt(m, digits)} [{fmt(lo, digits)}, {fmt(hi, digits)}]"


def main():
    work, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    tasks = sys.argv[3:]
    results = {t: json.loads((work / t / "results.json").read_text()) for t in tasks}
    md, rows = [], []
    md.append("# Issue #29's targets: the carried GRU on POPGym's tasks\n")
    md.append(
        "Written by tools/studies/memory_targets.py from exac compare's results.json of each task "
        "(runs/studies/memory-targets/TASK/, made by tools/studies/memory_targets.sh). Every arm trains by PPO with model1's shipped "
        "hyperparameters (tools/studies/configs/memory-tasks/); POPGym's previous-action feature is off. "
        "MMER: the best mean return of the training episodes (actions sampled) over 65 536-step blocks, "
        "as POPGym's RLlib runs report it; the greedy evaluation is of each run's final model on 100 "
        "unseen episodes. Intervals: 95% Student's t across seeds.\n"
    )
    md.append("## MMER against POPGym's GRU\n")
    md.append(
        "POPGym's GRU: its MMER after 15 M env steps with the previous action observed (the values the "
        "issue quotes, two decimals). exac: within the budget named, without the previous action. "
        "Met: exac's mean MMER over seeds, rounded to two decimals as POPGym prints it, is at least "
        "POPGym's.\n"
    )
    md.append(
        "| task | env steps per run | seeds | POPGym GRU MMER | exac carried MMER, mean [95% CI] | "
        "per seed | seeds at or above | met | greedy evaluation, mean of seed means [95% CI] |"
    )
    md.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for t in tasks:
        base = EXPLORATORY.get(t, t)
        if base not in POPGYM_GRU or "carried" not in results[t]["configs"]:
            continue
        r = results[t]
        runs = r["configs"]["carried"]["per_seed"]
        m = [mmer(s["training_env_steps"], s["training_rewards"]) for s in runs]
        g = [s["mean"] for s in runs]
        target = POPGYM_GRU[base]
        met = round(statistics.fmean(m), 2) >= target
        at = sum(round(x, 2) >= target for x in m)
        label = f"{t} (exploratory)" if t in EXPLORATORY else t
        md.append(
            f"| {label} | {r['train_steps']} | {len(runs)} | {target:.2f} | {interval(m)} | "
            f"{', '.join(fmt(x) for x in m)} | {at} of {len(runs)} | {'yes' if met else 'no'} | {interval(g)} |"
        )
        for s, x in zip(runs, m):
            rows.append([t, "carried", s["seed"], fmt(x, 6), fmt(s["mean"], 6), fmt(s["training_time_s"], 3)])
    md.append("")
    memory = [t for t in tasks if t in CHANCE]
    if memory:
        md.append("## Memory past the window\n")
        md.append(
            "Every arm with the same PPO hyperparameters (carried: model1 carrying its state, BPTT 128; "
            "window: model1 over the last 8 observations; model3: the BiGRU over 8; framestack: an MLP on "
            "8 stacked observations). Chance: a uniformly random agent's expected return. The tests are "
            "exac compare's, across seed means, Holm-corrected over that task's comparisons.\n"
        )
        md.append(
            "| task | arm | greedy evaluation, mean of seed means [95% CI] | IQM [95% bootstrap CI] | "
            "per seed | chance | carried minus arm [95% CI] | Welch p (Holm) | P(carried > arm) [95% CI] |"
        )
        md.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for t in memory:
            r = results[t]
            comps = {c["b"]: c for c in r["comparisons"] if c["a"] == "carried"}
            for arm, c in r["configs"].items():
                g = [s["mean"] for s in c["per_seed"]]
                iq = c.get("iqm_of_seed_means_ci95") or [math.nan, math.nan]
                cells = ["", "", ""]
                if arm in comps:
                    k = comps[arm]
                    d = k.get("mean_difference_ci95_over_seeds") or [math.nan, math.nan]
                    w = k["welch_t_over_seeds"]
                    pi = k.get("probability_of_improvement_over_seeds_ci95") or [math.nan, math.nan]
                    cells = [
                        f"{fmt(k['mean_difference'])} [{fmt(d[0])}, {fmt(d[1])}]",
                        f"{w['p_value']:.2g} ({w.get('p_value_holm', w['p_value']):.2g})",
                        f"{fmt(k['probability_of_improvement_over_seeds'], 2)} [{fmt(pi[0], 2)}, {fmt(pi[1], 2)}]",
                    ]
                md.append(
                    f"| {t} | {arm} | {interval(g)} | {fmt(c['iqm_of_seed_means'])} [{fmt(iq[0])}, {fmt(iq[1])}] | "
                    f"{', '.join(fmt(x) for x in g)} | {fmt(CHANCE[t])} | " + " | ".join(cells) + " |"
                )
                if arm != "carried":
                    for s in c["per_seed"]:
                        rows.append([t, arm, s["seed"], "", fmt(s["mean"], 6), fmt(s["training_time_s"], 3)])
        md.append("")
    for t in [t for t in tasks if t.startswith("cartpole-masked")]:
        r = results[t]
        note = " (exploratory: both arms with train.normalize_rewards = true)" if t in EXPLORATORY else ""
        md.append(f"## {t}: CartPole-v1, velocities masked, {r['train_steps']} env steps{note}\n")
        md.append("| arm | greedy evaluation per seed | mean of seed means [95% CI] | training time per seed (s) |")
        md.append("| --- | --- | --- | --- |")
        for arm, c in r["configs"].items():
            g = [s["mean"] for s in c["per_seed"]]
            times = [s["training_time_s"] for s in c["per_seed"]]
            md.append(
                f"| {arm} | {', '.join(fmt(x, 1) for x in g)} | {interval(g, 1)} | "
                f"{', '.join(fmt(x, 1) for x in times)} |"
            )
            for s in c["per_seed"]:
                rows.append([t, arm, s["seed"], "", fmt(s["mean"], 6), fmt(s["training_time_s"], 3)])
        comps = [c for c in r["comparisons"] if c["a"] == "carried" and c["b"] == "window"]
        if comps:
            k = comps[0]
            wins = sum(p["mean_difference"] >= 0 for p in k["per_seed"])
            d = k.get("mean_difference_ci95_over_seeds") or [math.nan, math.nan]
            md.append(
                f"\ncarried minus window: {fmt(k['mean_difference'], 1)} [{fmt(d[0], 1)}, {fmt(d[1], 1)}]"
                f" (95% bootstrap across seeds), Welch p = {k['welch_t_over_seeds']['p_value']:.2g}"
                + f"; carried at least as good on {wins} of {len(k['per_seed'])} paired seeds"
                + ".\n"
            )
    (out / "table.md").write_text("\n".join(md) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "arm", "training_seed", "mmer", "greedy_mean", "training_time_s"])
        w.writerows(rows)


if __name__ == "__main__":
    main()
