#!/usr/bin/env python3
"""The headline tables of the studies, from exac compare's results.json files.

usage: tools/studies/summarize.py memory DIR TASK [TASK ...]
         every agent on every task (DIR/TASK/results.json) -> DIR/table.md, DIR/table.csv
       tools/studies/summarize.py switching DIR TASK [TASK ...]
         every model4 variant on every task, with adaptation to each regime shift
       tools/studies/summarize.py table5 DIR
         the paper's protocol (DIR/episodes300) beside a budget at which the curves are flat
         (DIR/converged, DIR/converged-STEPS), with the paper's numbers -> DIR/table.md, DIR/table.csv
Standard library only.
"""
import csv
import json
import random
import statistics
import sys


def bootstrap_difference(a, b, resamples=10000, seed=12345):
    """95% percentile bootstrap interval of mean(a) - mean(b), each resampled
    with replacement within itself (seeds of different agents are not paired)."""
    rng = random.Random(seed)
    diffs = sorted(statistics.fmean(rng.choices(a, k=len(a))) - statistics.fmean(rng.choices(b, k=len(b)))
                   for _ in range(resamples))
    return diffs[int(0.025 * resamples)], diffs[int(0.975 * resamples) - 1]


def slim(path):
    """The study's copy of results.json without the per-episode training arrays
    (the learning curves' .dat files hold them averaged; runs/studies/ keeps the whole file)."""
    with open(path) as f:
        r = json.load(f)
    for c in r["configs"].values():
        for s in c["per_seed"]:
            s.pop("training_rewards", None)
            s.pop("training_env_steps", None)
    r["note"] = ("per-episode training rewards left out of this copy: see curve_*.dat, or the full results.json "
                 "that the study script leaves in runs/studies/")
    with open(path, "w") as f:
        json.dump(r, f, indent=1)
        f.write("\n")
    return r


def fmt(x, digits=4):
    return "n/a" if x is None else f"{x:.{digits}g}"


PAPER = {"model4": 28.409, "baseline": 11.167}  # mean rewards, the paper's Table 5
SOLVED = {"CartPole-v1": 475, "ChallengingCartPole-v1": 475, "Acrobot-v1": -100, "MountainCar-v0": -110}


def table5(out):
    import os
    # The paper's protocol, then every equal-step budget run (converged/, converged-STEPS/), smallest first.
    parts = ["episodes300"] + sorted((d for d in os.listdir(out) if d.startswith("converged")
                                      and os.path.isfile(f"{out}/{d}/results.json")),
                                     key=lambda d: (json.load(open(f"{out}/{d}/results.json"))["train_steps"],
                                                    d.endswith("-anneal")))
    runs = {part: slim(f"{out}/{part}/results.json") for part in parts}
    cols = [("episodes300", "model4", "model4, 300 episodes"), ("episodes300", "baseline", "baseline, 300 episodes")]
    for part in parts[1:]:
        steps = f"{runs[part]['train_steps']} env steps" + (", lr annealed" if part.endswith("-anneal") else "")
        cols += [(part, "model4", f"model4, {steps}"), (part, "baseline", f"baseline, {steps}")]
    metrics = [("mean reward (pooled)", lambda c: c["mean"]), ("std", lambda c: c["std"]),
               ("max reward", lambda c: c["max"]), ("skewness", lambda c: c["skewness"]),
               ("kurtosis", lambda c: c["kurtosis"]),
               ("mean of seed means, 95% CI across seeds",
                lambda c: "[{}, {}]".format(*(fmt(v) for v in c["mean_of_seed_means_ci95"]))
                if c.get("mean_of_seed_means_ci95") else "n/a"),
               ("per-seed means", lambda c: ", ".join(fmt(s["mean"], 3) for s in c["per_seed"])),
               ("convergence episode (mean over seeds)", lambda c: c["convergence_episode"]),
               ("env steps trained (mean over seeds)", lambda c: c["env_steps"]),
               ("training time (s, one core, mean over seeds)", lambda c: c["training_time_s"]),
               ("mode switches per 100 episodes", lambda c: c["switches_per_100_episodes"])]
    header = ["metric"] + [name for _, _, name in cols] + ["paper: Model-4", "paper: baseline"]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    table = [header]
    for label, get in metrics:
        cells = []
        for part, agent, _ in cols:
            v = get(runs[part]["configs"][agent])
            cells.append(v if isinstance(v, str) else fmt(v))
        paper = [fmt(PAPER["model4"], 5), fmt(PAPER["baseline"], 5)] if label == "mean reward (pooled)" else ["", ""]
        lines.append("| " + " | ".join([label] + cells + paper) + " |")
        table.append([label] + cells + paper)
    for part in parts:
        c = runs[part]["comparisons"][0]
        ci = c["mean_difference_ci95_over_seeds"]
        lines.append(f"| model4 - baseline, {part}: mean difference (95% bootstrap CI across seeds) | "
                     f"{fmt(c['mean_difference'])} [{fmt(ci[0]) if ci else 'n/a'}, {fmt(ci[1]) if ci else 'n/a'}] |"
                     + " |" * (len(header) - 2))
    with open(f"{out}/table.csv", "w", newline="") as f:
        csv.writer(f).writerows(table)
    with open(f"{out}/table.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def switching(out, tasks):
    header = ["task", "variant", "mean reward, regime 0 (mean of seed means)", "95% CI across seeds", "per seed",
              "mean reward, last regime (per seed)", "switches per 100 episodes", "training time (s, one core)"]
    final = {}
    for task in tasks:
        try:
            with open(f"{out}/{task}/final_regime.json") as f:
                final[task] = json.load(f)
        except FileNotFoundError:
            final[task] = {}
    results = {task: slim(f"{out}/{task}/results.json") for task in tasks}
    shifts = sorted({sh["regime"] for task in tasks for c in results[task]["configs"].values()
                     for s in c["per_seed"] for sh in s["regime_shifts"]})
    for k in shifts:
        header += [f"training reward after shift {k} (before)", f"episodes to recover from shift {k} (seeds)"]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    table = [header]
    for task in tasks:
        r = results[task]
        for name, c in r["configs"].items():
            means = [s["mean"] for s in c["per_seed"]]
            ci = c.get("mean_of_seed_means_ci95")
            row = [task, name, fmt(statistics.fmean(means)),
                   f"[{fmt(ci[0])}, {fmt(ci[1])}]" if ci else "n/a (< 3 seeds)",
                   ", ".join(fmt(m, 3) for m in means)]
            last = [final[task].get(f"{name}-seed{s['seed']}") for s in c["per_seed"]]
            row.append(f"{fmt(statistics.fmean(last))} ({', '.join(fmt(m, 3) for m in last)})"
                       if all(v is not None for v in last) else "n/a")
            row += [fmt(c["switches_per_100_episodes"]),
                   fmt(c["training_time_s"], 3)]
            for k in shifts:
                got = [sh for s in c["per_seed"] for sh in s["regime_shifts"] if sh["regime"] == k]
                if not got:
                    row += ["n/a (not reached)", "n/a"]
                    continue
                rec = [sh["episodes_to_recover"] for sh in got if sh["episodes_to_recover"] is not None]
                row.append(f"{fmt(statistics.fmean(sh['reward_after'] for sh in got))} "
                           f"({fmt(statistics.fmean(sh['reward_before'] for sh in got))})")
                row.append(f"{fmt(statistics.fmean(rec)) if rec else 'never'} ({len(rec)} of {len(got)} recovered)")
            lines.append("| " + " | ".join(row) + " |")
            table.append(row)
    # Each variant against model4 fixed in bi (the paper's starting mode, never switching), per task.
    lines += ["", "| task | variant | minus fixed-bi, regime 0 (mean of seed means) | 95% bootstrap CI across seeds | "
              "minus fixed-bi, last regime | 95% bootstrap CI |", "| --- | --- | --- | --- | --- | --- |"]
    for task in tasks:
        configs = results[task]["configs"]
        if "fixed-bi" not in configs:
            continue
        base = [s["mean"] for s in configs["fixed-bi"]["per_seed"]]
        base_last = [final[task].get(f"fixed-bi-seed{s['seed']}") for s in configs["fixed-bi"]["per_seed"]]
        for name, c in configs.items():
            if name == "fixed-bi":
                continue
            means = [s["mean"] for s in c["per_seed"]]
            lo, hi = bootstrap_difference(means, base)
            last = [final[task].get(f"{name}-seed{s['seed']}") for s in c["per_seed"]]
            if all(v is not None for v in last + base_last):
                llo, lhi = bootstrap_difference(last, base_last)
                last_cells = [fmt(statistics.fmean(last) - statistics.fmean(base_last)), f"[{fmt(llo)}, {fmt(lhi)}]"]
            else:
                last_cells = ["n/a", "n/a"]
            lines.append(f"| {task} | {name} | {fmt(statistics.fmean(means) - statistics.fmean(base))} | "
                         f"[{fmt(lo)}, {fmt(hi)}] | " + " | ".join(last_cells) + " |")
    with open(f"{out}/table.csv", "w", newline="") as f:
        csv.writer(f).writerows(table)
    with open(f"{out}/table.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "table5":
        return table5(sys.argv[2])
    if len(sys.argv) >= 4 and sys.argv[1] == "switching":
        return switching(sys.argv[2], sys.argv[3:])
    if len(sys.argv) < 4 or sys.argv[1] != "memory":
        sys.exit("usage: summarize.py memory|switching DIR TASK [TASK ...] | summarize.py table5 DIR")
    out, tasks = sys.argv[2], sys.argv[3:]
    rows = []
    for task in tasks:
        r = slim(f"{out}/{task}/results.json")
        for name, c in r["configs"].items():
            means = [s["mean"] for s in c["per_seed"]]
            ci = c.get("mean_of_seed_means_ci95")
            rows.append({
                "task": task, "env": r["env"], "agent": name, "seeds": len(means),
                "env_steps": r["train_steps"],
                "mean_of_seed_means": statistics.fmean(means),
                "ci95_low": ci[0] if ci else None, "ci95_high": ci[1] if ci else None,
                "seed_means": means,
                "solved_at": SOLVED.get(r["env"]),
                "seeds_solved": sum(m >= SOLVED.get(r["env"], float("inf")) for m in means),
                "training_time_s": c["training_time_s"],
                "env_steps_per_s": statistics.fmean(
                    s["env_steps"] / s["training_time_s"] for s in c["per_seed"]),
            })
    with open(f"{out}/table.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "env", "agent", "seeds", "env_steps", "mean_of_seed_means", "ci95_low", "ci95_high",
                    "solved_at", "seeds_solved", "training_time_s", "env_steps_per_s", "seed_means"])
        for r in rows:
            w.writerow([r["task"], r["env"], r["agent"], r["seeds"], r["env_steps"], r["mean_of_seed_means"],
                        r["ci95_low"], r["ci95_high"], r["solved_at"], r["seeds_solved"], r["training_time_s"],
                        r["env_steps_per_s"], " ".join(f"{m:g}" for m in r["seed_means"])])
    lines = ["| task (velocities masked) | env steps | agent | mean reward (mean of seed means) | 95% CI across seeds | "
             "per seed | seeds at the solved level | training time (s, one core) | env steps/s |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        ci = f"[{fmt(r['ci95_low'])}, {fmt(r['ci95_high'])}]" if r["ci95_low"] is not None else "n/a (< 3 seeds)"
        solved = f"{r['seeds_solved']} of {r['seeds']} (>= {r['solved_at']})" if r["solved_at"] is not None else "n/a"
        env = r["env"] + (", lr annealed" if r["task"].endswith("-anneal") else "")
        lines.append(f"| {env} | {r['env_steps']} | {r['agent']} | {fmt(r['mean_of_seed_means'])} | {ci} | "
                     f"{', '.join(fmt(m, 3) for m in r['seed_means'])} | {solved} | "
                     f"{fmt(r['training_time_s'], 3)} | {fmt(r['env_steps_per_s'], 3)} |")
    # Does recurrence beat frame stacking? Each recurrent agent against framestack, per task.
    lines += ["", "| task (velocities masked) | env steps | agent | minus framestack (mean of seed means) | "
              "95% bootstrap CI across seeds | reading |", "| --- | --- | --- | --- | --- | --- |"]
    for task in tasks:
        by = {r["agent"]: r for r in rows if r["task"] == task}
        if "framestack" not in by:
            continue
        for agent in ("model1", "model3", "model4"):
            if agent not in by:
                continue
            a, b = by[agent]["seed_means"], by["framestack"]["seed_means"]
            lo, hi = bootstrap_difference(a, b)
            reading = ("recurrence better" if lo > 0 else "frame stacking better" if hi < 0
                       else "no clear difference (the interval contains 0)")
            env = by[agent]["env"] + (", lr annealed" if task.endswith("-anneal") else "")
            lines.append(f"| {env} | {by[agent]['env_steps']} | {agent} | {fmt(statistics.fmean(a) - statistics.fmean(b))} | "
                         f"[{fmt(lo)}, {fmt(hi)}] | {reading} |")
    with open(f"{out}/table.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
