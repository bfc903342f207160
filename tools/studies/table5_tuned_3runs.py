#!/usr/bin/env python3
"""Tabulate the tuned Table 5 study with three runs per trial (docs/studies/table5-tuned-3runs/PLAN.md).

usage: table5_tuned_3runs.py WORK OUT BUDGET...   (as table5_tuned.py, whose arms, comparisons and tables it
keeps)
"""
import pathlib
import sys

import table5_tuned
from table5_tuned import ARMS, PRIMARY, SECONDARY, tuned_configs  # noqa: F401 (read by summarize)

TITLE = "Table 5 with both arms tuned alike, three training runs per trial"
SCRIPT = "table5_tuned_3runs"
PLAN = "docs/studies/table5-tuned-3runs/PLAN.md"

if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(f"usage: {SCRIPT}.py WORK OUT BUDGET...")
    table5_tuned.summarize(pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3:],
                           sys.modules[__name__])
