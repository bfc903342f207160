#!/usr/bin/env python3
"""Tabulate the A2C-at-500k study (docs/studies/table5-a2c-500k/PLAN.md) from exac compare's results.json.

usage: table5_a2c.py WORK OUT STEPS   (reads WORK/steps-STEPS/compare/results.json and the tuned configs in
OUT/steps-STEPS; writes OUT/table.md and OUT/table.csv)

Primary: model4 − baseline-tuned, Welch's t across seed means (exac compare's own comparison). Secondary:
baseline-tuned − baseline, baseline-tuned − baseline-tuned100k and model4 − baseline, Welch's t across seed
means, Holm-corrected over the 3. The tables are table5_tuned.py's.
"""
import sys

import table5_tuned

STUDY = table5_tuned.Study(
    arms=["model4", "baseline-tuned", "baseline-tuned100k", "baseline"], primary=("model4", "baseline-tuned"),
    secondary=[("baseline-tuned", "baseline"), ("baseline-tuned", "baseline-tuned100k"), ("model4", "baseline")],
    tuned=["baseline-tuned", "baseline-tuned100k"], title="The paper's A2C baseline tuned for 500 000 env steps",
    script="table5_a2c", plan="docs/studies/table5-a2c-500k/PLAN.md")

if __name__ == "__main__":
    table5_tuned.main(sys.argv[1:], STUDY)
