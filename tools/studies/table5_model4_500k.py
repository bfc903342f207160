#!/usr/bin/env python3
"""Tabulate Table 5 at 500 000 env steps with both arms tuned alike (docs/studies/table5-model4-500k/PLAN.md).

usage: table5_model4_500k.py WORK OUT STEPS   (reads WORK/steps-STEPS/compare/results.json and the tuned
configs in OUT/steps-STEPS; writes OUT/table.md and OUT/table.csv)

Primary: model4-tuned − baseline-tuned, Welch's t across seed means (exac compare's own comparison).
Secondary: model4-tuned − model4 and model4 − baseline-tuned, Welch's t across seed means, Holm-corrected
over the 2. The tables are table5_tuned.py's.
"""
import sys

import table5_tuned

STUDY = table5_tuned.Study(
    arms=["model4-tuned", "baseline-tuned", "model4"], primary=("model4-tuned", "baseline-tuned"),
    secondary=[("model4-tuned", "model4"), ("model4", "baseline-tuned")], tuned=["model4-tuned", "baseline-tuned"],
    title="Table 5 at 500 000 env steps with both arms tuned alike", script="table5_model4_500k",
    plan="docs/studies/table5-model4-500k/PLAN.md")

if __name__ == "__main__":
    table5_tuned.main(sys.argv[1:], STUDY)
