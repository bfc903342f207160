"""exac.train: exac's trainer from Python, into the same run directory `exac train` writes.
docs/python.md, "Training"."""

import os
import signal
import threading

from . import external


def _recorded_env(path, what):
    """The env.name a TOML config (a run's config.toml) gives, or None."""
    import tomllib

    try:
        with open(path, "rb") as f:
            return tomllib.load(f).get("env", {}).get("name")
    except FileNotFoundError:
        return None
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{what} {path}: {e}") from None


class _CtrlC:
    """While exac trains in the main thread: the first Ctrl-C only asks the run to stop at its next
    resumable point (so that it never lands inside a Python environment's step), the second
    interrupts at once, as Python's default handler does."""

    def __init__(self):
        self.pressed = False
        self.previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self.previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.pressed:
            signal.signal(signal.SIGINT, self.previous)
            raise KeyboardInterrupt
        self.pressed = True

    def __exit__(self, *exc):
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        return False


def train(config=None, out=None, overrides=None, resume=None, progress=None, progress_every=1.0, env=None):
    """Trains an agent into a run directory, as `exac train` does (config.toml, metrics.csv,
    updates.csv, evals.csv, latest.pt, best.pt, summary.json), with the GIL released.

        exac.train(config="models/configs/model1.toml", out="runs/m1",
                   overrides={"env.name": "CartPole-v1", "env.mask_velocity": True, "train.max_env_steps": 100000},
                   progress=print)
        exac.train(resume="runs/m1", overrides={"train.episodes": 20000})   # continue or extend

    config: a TOML config file (None: exac's defaults). overrides: config keys as `exac train`
    takes them as flags (train.lr, model.memory, env.noise_std, ...), values as Python bools,
    numbers or strings. resume: a run directory to continue from its latest.pt (only
    train.episodes may then be overridden). progress: called with a dict (episodes,
    target_episodes, env_steps, updates, wall_s, recent_mean_reward, evals, best_eval, last_eval)
    at most every progress_every seconds.

    env: your own environment, as a factory (a callable that returns a Gymnasium environment) or
    "module:factory" (docs/python.md, "Your own environment"): the run records it as
    "python:module:factory", and resume= takes env= again unless that name imports.

    Ctrl-C stops the run at a resumable point: latest.pt is written, then KeyboardInterrupt is
    raised, naming how to resume (a second Ctrl-C interrupts at once). An exception raised by
    your environment stops the run with its traceback and a note naming the latest.pt it can be
    resumed from. An exception raised by progress stops the run the same way and
    is raised after the checkpoint. Returns the run's final progress with outcome ("finished" or
    "reached_stop_reward"), dir, checkpoint and best (None without a periodic evaluation).
    Bad arguments raise ValueError or TypeError naming them; nothing is written then.
    """
    from . import _option_text, _torch

    if config is not None:
        config = os.fspath(config)
        if not os.path.isfile(config):
            raise FileNotFoundError(f"no such config file: {config}")
    if overrides is None:
        overrides = {}
    if not isinstance(overrides, dict):
        raise TypeError(f"overrides must be a dict of config keys, got {type(overrides).__name__}")
    text = {}
    for key, value in overrides.items():
        if not isinstance(key, str):
            raise TypeError(f"override keys are config keys such as 'train.lr', got {key!r}")
        text[key] = _option_text(key, value)
    if isinstance(progress_every, bool) or not isinstance(progress_every, (int, float)):
        raise TypeError("progress_every must be a number of seconds")
    if resume is not None:
        recorded = _recorded_env(os.path.join(os.fspath(resume), "config.toml"), "run")
        if recorded is not None:
            external.ensure(recorded, env, f"the run in {os.fspath(resume)}")
        elif env is not None:
            raise ValueError(f"{os.fspath(resume)} holds no run (no config.toml) to resume with env=")
    elif env is not None:
        if "env.name" in text:
            raise ValueError("give env= or overrides['env.name'], not both")
        text["env.name"] = external.register(env)
    else:
        recorded = text.get("env.name") or (_recorded_env(config, "config") if config else None)
        if recorded is not None and recorded.startswith(external.PREFIX):
            external.ensure(recorded, None, "the config")
    with _CtrlC() as ctrl_c:
        return _torch.train(config or "", os.fspath(out) if out is not None else "", text,
                            os.fspath(resume) if resume is not None else "", progress, float(progress_every),
                            lambda: ctrl_c.pressed)
