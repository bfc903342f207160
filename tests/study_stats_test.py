#!/usr/bin/env python3
"""tools/studies/study_stats.py: Welch's interval recomputed from two arms' t intervals (for the study
tables whose runs a checkout lacks) is the interval of the seed means themselves, and both are SciPy's.

usage: study_stats_test.py SOURCE_DIR
"""
import math
import pathlib
import sys

import numpy as np
from scipy import stats

sys.path.insert(0, str(pathlib.Path(sys.argv[1]) / "tools" / "studies"))
from study_stats import t_interval, welch, welch_from_t_intervals  # noqa: E402

rng = np.random.default_rng(20261225)
failures = []
cases = [(rng.normal(0, 1, 10), rng.normal(0.5, 3, 10)), (rng.normal(400, 60, 20), rng.normal(250, 90, 7)),
         (rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 5)), (np.full(10, 500.0), rng.normal(300, 50, 10)),
         (np.full(4, 2.0), np.full(6, 1.0))]
for k, (x, y) in enumerate(cases):
    x, y = [float(v) for v in x], [float(v) for v in y]
    d, lo, hi, p = welch(x, y)
    arms = [(*t_interval(s), len(s)) for s in (x, y)]
    got = welch_from_t_intervals(*arms)
    for what, g, w in (("low", got[0], lo), ("high", got[1], hi)):
        if not math.isclose(g, w, rel_tol=1e-9, abs_tol=1e-9):
            failures.append(f"case {k}: from the t intervals, {what} {g}; from the samples, {w}")
    if np.var(x) + np.var(y) > 0:
        r = stats.ttest_ind(x, y, equal_var=False)
        if not math.isclose(p, r.pvalue, rel_tol=1e-12):
            failures.append(f"case {k}: welch p {p}, scipy {r.pvalue}")
        if (lo > 0 or hi < 0) != (p < 0.05):
            failures.append(f"case {k}: the interval [{lo}, {hi}] and p {p} disagree about 0")
for f in failures:
    print("FAIL:", f)
print(f"study_stats_test.py: {len(cases)} pairs, {len(failures)} failures")
sys.exit(1 if failures else 0)
