"""exac.explain: exac explain's report of a checkpoint from Python. docs/python.md, "Explanations"."""

import os

from . import external


def explain(checkpoint, out, episodes=10, seed=2000000, horizon=None, clusters=3, env=None, progress=None):
    """Writes exac explain's report of a checkpoint into the directory out (report.html, explain.json,
    the tables and figures), as `exac explain CHECKPOINT --out OUT` does, with the GIL released.

    episodes greedy episodes are played (episode i seeded seed + i, unseen in training and
    evaluation); horizon: carried memory's explanation window (None: 32); clusters: k of the
    k-means of the hidden states. env: for a checkpoint trained on your own environment, its
    factory (or "module:factory"), needed unless the name it records imports. progress: called
    with one line of text per stage. Returns a dict: report (the path of report.html), written
    (every file, relative to out), readings (the report's plain-language sentences), unrendered
    (figures left as scripts) and seconds.
    """
    from . import _torch

    for key, value in (("episodes", episodes), ("seed", seed), ("clusters", clusters)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{key} must be an int, got {type(value).__name__}")
    if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int)):
        raise TypeError(f"horizon must be an int, got {type(horizon).__name__}")
    checkpoint = os.fspath(checkpoint)
    if not os.path.isfile(checkpoint):
        raise FileNotFoundError(f"no such checkpoint: {checkpoint}")
    external.ensure(_torch.recorded_env(checkpoint), env, checkpoint)
    return _torch.explain(checkpoint, os.fspath(out), episodes, seed, horizon or 0, clusters, progress)
