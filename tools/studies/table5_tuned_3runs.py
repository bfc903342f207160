#!/usr/bin/env python3
"""Tabulate the tuned Table 5 study with three runs per trial (docs/studies/table5-tuned-3runs/PLAN.md).

usage: table5_tuned_3runs.py WORK OUT BUDGET...   (as table5_tuned.py, whose arms, comparisons and tables it
keeps)
"""
import dataclasses
import sys

import table5_tuned

STUDY = dataclasses.replace(table5_tuned.STUDY,
                            title="Table 5 with both arms tuned alike, three training runs per trial",
                            script="table5_tuned_3runs", plan="docs/studies/table5-tuned-3runs/PLAN.md")

if __name__ == "__main__":
    table5_tuned.main(sys.argv[1:], STUDY)
