#!/usr/bin/python3
"""Hyperparameter search for exac with Optuna (the paper's Model-2, eq. 19).

Each trial runs `exac train` as a subprocess over a base config with the
sampled values as flags, follows its periodic evaluations (`--report`) to
prune it early (Optuna's MedianPruner), then evaluates its best.pt greedily
on unseen episodes. The objective is that mean reward, maximised (eq. 19
minimises its negative), or with --objective auc the run's mean training
return weighted by episode length, which ranks how soon configs learn where
many of them reach the same final score. Studies live in Optuna's storage,
so several processes, on one machine or many, can work on one study.

Run with Debian's Python: /usr/bin/python3 tools/tune.py --help
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
DEFAULT_BASE = ROOT / "models" / "configs" / "model1.toml"

# The paper's space (hidden 32-256, dropout 0-0.5) plus learning rate, window
# length and entropy bonus.
DEFAULT_SPACE = {
    "model.hidden": {"type": "int", "low": 32, "high": 256, "log": True},
    "model.dropout": {"type": "float", "low": 0.0, "high": 0.5},
    "train.lr": {"type": "float", "low": 1e-4, "high": 3e-3, "log": True},
    "model.window": {"type": "int", "low": 2, "high": 16},
    "train.entropy_coef": {"type": "float", "low": 0.0, "high": 0.02},
}


# --objective: what scores a trial, as the trial log and the best config's header name it.
OBJECTIVES = {"final": "mean greedy reward", "auc": "mean training return"}


class UsageError(Exception):
    """Bad input: one line on stderr, exit status 2."""


class TrialFailed(Exception):
    """A trial's exac crashed or misbehaved: the trial is marked failed, the search goes on."""


def fail(message: str, code: int = 2) -> None:
    print(f"tune.py: {message}", file=sys.stderr)
    sys.exit(code)


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="tools/tune.py",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        epilog="Several machines on one study: give each the same --study and a shared --storage, "
        "e.g. postgresql://user:password@host/exac (see docs/user-guide.md, 'Hyperparameter search').",
    )
    p.add_argument("--config", default=str(DEFAULT_BASE), help="base config (TOML) that each trial starts from")
    p.add_argument("--space", help="search space, TOML or JSON (replaces the default space; see docs/user-guide.md)")
    p.add_argument("--study", default="model2", help="study name")
    p.add_argument("--storage", help="Optuna storage URL (default: sqlite:///runs/tune/STUDY.db)")
    p.add_argument("--n-trials", type=int, default=20, help="trials this process runs (0: until --timeout)")
    p.add_argument("--timeout", type=float, help="stop starting trials after this many seconds")
    p.add_argument("--jobs", type=int, default=1, help="trials run in parallel by this process")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler (TPE)")
    p.add_argument("--train-seed", type=int, default=0,
                   help="train.seed of every trial's (first) run, the same for all")
    p.add_argument("--train-seeds", type=int, default=1,
                   help="training runs per trial, run k with train.seed = --train-seed + 4096 k (no two share an "
                   "environment seed); the trial scores the mean of their evaluations, and the pruner follows run 0")
    p.add_argument("--episodes", type=int, help="train.episodes per trial (default: the base config's)")
    p.add_argument("--objective", choices=OBJECTIVES, default="final",
                   help="what a trial's score is: final = the greedy mean reward of its model on --eval-episodes "
                   "unseen episodes; auc = the mean return of its training episodes, each weighted by its length "
                   "(the area under the learning curve per env step), which ranks how soon configs learn where "
                   "many reach the same final score (a ceiling); the greedy mean is reported beside it. A study "
                   "keeps the objective it was created with")
    p.add_argument("--eval-episodes", type=int, default=100, help="greedy episodes that score a trial")
    p.add_argument("--eval-seed", type=int, default=1000000, help="episode i of the scoring evaluation is seeded this + i")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="fixed config values for every trial (repeatable), e.g. --set train.eval_every=20")
    p.add_argument("--enqueue", help="JSON file: a list of parameter sets to try first (e.g. known good values)")
    p.add_argument("--pruner-startup-trials", type=int, default=5,
                   help="MedianPruner: trials that run to the end before pruning starts")
    p.add_argument("--pruner-warmup-steps", type=int, default=0,
                   help="MedianPruner: periodic evaluations of a trial before it can be pruned")
    p.add_argument("--no-prune", action="store_true", help="never prune")
    p.add_argument("--out", default=str(ROOT / "runs" / "tune"), help="folder for the study's runs and results")
    p.add_argument("--best-config", help="where to write the best trial's config (default: OUT/STUDY/best.toml)")
    p.add_argument("--exac", default=str(ROOT / "build" / "exac"), help="the exac program")
    p.add_argument("--quiet", action="store_true", help="no per-trial lines")
    p.add_argument("--launcher", choices=("local", "slurm"), default="local",
                   help="local: this process runs the trials; slurm: --workers array tasks run them, sharing "
                   "--storage (a database server every node reaches), and this process waits (docs/cluster.md)")
    p.add_argument("--workers", type=int, default=2, help="--launcher slurm: worker tasks, each running --n-trials "
                   "trials (--jobs at a time)")
    p.add_argument("--slurm-args", default="", help="--launcher slurm: words passed to sbatch, given with '=' "
                   "as they start with '-': --slurm-args=\"--partition=cpu --time=04:00:00\"")
    p.add_argument("--slurm-poll", type=float, default=10.0, help="--launcher slurm: seconds between squeue polls")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # one Slurm task (set by the launcher)
    a = p.parse_args(argv)
    if a.n_trials < 0:
        raise UsageError(f"--n-trials must be >= 0, got {a.n_trials}")
    if a.n_trials == 0 and a.timeout is None:
        raise UsageError("--n-trials 0 needs --timeout (otherwise the search never ends)")
    if a.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {a.jobs}")
    if a.train_seeds < 1:
        raise UsageError(f"--train-seeds must be >= 1, got {a.train_seeds}")
    if a.eval_episodes < 1:
        raise UsageError(f"--eval-episodes must be >= 1, got {a.eval_episodes}")
    if a.episodes is not None and a.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {a.episodes}")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", a.study):
        raise UsageError(f"--study must be letters, digits, '_', '.' or '-', got '{a.study}'")
    if a.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {a.workers}")
    if not 0.1 <= a.slurm_poll <= 3600:
        raise UsageError(f"--slurm-poll must be in [0.1, 3600] seconds, got {a.slurm_poll}")
    try:
        a.slurm_words = shlex.split(a.slurm_args)
    except ValueError as e:
        raise UsageError(f"--slurm-args '{a.slurm_args}': {e}")
    if a.launcher == "slurm" and not a.worker:
        if not a.storage or a.storage.startswith("sqlite:"):
            raise UsageError("--launcher slurm needs --storage on a database server that every node reaches, "
                             "e.g. postgresql://USER@HOST/DB (SQLite is not safe for writers on several nodes)")
        for tool in ("sbatch", "squeue"):
            if shutil.which(tool) is None:
                raise UsageError(f"--launcher slurm needs Slurm's {tool} on PATH and finds none "
                                 "(run it on a cluster's login node)")
    return a


def config_keys(exac: str) -> set[str]:
    """The config keys exac knows, as `exac train --help` lists them."""
    try:
        out = subprocess.run([exac, "train", "--help"], capture_output=True, text=True, timeout=60)
    except OSError as e:
        raise UsageError(f"cannot run exac at '{exac}': {e.strerror}; build it with: bash tools/setup.sh")
    if out.returncode != 0:
        raise UsageError(f"'{exac} train --help' failed: {out.stderr.strip()[:200]}")
    return set(re.findall(r"--((?:env|model|train)\.[a-z_]+)", out.stdout))


def load_space(path: str | None, known: set[str]) -> dict:
    if path is None:
        space = DEFAULT_SPACE
    else:
        try:
            text = pathlib.Path(path).read_text()
        except OSError as e:
            raise UsageError(f"cannot read --space '{path}': {e.strerror}")
        try:
            if path.endswith(".json"):
                space = json.loads(text)
            else:
                import tomllib

                space = flatten(tomllib.loads(text))
        except (ValueError, json.JSONDecodeError) as e:
            raise UsageError(f"--space '{path}' is not valid {'JSON' if path.endswith('.json') else 'TOML'}: {e}")
    if not isinstance(space, dict) or not space:
        raise UsageError("the search space is empty")
    for key, d in space.items():
        where = f"space parameter '{key}'"
        if key not in known:
            raise UsageError(f"unknown parameter '{key}' in the search space (exac train --help lists the keys)")
        if not isinstance(d, dict) or d.get("type") not in ("int", "float", "categorical"):
            raise UsageError(f"{where}: 'type' must be int, float or categorical")
        if d["type"] == "categorical":
            if not isinstance(d.get("choices"), list) or not d["choices"]:
                raise UsageError(f"{where}: categorical needs a non-empty 'choices' list")
            extra = set(d) - {"type", "choices"}
        else:
            lo, hi = d.get("low"), d.get("high")
            if not isinstance(lo, (int, float)) or not isinstance(hi, (int, float)) or lo > hi:
                raise UsageError(f"{where}: needs numbers 'low' <= 'high'")
            if d["type"] == "int" and (int(lo) != lo or int(hi) != hi):
                raise UsageError(f"{where}: int bounds must be integers")
            if d.get("log") and lo <= 0:
                raise UsageError(f"{where}: a log scale needs 'low' > 0")
            extra = set(d) - {"type", "low", "high", "log", "step"}
        if extra:
            raise UsageError(f"{where}: unknown field(s) {', '.join(sorted(extra))}")
    return space


def flatten(table: dict, prefix: str = "") -> dict:
    """TOML [model.hidden] tables -> {"model.hidden": {...}}."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and "type" not in v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def suggest(trial, space: dict) -> dict:
    values = {}
    for key, d in space.items():
        if d["type"] == "int":
            values[key] = trial.suggest_int(key, int(d["low"]), int(d["high"]), log=bool(d.get("log")),
                                            step=int(d.get("step", 1)))
        elif d["type"] == "float":
            values[key] = trial.suggest_float(key, float(d["low"]), float(d["high"]), log=bool(d.get("log")),
                                              step=d.get("step"))
        else:
            values[key] = trial.suggest_categorical(key, d["choices"])
    return values


def shown(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else flag_value(v)


def flag_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class Objective:
    def __init__(self, args: argparse.Namespace, space: dict, study_dir: pathlib.Path, fixed: list[str]):
        self.args, self.space, self.study_dir, self.fixed = args, space, study_dir, fixed
        self.lock = threading.Lock()
        self.stopping = threading.Event()

    def log(self, text: str) -> None:
        if not self.args.quiet:
            with self.lock:
                print(text, flush=True)

    def __call__(self, trial) -> float:
        try:
            return self.run(trial)
        except TrialFailed as e:
            trial.set_user_attr("fail_reason", str(e))
            raise

    def run(self, trial) -> float:
        a = self.args
        values = suggest(trial, self.space)
        trial.set_user_attr("host", socket.gethostname())
        self.log(f"trial {trial.number}: " + ", ".join(f"{k}={shown(v)}" for k, v in values.items()))
        scores, greedy, stds, wall = [], [], [], 0.0
        for k in range(a.train_seeds):
            # Run 0 keeps the folder name of a one-seed trial; the pruner follows it alone.
            name = f"trial_{trial.number:04d}" + (f"-seed{k}" if k else "")
            if k == 0:
                trial.set_user_attr("run_dir", str(self.study_dir / name))
            run_dir, seconds = self.train(trial, values, name, a.train_seed + 4096 * k, follow=k == 0)
            wall += seconds
            if k == 0:
                config_toml = run_dir / "config.toml"
                if config_toml.exists():
                    trial.set_user_attr("config_toml", config_toml.read_text())
            mean, std = self.evaluate(run_dir)
            greedy.append(mean)
            stds.append(std)
            scores.append(training_auc(run_dir / "metrics.csv") if a.objective == "auc" else mean)
        trial.set_user_attr("train_wall_s", round(wall, 2))
        trial.set_user_attr("eval_std", stds[0] if len(stds) == 1 else stds)
        if len(scores) > 1:
            trial.set_user_attr("seed_scores", scores)
        score = sum(scores) / len(scores)
        trial.set_user_attr("greedy", sum(greedy) / len(greedy))
        spread = f", greedy episode std {stds[0]:.2f}" if len(stds) == 1 else ""
        self.log(f"trial {trial.number}: {describe(a, score, scores, greedy)}{spread} ({wall:.1f} s of training)")
        return float(score)

    def train(self, trial, values: dict, name: str, seed: int, follow: bool) -> tuple[pathlib.Path, float]:
        """One `exac train` of the trial's values; with follow, its periodic evaluations feed the pruner."""
        import optuna

        a = self.args
        run_dir = self.study_dir / name
        if run_dir.exists():  # a trial number is never reused within a study; a stale folder is
            shutil.rmtree(run_dir)
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        report = self.study_dir / f"{name}.report.jsonl"
        report.unlink(missing_ok=True)
        cmd = [a.exac, "train", "--config", a.config, "--out", str(run_dir), "--seed", str(seed)]
        if follow:  # the periodic evaluations the pruner reads
            cmd += ["--report", str(report)]
        if a.episodes is not None:
            cmd += ["--episodes", str(a.episodes)]
        cmd += self.fixed
        for key, v in values.items():
            cmd += [f"--{key}", flag_value(v)]
        start = time.monotonic()
        log_path = self.study_dir / f"{name}.log"
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        seen, pruned = 0, False
        try:
            while True:
                done = proc.poll() is not None
                if follow:
                    seen, pruned = self.follow(trial, report, seen)
                if pruned or self.stopping.is_set():
                    proc.send_signal(signal.SIGTERM)  # exac writes its checkpoint and exits
                    proc.wait(timeout=120)
                    break
                if done:
                    break
                time.sleep(0.2)
        except BaseException:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                proc.wait(timeout=120)
            raise
        wall = time.monotonic() - start
        summary = run_dir / "summary.json"
        if follow and summary.exists():
            s = json.loads(summary.read_text())
            trial.set_user_attr("env_steps", s.get("env_steps"))
            trial.set_user_attr("episodes", s.get("episodes"))
        if pruned:
            trial.set_user_attr("train_wall_s", round(wall, 2))
            self.log(f"trial {trial.number}: pruned after {seen} evaluations ({wall:.1f} s)")
            raise optuna.TrialPruned()
        if self.stopping.is_set():
            raise TrialFailed("interrupted")
        if proc.returncode != 0:
            raise TrialFailed(f"exac train exited with {proc.returncode}: {last_line(log_path)} (log: {log_path})")
        return run_dir, wall

    def evaluate(self, run_dir: pathlib.Path) -> tuple[float, float]:
        """The greedy mean and std of a run's best.pt (latest.pt without one) on the scoring episodes."""
        a = self.args
        best = run_dir / "best.pt"
        if not best.exists():
            best = run_dir / "latest.pt"
        ev = subprocess.run([a.exac, "evaluate", "--checkpoint", str(best), "--episodes", str(a.eval_episodes),
                             "--seed", str(a.eval_seed), "--json"], capture_output=True, text=True)
        if ev.returncode != 0:
            raise TrialFailed(f"exac evaluate exited with {ev.returncode}: {ev.stderr.strip()[:300]}")
        result = json.loads(ev.stdout)
        return float(result["mean_reward"]), float(result["std_reward"])

    def follow(self, trial, report: pathlib.Path, seen: int) -> tuple[int, bool]:
        """Feeds new report lines to the pruner; returns (lines seen, prune?)."""
        if not report.exists():
            return seen, False
        text = report.read_text()
        lines = text.splitlines()
        complete = lines if text.endswith("\n") else lines[:-1]  # a line being written waits
        for line in complete[seen:]:
            r = json.loads(line)
            seen += 1
            # Step k is the k-th periodic evaluation (every train.eval_every episodes), so that
            # trials line up for the pruner: their episode counts at an evaluation differ.
            trial.report(float(r["mean_reward"]), step=seen)
            if not self.args.no_prune and trial.should_prune():
                return seen, True
        return seen, False


def last_line(path: pathlib.Path) -> str:
    lines = [l for l in path.read_text(errors="replace").splitlines() if l.strip()]
    return lines[-1][:300] if lines else "no output"


def open_storage(url: str, worker: bool = False):
    import optuna
    import sqlalchemy.exc

    # A Slurm worker killed outright (past scancel's grace time, or with its
    # node) leaves its trial running: with a heartbeat, the next worker to
    # start a trial marks it failed.
    kwargs = {"heartbeat_interval": 30, "grace_period": 120} if worker else {}
    if url.startswith("sqlite:///"):
        db = pathlib.Path(url[len("sqlite:///"):])
        try:
            db.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UsageError(f"cannot open storage '{url}': cannot create {db.parent}: {e.strerror}")
        kwargs["engine_kwargs"] = {"connect_args": {"timeout": 60}}  # several processes on one file
    for attempt in range(10):
        try:
            return optuna.storages.RDBStorage(url, **kwargs)
        except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.OperationalError) as e:
            # Another process creating the same new database's tables at this moment: wait for it.
            racing = isinstance(e, sqlalchemy.exc.IntegrityError) or any(
                w in str(e) for w in ("already exists", "database is locked"))
            if not racing:
                raise UsageError(f"cannot open storage '{url}': {str(e).splitlines()[0][:200]}")
            time.sleep(0.5 + 0.1 * attempt)
        except (sqlalchemy.exc.ArgumentError, ImportError, ValueError,
            ModuleNotFoundError) as e:
            raise UsageError(f"cannot open storage '{url}': {str(e).splitlines()[0][:200]}")
    raise UsageError(f"cannot open storage '{url}': its tables could not be created")


def create_study(optuna, args: argparse.Namespace, storage, pruner):
    import sqlalchemy.exc

    for attempt in range(10):
        try:
            return optuna.create_study(study_name=args.study, storage=storage, direction="maximize",
                                       sampler=optuna.samplers.TPESampler(seed=args.seed), pruner=pruner,
                                       load_if_exists=True)
        except (sqlalchemy.exc.IntegrityError, optuna.exceptions.DuplicatedStudyError):
            time.sleep(0.5 + 0.1 * attempt)  # another process created it at the same moment: load it
    raise UsageError(f"cannot create or load study '{args.study}'")


def keep_objective(study, args: argparse.Namespace) -> None:
    """A study's trials are all scored alike: the objective it was created with (trials from before tune.py
    stored one were scored by the greedy mean) stays, and another is refused."""
    have = study.user_attrs.get("objective", "final" if study.trials else None)
    if have is None:
        study.set_user_attr("objective", args.objective)
    elif have != args.objective:
        raise UsageError(f"study '{args.study}' scores its trials by --objective {have}, not {args.objective} "
                         "(a study keeps one objective; give another --study)")
    elif "objective" not in study.user_attrs:
        study.set_user_attr("objective", have)


def of_runs(scores: list) -> str:
    """What a trial's score averages beyond its episodes: nothing for one run, else each of its runs' scores."""
    if len(scores) < 2:
        return ""
    return f" of each of {len(scores)} training runs (" + ", ".join(f"{x:.2f}" for x in scores) + ")"


def training_auc(metrics: pathlib.Path) -> float:
    """A run's mean training return, each finished episode weighted by its length: the return of the episode
    that an env step of training belonged to, averaged over the run (the area under its learning curve per
    env step, over the steps of its finished episodes)."""
    import csv

    steps = weighted = 0.0
    try:
        with open(metrics, newline="") as f:
            for row in csv.DictReader(f):
                steps += float(row["length"])
                weighted += float(row["reward"]) * float(row["length"])
    except (OSError, KeyError, ValueError) as e:
        raise TrialFailed(f"cannot read the training episodes of {metrics}: {e}")
    if steps == 0:
        raise TrialFailed(f"{metrics}: no training episode finished, so --objective auc has nothing to score")
    return weighted / steps


def describe(args: argparse.Namespace, score: float, scores: list, greedy: list) -> str:
    """A trial's score as the trial log and the best config's header say it."""
    name = f"{OBJECTIVES[args.objective]} {score:.2f}"
    if args.objective == "auc":
        return (f"{name} (each training episode weighted by its length){of_runs(scores)};"
                f" greedy reward {sum(greedy) / len(greedy):.2f} over {args.eval_episodes} unseen episodes")
    return f"{name} over {args.eval_episodes} unseen episodes{of_runs(scores)}"


def write_best(study, path: pathlib.Path, args: argparse.Namespace) -> None:
    best = study.best_trial
    text = best.user_attrs.get("config_toml")
    if text is None:
        raise TrialFailed(f"trial {best.number} stored no config")
    header = [
        f"# Found by tools/tune.py, study '{study.study_name}', trial {best.number} of "
        f"{len(study.trials)} ({datetime.date.today().isoformat()}):",
        f"# {describe(args, best.value, best.user_attrs.get('seed_scores', []), [best.user_attrs.get('greedy')])}.",
        "# Parameters: " + ", ".join(f"{k} = {flag_value(v)}" for k, v in best.params.items()),
        "",
    ]
    if args.episodes is not None:
        # The trials' budget is not part of the result: train for the base config's episodes.
        episodes = base_episodes(args)
        text = re.sub(r"(?m)^episodes = .*$", f"episodes = {episodes}", text, count=1)
        header.insert(-1, f"# Trials trained for {args.episodes} episodes; train.episodes is the base config's.")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".tmp.{os.getpid()}")
    tmp.write_text("\n".join(header) + text)
    os.replace(tmp, path)


def base_episodes(args: argparse.Namespace) -> int:
    import tomllib

    with open(args.config, "rb") as f:
        value = tomllib.load(f).get("train", {}).get("episodes")
    if value is not None:
        return int(value)
    out = subprocess.run([args.exac, "train", "--help"], capture_output=True, text=True).stdout
    return int(re.search(r"--train\.episodes INT=(\d+)", out).group(1))


def summary_table(study) -> str:
    keys = sorted({k for t in study.trials for k in t.params})
    auc = study.user_attrs.get("objective") == "auc"
    score = "training return | greedy reward" if auc else "reward"
    rows = ["| trial | state | " + score + " | " + " | ".join(keys) + " |", "|" + " --- |" * (3 + auc + len(keys))]
    for t in study.trials:
        value = "" if t.value is None else f"{t.value:.2f}"
        params = [shown(t.params[k]) if k in t.params else "" for k in keys]
        if t.state.name == "PRUNED" and t.intermediate_values:
            step = max(t.intermediate_values)
            value = f"({t.intermediate_values[step]:.1f} at evaluation {step})"
        if auc:  # a pruned trial's last periodic evaluation is a greedy mean
            value = (f" | {value}" if t.state.name == "PRUNED" else
                     value + " | " + ("" if t.user_attrs.get("greedy") is None else f"{t.user_attrs['greedy']:.2f}"))
        rows.append(f"| {t.number} | {t.state.name.lower()} | {value} | " + " | ".join(params) + " |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    try:
        args = parse_args(argv)
        if not os.access(args.exac, os.X_OK):
            raise UsageError(f"exac is not built at '{args.exac}'; build it with: bash tools/setup.sh")
        if not pathlib.Path(args.config).is_file():
            raise UsageError(f"--config '{args.config}' does not exist")
        known = config_keys(args.exac)
        space = load_space(args.space, known)
        fixed = []
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep or key not in known:
                raise UsageError(f"--set '{item}': expected KEY=VALUE with a known config key")
            if key in space:
                raise UsageError(f"--set '{key}' is also in the search space")
            fixed += [f"--{key}", value]
        enqueued = []
        if args.enqueue:
            try:
                enqueued = json.loads(pathlib.Path(args.enqueue).read_text())
            except (OSError, ValueError) as e:
                raise UsageError(f"--enqueue '{args.enqueue}': {e}")
            if not isinstance(enqueued, list) or not all(isinstance(x, dict) for x in enqueued):
                raise UsageError(f"--enqueue '{args.enqueue}' must hold a JSON list of objects")
            for params in enqueued:
                unknown = set(params) - set(space)
                if unknown:
                    raise UsageError(f"--enqueue: {', '.join(sorted(unknown))} not in the search space")
        try:
            import optuna
        except ImportError:
            raise UsageError("Optuna is not installed: apt-get install python3-optuna (tools/setup.sh does)")

        out = pathlib.Path(args.out)
        study_dir = out / args.study
        study_dir.mkdir(parents=True, exist_ok=True)
        url = args.storage or f"sqlite:///{out / (args.study + '.db')}"
        # Optuna would log each failed trial's traceback; report_failure prints one line instead.
        optuna.logging.set_verbosity(optuna.logging.ERROR)
        if args.worker:  # the heartbeat's stale-trial check is marked experimental in Optuna 3.1
            import warnings
            warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
        storage = open_storage(url, args.worker)
        pruner = (optuna.pruners.NopPruner() if args.no_prune else
                  optuna.pruners.MedianPruner(n_startup_trials=args.pruner_startup_trials,
                                              n_warmup_steps=args.pruner_warmup_steps))
        study = create_study(optuna, args, storage, pruner)
        keep_objective(study, args)
        for params in enqueued:
            study.enqueue_trial(params, skip_if_exists=True)
        if args.launcher == "slurm" and not args.worker:
            return launch_slurm(args, argv, url, storage, study_dir)
    except UsageError as e:
        fail(str(e))

    objective = Objective(args, space, study_dir, fixed)

    def on_signal(signum, frame):
        objective.stopping.set()
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    print(f"tune.py: study '{args.study}' in {url}: {len(study.trials)} trials so far; "
          f"this process runs {args.n_trials or 'unlimited'} more"
          + (f" (or stops after {args.timeout:.0f} s)" if args.timeout else ""), flush=True)
    start = time.monotonic()
    interrupted = False
    try:
        study.optimize(objective, n_trials=args.n_trials or None, timeout=args.timeout, n_jobs=args.jobs,
                       catch=(TrialFailed,), callbacks=[report_failure(objective)])
    except KeyboardInterrupt:
        objective.stopping.set()
        interrupted = True
    elapsed = time.monotonic() - start
    rc = finish(args, storage, study_dir, f"this process ran for {elapsed:.0f} s")
    return 130 if interrupted and rc == 0 else rc


def finish(args: argparse.Namespace, storage, study_dir: pathlib.Path, ran: str) -> int:
    """The study's table (printed, and OUT/STUDY/trials.md) and its best config."""
    import optuna

    study = optuna.load_study(study_name=args.study, storage=storage)
    table = summary_table(study)
    print(table)
    (study_dir / "trials.md").write_text(table + "\n")
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    states = {}
    for t in study.trials:
        states[t.state.name.lower()] = states.get(t.state.name.lower(), 0) + 1
    print(f"tune.py: {len(study.trials)} trials ({', '.join(f'{n} {s}' for s, n in sorted(states.items()))}); "
          f"{ran}")
    if not complete:
        print("tune.py: no trial completed, so there is no best config", file=sys.stderr)
        return 1
    best_path = pathlib.Path(args.best_config) if args.best_config else study_dir / "best.toml"
    try:
        write_best(study, best_path, args)
    except TrialFailed as e:
        fail(str(e), 1)
    best = study.best_trial
    print(f"tune.py: best trial {best.number}: {OBJECTIVES[args.objective]} {best.value:.2f}; config: {best_path}\n"
          f"  train it: {args.exac} train --config {best_path} --out runs/tuned")
    return 0


# Options of the launcher that a worker does not take (each with its value).
LAUNCHER_ONLY = ("--launcher", "--workers", "--slurm-args", "--slurm-poll", "--enqueue")


def launch_slurm(args: argparse.Namespace, argv: list[str], url: str, storage, study_dir: pathlib.Path) -> int:
    """Submits --workers tasks that run this search's trials on one storage, waits, then summarises."""
    import optuna

    slurm_dir = study_dir / "slurm"
    slurm_dir.mkdir(parents=True, exist_ok=True)
    worker = []
    skip = False
    for word in argv:
        if skip:
            skip = False
        elif word in LAUNCHER_ONLY:
            skip = True
        elif not word.startswith(tuple(o + "=" for o in LAUNCHER_ONLY)):
            worker.append(word)
    # Paths as every node sees them (the same shared filesystem); the last of a repeated option wins.
    worker += ["--exac", os.path.abspath(args.exac), "--config", os.path.abspath(args.config),
               "--out", os.path.abspath(args.out), "--storage", url, "--launcher", "local", "--worker"]
    if args.space:
        worker += ["--space", os.path.abspath(args.space)]
    if args.best_config:
        worker += ["--best-config", os.path.abspath(args.best_config)]
    # Each worker samples with its own seed (the same seed would repeat the same first trials).
    script = ("#!/bin/sh\n# Written by tools/tune.py --launcher slurm: one worker of the search per array task.\n"
              f"exec /usr/bin/python3 {shlex.quote(str(pathlib.Path(__file__).resolve()))} "
              + " ".join(shlex.quote(w) for w in worker)
              + f' --seed "$(({args.seed} + SLURM_ARRAY_TASK_ID))"\n')
    path = slurm_dir / "worker.sh"
    tmp = path.with_name(path.name + f".tmp.{os.getpid()}")
    tmp.write_text(script)
    tmp.chmod(0o755)
    os.replace(tmp, path)
    name = f"exac-tune-{args.study}"
    cmd = ["sbatch", "--parsable", f"--array=0-{args.workers - 1}", f"--job-name={name}",
           f"--output={slurm_dir}/%A_%a.out", f"--cpus-per-task={args.jobs}", *args.slurm_words, str(path)]
    sub = subprocess.run(cmd, capture_output=True, text=True)
    job = sub.stdout.strip().split(";")[0]
    if sub.returncode != 0 or not job.isdigit():
        lines = [l.removeprefix("sbatch: error: ").removeprefix("sbatch: ") for l in sub.stderr.splitlines()
                 if l.strip() and not l.startswith("Try ")]
        raise UsageError("sbatch could not submit the workers: " + ("; ".join(lines) or "no message"))
    print(f"tune.py: submitted {args.workers} workers as Slurm job {job} (squeue --me --name {name}; "
          f"output in {slurm_dir}); each runs {args.n_trials or 'unlimited'} trials", flush=True)
    start = time.monotonic()
    seen = None
    failures = 0
    try:
        while True:
            time.sleep(args.slurm_poll)
            q = subprocess.run(["squeue", "--me", "-h", "-r", "-j", job, "-o", "%K %T"], capture_output=True,
                               text=True)
            if q.returncode != 0 and "Invalid job id" not in q.stderr:
                failures += 1
                if failures >= 3:
                    fail(f"squeue failed three times in a row: {q.stderr.strip()[:200]}; the workers may still "
                         f"run (squeue --me --name {name})", 1)
                continue
            failures = 0
            states = {}
            for t in optuna.load_study(study_name=args.study, storage=storage).trials:
                states[t.state.name.lower()] = states.get(t.state.name.lower(), 0) + 1
            if states != seen and not args.quiet:
                print("tune.py: trials so far: " + (", ".join(f"{n} {s}" for s, n in sorted(states.items()))
                                                      or "none"), flush=True)
                seen = states
            if q.returncode != 0 or not q.stdout.strip():
                break
    except KeyboardInterrupt:
        print(f"tune.py: stopped waiting; the workers go on (squeue --me --name {name}); cancel them with "
              f"scancel --me --name {name}", file=sys.stderr)
        return 130
    return finish(args, storage, study_dir, f"the {args.workers} workers ran for {time.monotonic() - start:.0f} s")


def report_failure(objective: Objective):
    def callback(study, trial):
        if trial.state.name == "FAIL":
            reason = trial.user_attrs.get("fail_reason") or "see its log"
            with objective.lock:
                print(f"tune.py: trial {trial.number} failed: {reason}", file=sys.stderr, flush=True)
    return callback


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
