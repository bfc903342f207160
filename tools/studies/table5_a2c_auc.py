#!/usr/bin/env python3
"""Tabulate the A2C-at-500k search scored by how soon it learns (docs/studies/table5-a2c-auc/PLAN.md).

usage: table5_a2c_auc.py WORK OUT STEPS   (reads WORK/steps-STEPS/compare/results.json and the tuned configs
in OUT/steps-STEPS; writes OUT/table.md and OUT/table.csv)

Primary: baseline-auc-tuned − baseline-tuned, Welch's t across seed means (exac compare's own comparison).
Secondary: each tuned arm − the shipped baseline, Welch's t across seed means, Holm-corrected over the 2.
The tables are table5_tuned.py's.
"""
import sys

import table5_tuned

STUDY = table5_tuned.Study(
    arms=["baseline-auc-tuned", "baseline-tuned", "baseline"], primary=("baseline-auc-tuned", "baseline-tuned"),
    secondary=[("baseline-auc-tuned", "baseline"), ("baseline-tuned", "baseline")],
    tuned=["baseline-auc-tuned", "baseline-tuned"],
    title="The paper's A2C baseline tuned for 500 000 env steps by how soon it learns",
    script="table5_a2c_auc", plan="docs/studies/table5-a2c-auc/PLAN.md")

if __name__ == "__main__":
    table5_tuned.main(sys.argv[1:], STUDY)
