"""exac.train: exac's trainer from Python, into the same run directory `exac train` writes.
docs/python.md, "Training"."""

import os


def train(config=None, out=None, overrides=None, resume=None, progress=None, progress_every=1.0):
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

    Ctrl-C stops the run at a resumable point: latest.pt is written, then KeyboardInterrupt is
    raised, naming how to resume. An exception raised by progress stops the run the same way and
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
    return _torch.train(config or "", os.fspath(out) if out is not None else "", text,
                        os.fspath(resume) if resume is not None else "", progress, float(progress_every))
