#!/usr/bin/env python3
"""Tabulate the critic study (docs/studies/critic-terminating/PLAN.md) from its runs.

usage: critic_terminating.py WORK OUT PART...   (reads WORK/PART/results.json and
WORK/PART/runs/*-seed*/critic.json; writes OUT/table.md and OUT/critic.csv)

The plan's analysis: per arm, the per-seed R² of the critic on Monte-Carlo returns against the
constant predictor; primary, an exact one-sided sign test of "the median seed's R² is above 0",
Holm-corrected over every arm; secondary, Welch's t of model4 − baseline-ppo in R² on the CartPole part.
"""
import csv
import json
import math
import pathlib
import statistics
import sys

from scipy import stats

from study_stats import holm, is_missing, num, pval, t_interval, welch

SECONDARY = ("cartpole", "model4", "baseline-ppo")


def iqm(xs):
    """The interquartile mean: the mean of the middle half (rliable's trimmed mean at 25%)."""
    return float(stats.trim_mean(xs, 0.25))


def main(argv):
    if len(argv) < 3:
        sys.exit("usage: critic_terminating.py WORK OUT PART...")
    work, out, parts = pathlib.Path(argv[0]), pathlib.Path(argv[1]), argv[2:]
    runs, arms = [], []
    for part in parts:
        res = json.loads((work / part / "results.json").read_text())
        for arm, c in res["configs"].items():
            rewards = {s["seed"]: s["mean"] for s in c["per_seed"]}
            fits = []
            for seed in sorted(rewards):
                run = work / part / "runs" / f"{arm}-seed{seed}"
                mc = json.loads((run / "critic.json").read_text())["value"]["monte_carlo"]
                greedy = json.loads((run / "critic_greedy.json").read_text())["value"]["monte_carlo"]
                runs.append({"part": part, "steps": res["train_steps"], "arm": arm, "seed": seed,
                             "eval_mean": rewards[seed], "counted_steps": mc["steps"],
                             "episodes": mc["episodes"], "terminated": mc["terminated_episodes"],
                             "r_squared": mc["r_squared"], "rmse": mc["rmse"], "constant_rmse": mc["constant_rmse"],
                             "correlation": mc["correlation"], "mean_return": mc["mean_return"],
                             "mean_value": mc["mean_value"], "greedy_r_squared": greedy["r_squared"],
                             "greedy_terminated": greedy["terminated_episodes"],
                             "greedy_episodes": greedy["episodes"]})
                fits.append(runs[-1])
            r2 = [f["r_squared"] for f in fits]
            graded = [x for x in r2 if not is_missing(x)]
            above = sum(x > 0 for x in graded)
            # A seed with nothing to grade counts against the claim: it is not a seed whose R² is above 0.
            sign_p = stats.binomtest(above, len(r2), 0.5, alternative="greater").pvalue
            greedy = [f["greedy_r_squared"] for f in fits if not is_missing(f["greedy_r_squared"])]
            arms.append({"part": part, "steps": res["train_steps"], "arm": arm, "fits": fits, "r2": graded,
                         "above": above, "n": len(r2), "sign_p": sign_p, "greedy": greedy})
    for a, p in zip(arms, holm([a["sign_p"] for a in arms])):
        a["sign_holm"] = p
    by_key = {(a["part"], a["arm"]): a for a in arms}
    secondary = None
    if (SECONDARY[0], SECONDARY[1]) in by_key and (SECONDARY[0], SECONDARY[2]) in by_key:
        secondary = welch(by_key[SECONDARY[0], SECONDARY[1]]["r2"], by_key[SECONDARY[0], SECONDARY[2]]["r2"])

    md = ["# The critics on episodes that terminate", "",
          "Written by tools/studies/critic_terminating.py from the runs of `bash tools/studies/critic_terminating.sh` "
          "(docs/studies/critic-terminating/PLAN.md). Each final model's critic on the Monte-Carlo returns of "
          "episodes played by its policy's sampled actions, the policy whose values it learnt (`exac evaluate "
          "--values --sample --seed 2000000 --env.max_episode_steps 5000`): R² = 1 − Σ(R − V)²/Σ(R − R̄)², "
          "above 0 only where the critic beats the constant predictor R̄. The last two columns are "
          "descriptive: R² on greedy episodes (the same command without --sample) and exac compare's "
          "greedy evaluation.", "",
          "| part | env steps | arm | seeds with R² > 0 | sign test p (Holm) | median R² | IQM R² | "
          "mean R² [95% t] | terminated episodes | greedy: seeds with R² > 0, median R² | "
          "greedy mean (1000 episodes) |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for a in arms:
        m, lo, hi = t_interval(a["r2"]) if a["r2"] else (math.nan,) * 3
        term = sum(f["terminated"] for f in a["fits"])
        eps = sum(f["episodes"] for f in a["fits"])
        ev = statistics.fmean(f["eval_mean"] for f in a["fits"])
        md.append(f"| {a['part']} | {a['steps']} | {a['arm']} | {a['above']} of {a['n']} | "
                  f"{pval(a['sign_p'])} ({pval(a['sign_holm'])}) | {num(statistics.median(a['r2']), 3)} | "
                  f"{num(iqm(a['r2']), 3)} | {num(m, 3)} [{num(lo, 3)}, {num(hi, 3)}] | {term} of {eps} | "
                  f"{sum(x > 0 for x in a['greedy'])} of {a['n']}, "
                  f"{num(statistics.median(a['greedy']) if a['greedy'] else math.nan, 3)} | {num(ev)} |")
    md += ["", "Primary: the exact one-sided sign test that the median seed's R² is above 0, Holm-corrected over "
           f"the {len(arms)} arms. Shown where its Holm p is below 0.05."]
    if secondary:
        d, lo, hi, p = secondary
        md += ["", f"Secondary: {SECONDARY[1]} − {SECONDARY[2]} in R² on the {SECONDARY[0]} part, Welch's t: "
               f"{num(d, 3)} [{num(lo, 3)}, {num(hi, 3)}], p {pval(p)}."]
    md += ["", "Every seed, on sampled episodes: R², the critic's RMSE (the constant's), Pearson's r, steps "
           "counted, episodes that terminated; then R² and terminated episodes on greedy ones, and the greedy "
           "evaluation mean.", "",
           "| part | arm | seed | R² | RMSE (constant) | r | steps | terminated | greedy R² | greedy terminated | "
           "greedy mean |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for f in runs:
        md.append(f"| {f['part']} | {f['arm']} | {f['seed']} | {num(f['r_squared'], 3)} | "
                  f"{num(f['rmse'], 2)} ({num(f['constant_rmse'], 2)}) | {num(f['correlation'], 2)} | "
                  f"{f['counted_steps']} | {f['terminated']} of {f['episodes']} | {num(f['greedy_r_squared'], 3)} | "
                  f"{f['greedy_terminated']} of {f['greedy_episodes']} | {num(f['eval_mean'])} |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(md) + "\n")
    keys = list(runs[0])
    with open(out / "critic.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(runs)


if __name__ == "__main__":
    main(sys.argv[1:])
