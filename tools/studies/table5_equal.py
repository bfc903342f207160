#!/usr/bin/env python3
"""Tabulate the Table 5 rerun (docs/studies/table5-equal/PLAN.md) from exac compare's results.json.

usage: table5_equal.py WORK OUT PART...   (reads WORK/PART/results.json and, where present,
WORK/PART/runs/*/critic.json; writes OUT/table.md, OUT/table.csv and OUT/critic.csv)

The primary analysis is the plan's: Welch's t across seed means of model4 against each baseline at
each budget, Holm-corrected over those comparisons here (exac compare corrects within one budget).
"""
import csv
import json
import math
import pathlib
import sys

from study_stats import (ARM_COLUMNS, ARM_TABLE, arm_row, arm_row_md, holm, num as fmt, pval as fmt_p, t_interval,
                         write_tables)

ARMS = ["model4", "baseline", "baseline-ppo"]


def main(argv):
    if len(argv) < 3:
        sys.exit("usage: table5_equal.py WORK OUT PART...")
    work, out, parts = pathlib.Path(argv[0]), pathlib.Path(argv[1]), argv[2:]
    rows, comparisons, critic_rows = [], [], []
    for part in parts:
        res = json.loads((work / part / "results.json").read_text())
        steps = res["train_steps"]
        rows += [arm_row(steps, arm, res["configs"][arm]) for arm in ARMS]
        for comp in res["comparisons"]:
            lo, hi = comp["mean_difference_welch_ci95_over_seeds"]
            pi_lo, pi_hi = comp["probability_of_improvement_over_seeds_ci95"]
            comparisons.append({"steps": steps, "a": comp["a"], "b": comp["b"], "diff": comp["mean_difference"],
                                "lo": lo, "hi": hi, "p": comp["welch_t_over_seeds"]["p_value"],
                                "pi": comp["probability_of_improvement_over_seeds"], "pi_lo": pi_lo,
                                "pi_hi": pi_hi})
        for f in sorted((work / part / "runs").glob("*-seed*/critic.json")):
            run = f.parent.name
            arm, seed = run.rsplit("-seed", 1)
            mc = json.loads(f.read_text())["value"]["monte_carlo"]
            critic_rows.append([steps, arm, int(seed), mc["steps"], mc["episodes"], mc["terminated_episodes"],
                                mc["r_squared"], mc["rmse"], mc["constant_rmse"], mc["correlation"],
                                mc["mean_return"], mc["mean_value"]])
    adjusted = holm([c["p"] for c in comparisons])
    for c, p in zip(comparisons, adjusted):
        c["p_holm"] = p

    md = ["# Table 5 at equal env steps, with a controlled arm", "",
          "Written by tools/studies/table5_equal.py from the runs of `bash tools/studies/table5_equal.sh` "
          "(docs/studies/table5-equal/PLAN.md). ChallengingCartPole-v1; greedy evaluation of each final "
          "model on 1000 unseen episodes. Intervals: 95% Student's t across seed means; IQM with exac "
          "compare's bootstrap interval.", "",
          *ARM_TABLE, *map(arm_row_md, rows)]
    md += ["", f"Primary comparisons (the plan's): Welch's t across seed means, Holm-corrected over all "
           f"{len(comparisons)}.", "",
           "| env steps | comparison | difference [95% Welch CI] | Welch p | Holm p | P(a > b) [95% CI] |",
           "| --- | --- | --- | --- | --- | --- |"]
    for c in comparisons:
        md.append(f"| {c['steps']} | {c['a']} − {c['b']} | {fmt(c['diff'])} [{fmt(c['lo'])}, {fmt(c['hi'])}] | "
                  f"{fmt_p(c['p'])} | {fmt_p(c['p_holm'])} | {c['pi']:.2f} [{c['pi_lo']:.2f}, {c['pi_hi']:.2f}] |")
    if critic_rows:
        md += ["", "The critics on Monte-Carlo returns (`exac evaluate --values --episodes 20 --seed 2000000 "
               "--env.max_episode_steps 5000`): R² against the constant predictor, per seed.", "",
               "| env steps | arm | mean R² [95% CI] | seeds above 0 | per seed R² | per seed RMSE (constant's) |",
               "| --- | --- | --- | --- | --- | --- |"]
        for steps in sorted({r[0] for r in critic_rows}):
            for arm in ARMS:
                rs = [r for r in critic_rows if r[0] == steps and r[1] == arm]
                if not rs:
                    continue
                r2 = [r[6] for r in rs if r[6] is not None and not math.isnan(r[6])]
                m, lo, hi = t_interval(r2) if r2 else (math.nan,) * 3
                md.append(f"| {steps} | {arm} | {fmt(m, 3)} [{fmt(lo, 3)}, {fmt(hi, 3)}] | "
                          f"{sum(x > 0 for x in r2)} of {len(rs)} | "
                          + ", ".join(fmt(r[6], 3) for r in rs) + " | "
                          + ", ".join(f"{fmt(r[7], 2)} ({fmt(r[8], 2)})" for r in rs) + " |")
    write_tables(out, md, [(ARM_COLUMNS, rows),
                           (["env_steps", "a", "b", "difference", "lo", "hi", "welch_p", "holm_p", "p_improvement",
                             "p_improvement_lo", "p_improvement_hi"],
                            [[c["steps"], c["a"], c["b"], c["diff"], c["lo"], c["hi"], c["p"], c["p_holm"], c["pi"],
                              c["pi_lo"], c["pi_hi"]] for c in comparisons])])
    with open(out / "critic.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["env_steps", "arm", "seed", "steps", "episodes", "terminated_episodes", "r_squared", "rmse",
                    "constant_rmse", "correlation", "mean_return", "mean_value"])
        w.writerows(critic_rows)


if __name__ == "__main__":
    main(sys.argv[1:])
