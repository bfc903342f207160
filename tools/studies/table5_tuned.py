#!/usr/bin/env python3
"""Tabulate the tuned Table 5 study (docs/studies/table5-tuned/PLAN.md) from exac compare's results.json.

usage: table5_tuned.py WORK OUT BUDGET...   (reads WORK/steps-BUDGET/compare/results.json and
OUT/steps-BUDGET/ARM-tuned.toml; writes OUT/table.md and OUT/table.csv)

Primary: model4-tuned − baseline-tuned at each budget, Welch's t across seed means (exac compare's own
comparison), Holm-corrected over the budgets. Secondary: at each budget model4 − baseline as shipped,
baseline-tuned − baseline and model4-tuned − model4, Welch's t across seed means, Holm-corrected over all.
"""
import dataclasses
import json
import math
import pathlib
import sys
import tomllib

from study_stats import (ARM_COLUMNS, ARM_TABLE, arm_row, arm_row_md, holm, num as fmt, pval as fmt_p, welch,
                         write_tables)

TUNED_KEYS = ["lr", "n_steps", "gae_lambda", "entropy_coef", "normalize_rewards"]


@dataclasses.dataclass(frozen=True)
class Study:
    """What a tuned Table 5 study tabulates: its arms (exac compare's config names), the primary and the
    secondary comparisons (a, b), the tuned arms (each read from OUT/steps-N/ARM.toml), and how its table
    names itself."""
    arms: list
    primary: tuple
    secondary: list
    tuned: list
    title: str
    script: str  # tools/studies/SCRIPT.sh made the runs
    plan: str


STUDY = Study(arms=["model4-tuned", "baseline-tuned", "model4", "baseline"],
              primary=("model4-tuned", "baseline-tuned"),
              secondary=[("model4", "baseline"), ("baseline-tuned", "baseline"), ("model4-tuned", "model4")],
              tuned=["model4-tuned", "baseline-tuned"], title="Table 5 with both arms tuned alike",
              script="table5_tuned", plan="docs/studies/table5-tuned/PLAN.md")


def main(argv, study=STUDY):
    if len(argv) < 3:
        sys.exit(f"usage: {study.script}.py WORK OUT BUDGET...")
    summarize(pathlib.Path(argv[0]), pathlib.Path(argv[1]), argv[2:], study)


def summarize(work, out, budgets, study):
    """The study's table.md and table.csv."""
    rows, primary, secondary, tuned = [], [], [], []
    for budget in budgets:
        res = json.loads((work / f"steps-{budget}" / "compare" / "results.json").read_text())
        steps = res["train_steps"]
        seed_means = {arm: [s["mean"] for s in res["configs"][arm]["per_seed"]] for arm in study.arms}
        rows += [arm_row(steps, arm, res["configs"][arm]) for arm in study.arms]
        c = next(c for c in res["comparisons"] if (c["a"], c["b"]) == study.primary)
        lo, hi = c["mean_difference_welch_ci95_over_seeds"] or (math.nan, math.nan)
        pi_lo, pi_hi = c["probability_of_improvement_over_seeds_ci95"] or (math.nan, math.nan)
        primary.append([steps, *study.primary, c["mean_difference"], lo, hi, c["welch_t_over_seeds"]["p_value"],
                        c["probability_of_improvement_over_seeds"], pi_lo, pi_hi])
        secondary += [[steps, a, b, *welch(seed_means[a], seed_means[b])] for a, b in study.secondary]
        for arm in study.tuned:
            train = tomllib.loads((out / f"steps-{budget}" / f"{arm}.toml").read_text())["train"]
            tuned.append([steps, arm, *(train[k] for k in TUNED_KEYS)])
    for r, p in zip(primary, holm([r[6] for r in primary])):
        r.insert(7, p)
    for r, p in zip(secondary, holm([r[6] for r in secondary])):
        r.append(p)

    md = [f"# {study.title}", "",
          f"Written by tools/studies/{study.script}.py from the runs of `bash tools/studies/{study.script}.sh` "
          f"({study.plan}). ChallengingCartPole-v1; greedy evaluation of each final model "
          "on 1000 unseen episodes. Intervals: 95% Student's t across seed means; IQM with exac compare's "
          "bootstrap interval.", "",
          *ARM_TABLE, *map(arm_row_md, rows)]
    over = f"Holm-corrected over the {len(primary)} budgets" if len(primary) > 1 else "one comparison (Holm p = p)"
    md += ["", f"Primary (the plan's): Welch's t across seed means, {over}.",
           "", "| env steps | comparison | difference [95% Welch CI] | Welch p | Holm p | P(a > b) [95% CI] |",
           "| --- | --- | --- | --- | --- | --- |"]
    for steps, a, b, d, lo, hi, p, ph, pi, pi_lo, pi_hi in primary:
        md.append(f"| {steps} | {a} − {b} | {fmt(d)} [{fmt(lo)}, {fmt(hi)}] | {fmt_p(p)} | {fmt_p(ph)} | "
                  f"{pi:.2f} [{pi_lo:.2f}, {pi_hi:.2f}] |")
    md += ["", f"Secondary: Welch's t across seed means, Holm-corrected over the {len(secondary)}.", "",
           "| env steps | comparison | difference [95% Welch CI] | Welch p | Holm p |",
           "| --- | --- | --- | --- | --- |"]
    for steps, a, b, d, lo, hi, p, ph in secondary:
        md.append(f"| {steps} | {a} − {b} | {fmt(d)} [{fmt(lo)}, {fmt(hi)}] | {fmt_p(p)} | {fmt_p(ph)} |")
    md += ["", "The tuned values (each search's best trial; steps-N/tune-ARM.md lists every trial):", "",
           "| env steps | arm | " + " | ".join(TUNED_KEYS) + " |", "| --- | --- |" + " --- |" * len(TUNED_KEYS)]
    for steps, arm, *values in tuned:
        md.append(f"| {steps} | {arm} | " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v).lower()
                                                      for v in values) + " |")
    write_tables(out, md, [(ARM_COLUMNS, rows),
                           (["env_steps", "a", "b", "difference", "lo", "hi", "welch_p", "holm_p"],
                            [r[:8] for r in primary] + secondary),
                           (["env_steps", "arm", *TUNED_KEYS], tuned)])


if __name__ == "__main__":
    main(sys.argv[1:])
