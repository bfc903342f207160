"""python3 -m exac: exac's train, evaluate and explain from the command line, with your own
environment. docs/python.md, "From the command line".

    python3 -m exac train --config models/configs/model1.toml --out runs/mine --env mypkg.envs:make \
        --train.max_env_steps 100000
    python3 -m exac train --resume runs/mine --env mypkg.envs:make
    python3 -m exac evaluate runs/mine/latest.pt --episodes 100
    python3 -m exac explain runs/mine/latest.pt --out runs/mine/explain

--env names a factory as module:factory (the module importable from the current directory or
PYTHONPATH). Config keys are flags as for `exac train` (--train.lr 0.001, --model.memory carried).
Exit codes: 0 done, 1 failed (an exception of your environment: its traceback), 2 bad usage,
130 interrupted (Ctrl-C; the run directory is resumable).
"""

import argparse
import os
import sys
import time
import traceback


def _overrides(rest, parser):
    """--key value and --key=value pairs (config keys) into a dict of text."""
    out = {}
    i = 0
    while i < len(rest):
        arg = rest[i]
        if not arg.startswith("--") or len(arg) == 2:
            parser.error(f"unexpected argument {arg!r} (config keys are given as --section.key VALUE)")
        key, eq, value = arg[2:].partition("=")
        if not eq:
            if i + 1 >= len(rest):
                parser.error(f"--{key} needs a value")
            value = rest[i + 1]
            i += 1
        if "." not in key:
            parser.error(f"unknown option --{key} (config keys are section.key: train.lr, model.memory, ...)")
        out[key] = value
        i += 1
    return out


class _Progress:
    """One line every `every` seconds, as exac train prints when its output is not a terminal."""

    def __init__(self, every):
        self.every = every
        self.last = time.monotonic()

    def __call__(self, p):
        now = time.monotonic()
        if now - self.last < self.every:
            return
        self.last = now
        rate = p["env_steps"] / p["wall_s"] if p["wall_s"] > 0 else 0.0
        reward = f"sampled reward (recent mean) {p['recent_mean_reward']:.4g}" if p["episodes"] else "no episode ended yet"
        print(f"episode {p['episodes']}/{p['target_episodes']} | env steps {p['env_steps']} | {reward} | "
              f"{rate:.0f} env steps/s | {p['wall_s']:.0f} s", flush=True)


def _train(args, overrides):
    import exac

    result = exac.train(config=args.config, out=args.out, resume=args.resume, overrides=overrides,
                        env=args.env, progress=_Progress(args.progress_every), progress_every=0.0)
    rate = result["env_steps"] / result["wall_s"] if result["wall_s"] > 0 else 0.0
    print(f"{result['outcome'].replace('_', ' ')} after {result['episodes']} episodes, {result['env_steps']} env "
          f"steps, {result['wall_s']:.1f} s ({rate:.0f} env steps/s)")
    if result["evals"]:
        print(f"evaluation: best mean reward {result['best_eval']:.4g}, last {result['last_eval']:.4g}")
    print(f"checkpoint: {result['checkpoint']}")
    if result["best"]:
        print(f"best:       {result['best']}")
    return 0


def _evaluate(args, overrides):
    import numpy as np

    import exac

    if overrides:
        raise ValueError("evaluate takes no config keys")
    agent = exac.load(args.checkpoint, env=args.env)
    rewards = agent.evaluate(episodes=args.episodes, seed=args.seed, greedy=not args.sample)
    print(f"{args.episodes} {'sampled' if args.sample else 'greedy'} episodes on {agent.env_id}: mean reward "
          f"{np.mean(rewards):.4g} +- {np.std(rewards):.4g} (min {np.min(rewards):.4g}, max {np.max(rewards):.4g})")
    return 0


def _explain(args, overrides):
    import exac

    if overrides:
        raise ValueError("explain takes no config keys")
    result = exac.explain(args.checkpoint, args.out, episodes=args.episodes, horizon=args.horizon, env=args.env,
                          progress=lambda line: print(line, flush=True))
    for reading in result["readings"]:
        print(reading)
    print(f"report: {result['report']} ({result['seconds']:.1f} s)")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m exac", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    train = commands.add_parser("train", help="train into a run directory (as exac train)")
    train.add_argument("--config", help="TOML config ([env], [model], [train]); see models/configs/")
    train.add_argument("--out", help="run directory to create")
    train.add_argument("--resume", help="continue the run in this directory from its latest.pt")
    train.add_argument("--progress-every", type=float, default=10.0, metavar="S",
                       help="seconds between progress lines (default 10)")
    evaluate = commands.add_parser("evaluate", help="play greedy episodes with a checkpoint (as exac evaluate)")
    evaluate.add_argument("checkpoint")
    evaluate.add_argument("--episodes", type=int, default=100)
    evaluate.add_argument("--seed", type=int, default=1000000, help="episode i is seeded seed + i")
    evaluate.add_argument("--sample", action="store_true", help="sample actions instead of the greedy ones")
    explain = commands.add_parser("explain", help="write a checkpoint's explanation report (as exac explain)")
    explain.add_argument("checkpoint")
    explain.add_argument("--out", required=True, help="directory of the report")
    explain.add_argument("--episodes", type=int, default=10)
    explain.add_argument("--horizon", type=int, help="carried memory's explanation window (default 32)")
    for command in (train, evaluate, explain):
        command.add_argument("--env", metavar="MODULE:FACTORY",
                             help="your own environment's factory (needed unless the run records an importable one)")
    args, rest = parser.parse_known_args(argv)
    overrides = _overrides(rest, commands.choices[args.command])
    sys.path.insert(0, os.getcwd())  # --env mymodule:make finds mymodule.py here, as python3 -m does
    run = {"train": _train, "evaluate": _evaluate, "explain": _explain}[args.command]
    try:
        return run(args, overrides)
    except KeyboardInterrupt as e:
        print(f"exac: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - every failure ends as one message and an exit code
        if any("exac: training stopped" in n for n in getattr(e, "__notes__", [])) or _raised_by_user_code(e):
            traceback.print_exc()
            return 1
        print(f"exac: error: {e}", file=sys.stderr)
        return 2 if isinstance(e, (ValueError, TypeError, FileNotFoundError, ImportError, AttributeError)) else 1


def _raised_by_user_code(e):
    """Whether the exception comes from outside exac (the user's environment or factory)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frames = traceback.extract_tb(e.__traceback__)
    return bool(frames) and not os.path.abspath(frames[-1].filename).startswith(here)


if __name__ == "__main__":
    sys.exit(main())
