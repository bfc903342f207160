#!/usr/bin/env python3
"""Tabulate the A2C-at-500k study (docs/studies/table5-a2c-500k/PLAN.md) from exac compare's results.json.

usage: table5_a2c.py WORK OUT STEPS   (reads WORK/steps-STEPS/compare/results.json and the tuned configs in
OUT/steps-STEPS; writes OUT/table.md and OUT/table.csv)

Primary: model4 − baseline-tuned, Welch's t across seed means (exac compare's own comparison). Secondary:
baseline-tuned − baseline, baseline-tuned − baseline-tuned100k and model4 − baseline, Welch's t across seed
means, Holm-corrected over the 3. The tables are table5_tuned.py's.
"""
import pathlib
import sys

import table5_tuned

ARMS = ["model4", "baseline-tuned", "baseline-tuned100k", "baseline"]
PRIMARY = ("model4", "baseline-tuned")
SECONDARY = [("baseline-tuned", "baseline"), ("baseline-tuned", "baseline-tuned100k"), ("model4", "baseline")]
TITLE = "The paper's A2C baseline tuned for 500 000 env steps"
SCRIPT = "table5_a2c"
PLAN = "docs/studies/table5-a2c-500k/PLAN.md"


def tuned_configs(out, budget):
    """(arm, path) of each tuned config."""
    return [(arm, out / f"steps-{budget}" / f"{arm}.toml") for arm in ("baseline-tuned", "baseline-tuned100k")]


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: table5_a2c.py WORK OUT STEPS")
    table5_tuned.summarize(pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3:],
                           sys.modules[__name__])
