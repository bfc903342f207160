#!/usr/bin/env python3
"""Tabulate the switching-returns study (docs/studies/switching-returns/PLAN.md) from its paths.csv.

usage: switching_returns.py PATHS_CSV OUT_MD [COMMAND]   (COMMAND: the study's command, as the table names it;
default bash tools/studies/switching_returns.sh. The plan is PLAN.md beside OUT_MD.)

Boundaries 1 and 3 end a phase of A (the shifts to B), 2 and 4 a phase of B (the returns to A). Primary:
at the returns to A, the inactive path's greedy mean in A minus the active path's, averaged over the two
returns of each run, then across runs: its mean with a 95% t interval and the one-sample t-test of 0.
"""
import csv
import os
import statistics
import sys

from scipy import stats

from study_stats import num, pval, t_interval

RETURNS, SHIFTS_TO_B = (2, 4), (1, 3)


def paths(row):
    """(active, inactive) scores in A and in B of one row."""
    act = row["active"]
    other = "uni" if act == "bi" else "bi"
    return {"a": (float(row[f"{act}_a"]), float(row[f"{other}_a"])),
            "b": (float(row[f"{act}_b"]), float(row[f"{other}_b"]))}


def main(argv):
    if len(argv) not in (2, 3):
        sys.exit("usage: switching_returns.py PATHS_CSV OUT_MD [COMMAND]")
    command = argv[2] if len(argv) == 3 else "bash tools/studies/switching_returns.sh"
    plan = os.path.join(os.path.dirname(argv[1]), "PLAN.md")
    rows = list(csv.DictReader(open(argv[0])))
    runs = sorted({r["run"] for r in rows})
    per_run = []
    for run in runs:
        rs = {int(r["boundary"]): r for r in rows if r["run"] == run}
        diffs = [paths(rs[k])["a"][1] - paths(rs[k])["a"][0] for k in RETURNS]
        per_run.append(statistics.fmean(diffs))
    m, lo, hi = t_interval(per_run)
    p = stats.ttest_1samp(per_run, 0.0).pvalue if len(set(per_run)) > 1 else float("nan")

    md = ["# Both paths at every phase boundary", "",
          f"Written by tools/studies/switching_returns.py from the runs of `{command}` "
          f"({plan}). Each snapshot exported in each path and evaluated greedily "
          "on the same unseen episodes in regime A and in regime B (the push reversed). Boundaries 1 and 3 end a "
          "phase of A (shifts to B), 2 and 4 a phase of B (returns to A). Active: the path of the run's last "
          "episode before the snapshot.", "",
          f"Primary, at the returns to A: inactive minus active path in A, the mean over each run's two returns, "
          f"over {len(per_run)} runs: {num(m)} [{num(lo)}, {num(hi)}], one-sample t p {pval(p)}.", ""]
    for label, ks, regime in (("returns to A", RETURNS, "a"), ("shifts to B", SHIFTS_TO_B, "b")):
        act = [paths(r)[regime][0] for r in rows if int(r["boundary"]) in ks]
        ina = [paths(r)[regime][1] for r in rows if int(r["boundary"]) in ks]
        keep = [paths(r)["a"][1] for r in rows if int(r["boundary"]) in ks]
        md.append(f"- At the {label} ({len(act)}): in regime {regime.upper()} the active path {num(statistics.fmean(act))} "
                  f"and the inactive {num(statistics.fmean(ina))} on average; the inactive path plays A at 475 or "
                  f"more at {sum(x >= 475 for x in keep)} of them.")
    md += ["", "| run | boundary | env steps | active | bi in A | uni in A | bi in B | uni in B |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(rows, key=lambda r: (r["run"], int(r["boundary"]))):
        md.append(f"| {r['run']} | {r['boundary']} | {r['env_steps']} | {r['active']} | {r['bi_a']} | {r['uni_a']} | "
                  f"{r['bi_b']} | {r['uni_b']} |")
    with open(argv[1], "w") as f:
        f.write("\n".join(md) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
