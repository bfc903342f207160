#!/usr/bin/env python3
"""The memory study's lag figure and table (docs/studies/memory-tasks/PLAN.md: descriptive, no test).

usage: memory_lag.py WORK OUT   (reads WORK/TASK/lag/RUN.json, exac saliency --json of each run, and
WORK/TASK/runs/RUN/eval.json; writes OUT/lag.md, OUT/lag.csv and OUT/lag/, the figure's data, its
gnuplot script and lag.png)

Per run: the share of the policy's saliency at each lag ("lag"."mass", 0: the newest observation),
its median and 90th-percentile lag as exac computes them, and the share at lags 8 and more, which no
window of 8 can read. The figure is the cumulative share by lag, one thin line per run and the mean
over the arm's runs in bold.
"""
import csv
import json
import pathlib
import re
import statistics
import subprocess
import sys

from study_stats import num, t_interval

TASKS = {"repeatfirst-medium": "RepeatFirst Medium", "countrecall-easy": "CountRecall Easy",
         "cartpole-masked": "CartPole-v1, velocities masked"}
ARMS = ["carried", "window"]
WINDOW = 8
SPACING = 4096  # tools/studies/memory_tasks.sh: training seed = 4096 x study seed


def runs(work, task, arm):
    """(study seed, saliency JSON, greedy evaluation mean) of each run of the arm, by seed."""
    found = []
    for f in sorted((work / task / "lag").glob(f"{arm}-seed*.json")):
        seed = int(re.fullmatch(rf"{arm}-seed(\d+)", f.stem).group(1))
        ev = json.loads((work / task / "runs" / f.stem / "eval.json").read_text())
        found.append((seed // SPACING, json.loads(f.read_text())["lag"], ev["mean_reward"]))
    return sorted(found)


def cumulative(mass, length):
    out, total = [], 0.0
    for i in range(length):
        total += mass[i] if i < len(mass) else 0.0
        out.append(total)
    return out


def main(argv):
    if len(argv) != 2:
        sys.exit("usage: memory_lag.py WORK OUT")
    work, out = pathlib.Path(argv[0]), pathlib.Path(argv[1])
    figs = out / "lag"
    figs.mkdir(parents=True, exist_ok=True)
    md = ["| task | arm | memory | horizon | seeds | share at lag ≥ 8, mean [95% t CI] | median lag, per seed | "
          "90th-percentile lag, per seed | share at lag ≥ 8, per seed | greedy mean, per seed |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    rows = []
    plots = []
    for panel, (task, title) in enumerate(TASKS.items()):
        lines = []
        for colour, arm in enumerate(ARMS, start=1):
            found = runs(work, task, arm)
            if not found:
                sys.exit(f"memory_lag.py: no saliency of {task}/{arm} in {work} (run tools/studies/memory_lag.sh)")
            horizon = max(lag["horizon"] for _, lag, _ in found)
            beyond = [sum(lag["mass"][WINDOW:]) for _, lag, _ in found]
            m, lo, hi = t_interval(beyond)
            md.append(f"| {task} | {arm} | {found[0][1]['memory']} | {horizon} | {len(found)} | {num(m, 3)} "
                      f"[{num(lo, 3)}, {num(hi, 3)}] | " + ", ".join(str(lag["median"]) for _, lag, _ in found)
                      + " | " + ", ".join(str(lag["p90"]) for _, lag, _ in found) + " | "
                      + ", ".join(num(b, 3) for b in beyond) + " | "
                      + ", ".join(num(e, 1 if task.startswith("cartpole") else 3) for _, _, e in found) + " |")
            for (seed, lag, ev), b in zip(found, beyond):
                rows.append([task, arm, seed, lag["memory"], lag["horizon"], lag["median"], lag["p90"], b, ev])
            cums = [cumulative(lag["mass"], horizon) for _, lag, _ in found]
            dat = figs / f"{task}_{arm}.dat"
            with dat.open("w") as f:
                f.write(f"# {task} {arm}: lag + 1, cumulative share of the policy saliency; one block per run "
                        "(study seeds " + ", ".join(str(s) for s, _, _ in found) + "), then the mean\n")
                for c in cums + [[statistics.fmean(col) for col in zip(*cums)]]:
                    f.write("".join(f"{i + 1} {v:.6f}\n" for i, v in enumerate(c)) + "\n\n")
            n = len(cums)
            lines.append(f"for [i=0:{n - 1}] '{dat.name}' index i with lines lw 0.6 lc {colour} notitle")
            lines.append(f"'{dat.name}' index {n} with lines lw 3 lc {colour} title '{arm} (mean of {n})'")
        plots.append(f"set title '{title}'\nplot " + ", ".join(lines))
    gp = ["set terminal pngcairo noenhanced size 1500,500 font ',10'", "set output 'lag.png'",
          "set multiplot layout 1,3 title 'How far back the decisions look: cumulative share of the policy "
          "saliency by lag, per run'",
          "set logscale x", "set xlabel 'lag + 1 (1: the newest observation)'",
          "set ylabel 'share of the saliency within the lag'", "set yrange [0:1.02]", "set grid",
          f"set arrow from {WINDOW}, graph 0 to {WINDOW}, graph 1 nohead dashtype 2 lc rgb 'gray40'",
          "set key bottom right"] + plots + ["unset multiplot"]
    (figs / "lag.gp").write_text("\n".join(gp) + "\n")
    subprocess.run(["gnuplot", "lag.gp"], cwd=figs, check=True)
    (out / "lag.md").write_text(
        "Saliency by lag (tools/studies/memory_lag.sh; descriptive, no test). Share at lag ≥ 8: the "
        "policy saliency on observations no window of 8 reads. Figure: lag/lag.png.\n\n" + "\n".join(md) + "\n")
    with (out / "lag.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "arm", "study_seed", "memory", "horizon", "median_lag", "p90_lag", "share_lag_ge_8",
                    "greedy_mean"])
        w.writerows(rows)


if __name__ == "__main__":
    main(sys.argv[1:])
