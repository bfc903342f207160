#!/usr/bin/env python3
"""Tabulate the memory study (docs/studies/memory-tasks/PLAN.md) from exac compare's results.json.

usage: memory_tasks.py WORK OUT   (reads WORK/TASK/results.json of every task that has run, or where a
checkout lacks a task's runs, its rows of the tables written before; writes OUT/table.md and OUT/table.csv)

The analysis is the plan's. Primary family: carried against window on each of the three tasks
(Welch's t across seed means, Holm over the 3). Secondary family: carried against model3 and
framestack on each task and against each window length of the ablation, Holm within it. A family
whose comparisons have not all run is corrected with the missing p-values set to 1: Holm's adjusted
p-values never fall as a raw p-value rises, so these are upper bounds of the final ones. The Pendulum
part (the plan's amendment of 2026-12-18 18:45) has families of its own: carried against window
alone, and carried against model3 and framestack under Holm over the 2.

The interval beside Welch's p is Welch's (exac compare's mean_difference_welch_ci95_over_seeds). A task
read from the earlier tables keeps every number as they hold it: the arms' statistics at full precision
(OUT/table.csv), the per-seed means as OUT/table.md prints them, and the comparisons from exac compare's
OUT/TASK/table.csv at full precision; where that table predates Welch's interval, it is recomputed from the
two arms' t intervals (study_stats.welch_from_t_intervals). The table names the tasks read so.
"""
import csv
import json
import math
import pathlib
import sys

from study_stats import holm, num, pval, welch_from_t_intervals

TASKS = ["repeatfirst-medium", "countrecall-easy", "cartpole-masked"]
ABLATION_TASKS = ["repeatfirst-medium", "cartpole-masked"]
WINDOWS = [1, 2, 4, 16, 32]
TARGET = "cartpole-masked-100k"  # #29's target, reported beside the families, in neither
PENDULUM = "pendulum-novel"
CHANCE = {"repeatfirst-medium": -0.5, "countrecall-easy": -12 / 13}
PRIMARY = [(t, "window") for t in TASKS]
SECONDARY = [(t, b) for t in TASKS for b in ("model3", "framestack")] + \
    [(t, f"window-{w}") for t in ABLATION_TASKS for w in WINDOWS]
PENDULUM_PRIMARY = [(PENDULUM, "window")]
PENDULUM_SECONDARY = [(PENDULUM, "model3"), (PENDULUM, "framestack")]


def from_earlier_tables(out: pathlib.Path, task: str):
    """The parts of a task's results.json that this script reads, from the tables it wrote before (OUT/table.csv
    and the per-seed means of OUT/table.md, as printed) and exac compare's OUT/TASK/table.csv (the
    comparisons, at full precision); None where the task is not in them."""
    study_csv, study_md, compare_csv = out / "table.csv", out / "table.md", out / task / "table.csv"
    if not (study_csv.exists() and study_md.exists() and compare_csv.exists()):
        return None
    configs, steps = {}, None
    value = lambda x: float(x) if x else None  # an empty cell: an interval this table wrote as n/a
    pair = lambda lo, hi: None if lo == hi == "" else [float(lo), float(hi)]
    for r in csv.reader(open(study_csv, newline="")):
        if len(r) == 10 and r[0] == task:
            steps = int(r[1])
            configs[r[2]] = {"mean": float(r[4]), "mean_of_seed_means_ci95": pair(r[5], r[6]),
                             "iqm_of_seed_means": value(r[7]), "iqm_of_seed_means_ci95": pair(r[8], r[9])}
    if not configs:
        return None
    for line in study_md.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 8 and cells[0] == task and cells[2] in configs:
            configs[cells[2]]["per_seed"] = [{"mean": float(x)} for x in cells[6].split(",")]
    rows = list(csv.reader(open(compare_csv, newline="")))
    first = rows[0][1]
    scalar = {r[0]: float(r[1]) for r in rows[1:] if len(r) == 2 and r[1] != ""}
    comparisons = []
    for b in configs:
        pre = f"{first}_vs_{b}_"
        if pre + "mean_difference" not in scalar:
            continue
        if pre + "mean_difference_welch_ci95_lo" in scalar:
            welch_ci = [scalar[pre + "mean_difference_welch_ci95_lo"], scalar[pre + "mean_difference_welch_ci95_hi"]]
        else:  # exac compare before it wrote Welch's interval
            welch_ci = list(welch_from_t_intervals(*((configs[k]["mean"], *configs[k]["mean_of_seed_means_ci95"],
                                                      len(configs[k]["per_seed"])) for k in (first, b))))
        comparisons.append({
            "a": first, "b": b, "mean_difference": scalar[pre + "mean_difference"],
            "mean_difference_welch_ci95_over_seeds": welch_ci,
            "welch_t_over_seeds": {"p_value": scalar[pre + "welch_over_seeds_p"]},
            "probability_of_improvement_over_seeds": scalar[pre + "probability_of_improvement_over_seeds"],
            "probability_of_improvement_over_seeds_ci95": [scalar[pre + "probability_of_improvement_ci95_lo"],
                                                           scalar[pre + "probability_of_improvement_ci95_hi"]]})
    return {"train_steps": steps, "configs": configs, "comparisons": comparisons}


def interval(pair, digits=3):
    return "n/a" if pair is None else f"[{num(pair[0], digits)}, {num(pair[1], digits)}]"


def main(argv):
    if len(argv) != 2:
        sys.exit("usage: memory_tasks.py WORK OUT")
    work, out = pathlib.Path(argv[0]), pathlib.Path(argv[1])
    results, from_tables = {}, []
    for t in TASKS + [TARGET, PENDULUM]:
        if (work / t / "results.json").exists():
            results[t] = json.loads((work / t / "results.json").read_text())
        elif (res := from_earlier_tables(out, t)) is not None:
            results[t] = res
            from_tables.append(t)
    if not results:
        sys.exit(f"memory_tasks.py: no task has run yet (no {work}/TASK/results.json, none in {out}/table.csv)")
    arms_md = ["| task | env steps | arm | seeds | mean of seed means [95% t CI] | IQM [95% bootstrap CI] | "
               "per seed | chance |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    arm_rows = []
    found = {}
    for task, res in results.items():
        digits = 3 if task in CHANCE else 1
        for arm, c in res["configs"].items():
            seeds = [s["mean"] for s in c["per_seed"]]
            arms_md.append(f"| {task} | {res['train_steps']} | {arm} | {len(seeds)} | {num(c['mean'], digits)} "
                           f"{interval(c['mean_of_seed_means_ci95'], digits)} | {num(c['iqm_of_seed_means'], digits)} "
                           f"{interval(c['iqm_of_seed_means_ci95'], digits)} | "
                           + ", ".join(num(x, digits) for x in seeds) + f" | {num(CHANCE.get(task), 3)} |")
            arm_rows.append([task, res["train_steps"], arm, len(seeds), c["mean"], *(c["mean_of_seed_means_ci95"] or [None, None]),
                             c["iqm_of_seed_means"], *(c["iqm_of_seed_means_ci95"] or [None, None])])
        for comp in res["comparisons"]:
            if comp["a"] == "carried":
                found[(task, comp["b"])] = comp

    def family(name, members):
        raw = [found[m]["welch_t_over_seeds"]["p_value"] if m in found else None for m in members]
        raw = [1.0 if p is None or (isinstance(p, float) and math.isnan(p)) else p for p in raw]
        adjusted = holm(raw)
        missing = [m for m in members if m not in found]
        md = [f"### {name} family ({len(members)} comparison" + ("s" if len(members) != 1 else "") +
              (f"; {len(missing)} not run yet, counted as p = 1, so the Holm p-values are upper bounds)"
               if missing else ", all run)"), "",
              "| task | carried against | carried minus arm [95% Welch CI] | Welch p | Holm p | "
              "P(carried > arm) [95% CI] |",
              "| --- | --- | --- | --- | --- | --- |"]
        rows = []
        for m, p_holm in zip(members, adjusted):
            if m not in found:
                continue
            c = found[m]
            digits = 3 if m[0] in CHANCE else 1
            p = c["welch_t_over_seeds"]["p_value"]
            md.append(f"| {m[0]} | {m[1]} | {num(c['mean_difference'], digits)} "
                      f"{interval(c['mean_difference_welch_ci95_over_seeds'], digits)} | {pval(p)} | {pval(p_holm)} | "
                      f"{num(c['probability_of_improvement_over_seeds'], 2)} "
                      f"{interval(c['probability_of_improvement_over_seeds_ci95'], 2)} |")
            rows.append([name, m[0], m[1], c["mean_difference"], *c["mean_difference_welch_ci95_over_seeds"], p, p_holm,
                         c["probability_of_improvement_over_seeds"], *c["probability_of_improvement_over_seeds_ci95"]])
        return md + [""], rows

    primary_md, primary_rows = family("Primary", PRIMARY)
    secondary_md, secondary_rows = family("Secondary", SECONDARY)
    pendulum_md, pendulum_rows = [], []
    if PENDULUM in results:
        for name, members in (("Pendulum primary", PENDULUM_PRIMARY), ("Pendulum secondary", PENDULUM_SECONDARY)):
            m, r = family(name, members)
            pendulum_md += m
            pendulum_rows += r
    md = ["# When does memory past the window pay? The memory study's table", "",
          "Written by tools/studies/memory_tasks.py from exac compare's results.json of each task "
          "(runs/studies/memory-tasks/TASK/, made by tools/studies/memory_tasks.sh), as "
          "docs/studies/memory-tasks/PLAN.md registers the analysis. Greedy evaluation of each run's final "
          "model on 100 unseen episodes. Tasks run so far: " + ", ".join(results) + "." +
          (" Read from this table as it was written before, with exac compare's comparisons in TASK/table.csv "
           "(the runs were not in the checkout): " + ", ".join(from_tables) + "." if from_tables else ""), "",
          "## Arms", "", *arms_md, "", "## Comparisons (Welch's t across seed means)", "",
          *primary_md, *secondary_md, *pendulum_md]
    if (TARGET, "window") in found:
        c = found[(TARGET, "window")]
        md += ["### #29's target, in neither family: masked CartPole at 100 000 env steps", "",
               f"carried minus window {num(c['mean_difference'], 1)} "
               f"{interval(c['mean_difference_welch_ci95_over_seeds'], 1)}, "
               f"Welch p {pval(c['welch_t_over_seeds']['p_value'])}.", ""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(md) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "env_steps", "arm", "seeds", "mean", "mean_lo", "mean_hi", "iqm", "iqm_lo", "iqm_hi"])
        w.writerows(arm_rows)
        w.writerow([])
        w.writerow(["family", "task", "against", "difference", "lo", "hi", "welch_p", "holm_p", "p_improvement",
                    "p_improvement_lo", "p_improvement_hi"])
        w.writerows(primary_rows + secondary_rows + pendulum_rows)


if __name__ == "__main__":
    main(sys.argv[1:])
