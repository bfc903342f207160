#!/usr/bin/env python3
"""Tabulate a switching study with shifts A, B, A, B, A from exac compare's results.json: the one of
docs/studies/switching-cyclic/PLAN.md (phases placed by episodes, recovery in episodes; the default)
or of docs/studies/switching-steps/PLAN.md (phases placed by env steps, recovery in env steps).

usage: switching_cyclic.py [--unit episodes|steps] COMPARE OUT   (reads COMPARE/results.json and each
run's metrics.csv and eval_regime_b.json; writes OUT/table.md and OUT/table.csv)

Per run and shift, from its metrics.csv: the episodes of the new regime (--unit steps: the env steps
of those episodes) until the mean of its last 20 is at least 95% of L, the mean of the last 20
episodes before the first shift; a shift never recovered within its phase counts as the episodes
(env steps) its phase lasted (censored). R_A: the mean over the returns to A (regimes 2 and 4); R_B:
over the shifts to B (regimes 1 and 3). The tests are the plans': paired by seed, Holm within each
family.
"""
import argparse
import csv
import json
import math
import pathlib
import statistics
import sys

from scipy import stats

from study_stats import holm, num, t_interval

ARMS = ["switching", "fixed-bi", "fixed-uni"]
RETURNS_TO_A, SHIFTS_TO_B = (2, 4), (1, 3)
W = 20  # training episodes in the moving mean
PRIMARY = [("fixed-bi", "R_A"), ("fixed-bi", "eval_A")]
SECONDARY = [("fixed-bi", "R_B"), ("fixed-bi", "eval_B")] + \
    [("fixed-uni", m) for m in ("R_A", "eval_A", "R_B", "eval_B")]


def run_measures(metrics_csv, eval_a, eval_b, unit="episodes", window=W, share=0.95):
    """R_A, R_B, L, censored count, the recoveries (in `unit`) and env steps per regime, and the switches
    (training episode, the regime it played, the mode switched to) of one run (its metrics.csv)."""
    with open(metrics_csv, newline="") as f:
        rows = [(float(r["reward"]), int(float(r["regime"])), int(float(r["length"])), r["mode"])
                for r in csv.DictReader(f)]
    by_regime, lengths = {}, {}
    for reward, regime, length, _ in rows:
        by_regime.setdefault(regime, []).append(reward)
        lengths.setdefault(regime, []).append(length)
    steps = {regime: sum(x) for regime, x in lengths.items()}
    switches = [(i + 1, rows[i][1], rows[i][3]) for i in range(1, len(rows)) if rows[i][3] != rows[i - 1][3]]
    before = by_regime.get(0, [])
    level = statistics.fmean(before[-window:]) if len(before) >= window else math.nan
    recovery, censored = {}, 0
    for k in (1, 2, 3, 4):
        rewards = by_regime.get(k)
        if not rewards:
            continue
        r = None
        for j in range(window - 1, len(rewards)):
            if statistics.fmean(rewards[j - window + 1:j + 1]) >= share * level:
                r = j + 1
                break
        if r is None:
            r, censored = len(rewards), censored + 1
        recovery[k] = r if unit == "episodes" else sum(lengths[k][:r])

    def mean_of(regimes):
        values = [recovery[k] for k in regimes if k in recovery]
        return statistics.fmean(values) if len(values) == len(regimes) else math.nan

    return {"R_A": mean_of(RETURNS_TO_A), "R_B": mean_of(SHIFTS_TO_B), "L": level, "eval_A": eval_a,
            "eval_B": eval_b, "censored": censored, "recovery": recovery, "steps": steps, "switches": switches,
            "missing": [k for k in (1, 2, 3, 4) if k not in recovery]}


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--unit", choices=["episodes", "steps"], default="episodes",
                        help="what a recovery counts: the new regime's episodes or their env steps")
    parser.add_argument("compare")
    parser.add_argument("out")
    args = parser.parse_args(argv)
    compare, out, unit = pathlib.Path(args.compare), pathlib.Path(args.out), args.unit
    by_steps = unit == "steps"
    res = json.loads((compare / "results.json").read_text())
    runs = {}
    for arm in ARMS:
        runs[arm] = []
        for entry in res["configs"][arm]["per_seed"]:
            run = compare / "runs" / f"{arm}-seed{entry['seed']}"
            f = run / "eval_regime_b.json"
            eval_b = json.loads(f.read_text())["mean_reward"] if f.exists() else math.nan
            runs[arm].append(run_measures(run / "metrics.csv", entry["mean"], eval_b, unit))
        runs[arm + "_switches"] = res["configs"][arm].get("switches_per_100_episodes")
    if by_steps:
        title, script = "Switching through regime phases placed by env steps", "switching_steps"
        what = ("env steps of the new regime's episodes until the mean of its last 20 episodes is at least 95% "
                "of L, the mean of the last 20 episodes before the first shift; a shift never recovered counts "
                "its phase's env steps (censored)")
    else:
        title, script = "Switching through repeated, cyclic regime shifts", "switching_cyclic"
        what = ("episodes of the new regime until the mean of its last 20 is at least 95% of L, the mean of "
                "the last 20 episodes before the first shift; a shift never recovered counts its phase's "
                "episodes (censored)")
    plan = script.replace("_", "-")
    md = [f"# {title}", "",
          f"Written by tools/studies/switching_cyclic.py from `bash tools/studies/{script}.sh` "
          f"(docs/studies/{plan}/PLAN.md). Recovery: {what}. R_A: mean over the two returns to A; R_B: over "
          "the two shifts to B. Evaluation: greedy mean of 1000 unseen episodes in regime A and in regime B. "
          "Intervals: 95% t across seeds.", "",
          "| arm | seeds | R_A | R_B | eval A | eval B | censored shifts | shifts not reached | switches per 100 episodes |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]

    def mean_ci(x):
        x = [v for v in x if not math.isnan(v)]
        if len(x) < 2:
            return "n/a"
        m, lo, hi = t_interval(x)
        return f"{num(m)} [{num(lo)}, {num(hi)}]"

    for arm in ARMS:
        r = runs[arm]
        md.append(f"| {arm} | {len(r)} | {mean_ci([x['R_A'] for x in r])} | {mean_ci([x['R_B'] for x in r])} | "
                  f"{mean_ci([x['eval_A'] for x in r])} | {mean_ci([x['eval_B'] for x in r])} | "
                  f"{sum(x['censored'] for x in r)} | {sum(len(x['missing']) for x in r)} | "
                  f"{num(runs[arm + '_switches'], 2)} |")
    rows = []

    def family(name, members):
        raw, lines = [], []
        for other, measure in members:
            a = [x[measure] for x in runs["switching"]]
            b = [x[measure] for x in runs[other]]
            pairs = [(u, v) for u, v in zip(a, b) if not (math.isnan(u) or math.isnan(v))]
            d = [u - v for u, v in pairs]
            if len(d) >= 2 and statistics.pstdev(d) > 0:
                p = stats.ttest_rel([u for u, _ in pairs], [v for _, v in pairs]).pvalue
                ci = t_interval(d)[1:]
            else:
                p, ci = (1.0 if d else math.nan), (math.nan, math.nan)
            raw.append(p)
            lines.append((other, measure, len(d), statistics.fmean(d) if d else math.nan, ci, p))
        adjusted = holm([1.0 if math.isnan(p) else p for p in raw])
        md.extend(["", f"## {name} (paired by seed, Holm over {len(members)})", "",
                   "| switching against | measure | seed pairs | mean paired difference [95% CI] | paired t p | Holm p |",
                   "| --- | --- | --- | --- | --- | --- |"])
        for (other, measure, n, mean, ci, p), p_holm in zip(lines, adjusted):
            md.append(f"| {other} | {measure} | {n} | {num(mean)} [{num(ci[0])}, {num(ci[1])}] | {num(p, 4)} | "
                      f"{num(p_holm, 4)} |")
            rows.append([name, other, measure, n, mean, ci[0], ci[1], p, p_holm])

    family("Primary", PRIMARY)
    family("Secondary", SECONDARY)
    md.extend(["", "## Per run", "", "Env steps per regime: the steps of the training episodes that played it " +
               ("(descriptive)." if by_steps else "(added after the first runs were seen, descriptive)."), "",
               f"| arm | seed | L | recovery{' (env steps)' if by_steps else ''} at regimes 1, 2, 3, 4 | eval A | eval B | env steps in regimes 0-4 |",
               "| --- | --- | --- | --- | --- | --- | --- |"])
    for arm in ARMS:
        for entry, x in zip(res["configs"][arm]["per_seed"], runs[arm]):
            rec = ", ".join(num(x["recovery"].get(k), 0) for k in (1, 2, 3, 4))
            steps = ", ".join(str(x["steps"].get(k, 0)) for k in range(5))
            md.append(f"| {arm} | {entry['seed']} | {num(x['L'])} | {rec} | {num(x['eval_A'])} | {num(x['eval_B'])} | "
                      f"{steps} |")
    md.extend(["", "## When the switching runs switched", "",
               "Each switch as regime:mode (the regime the first episode in the new mode played; the regime is "
               "per environment, so near a shift episodes of two regimes interleave), in order.", "",
               "| seed | switches | per regime 0, 1, 2, 3, 4 | in order |", "| --- | --- | --- | --- |"])
    for entry, x in zip(res["configs"]["switching"]["per_seed"], runs["switching"]):
        sw = x["switches"]
        per = ", ".join(str(sum(1 for _, k, _ in sw if k == regime)) for regime in range(5))
        md.append(f"| {entry['seed']} | {len(sw)} | {per} | " + " ".join(f"{k}:{m}" for _, k, m in sw) + " |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(md) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["family", "against", "measure", "pairs", "mean_difference", "lo", "hi", "paired_p", "holm_p"])
        w.writerows(rows)


if __name__ == "__main__":
    main(sys.argv[1:])
