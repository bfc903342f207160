"""Trained agents from Python: exac.load(path) for a checkpoint (exac train's .pt) or an export
(exac export's TorchScript file). docs/python.md, "Agents"."""

import copy
import os

import numpy as np

from . import external as _external
from . import spaces as _spaces


def _core():
    # LibTorch is loaded only when an agent is.
    from . import _torch

    return _torch


class Agent:
    """A trained exac agent: act, value and evaluate as the command line does.

    Each row of a batch of observations is one stream (an episode). A recurrent agent reads each
    stream's recent observations (window memory) or its carried state (carried memory); the agent
    keeps that context for you between calls (agent.reset() forgets it), or you pass it yourself:

        action = agent.act(obs)                                   # obs [F] -> an int
        actions = agent.act(obs_batch, episode_start=starts)     # obs [B, F] -> int64 [B]
        actions, state = agent.act(obs_batch, state=state)       # explicit context, returned updated
        values = agent.value(obs_batch)                          # the critic, in reward units
        mean, std = agent.distribution(obs_batch)                # continuous actions: the Gaussian
        rewards = agent.evaluate(episodes=100)                   # as `exac evaluate`

    episode_start (bool [B]) marks the streams whose episode begins with this observation (their
    context is cleared first), as Stable-Baselines3's predict takes it.
    """

    def __init__(self, core, seed, mode_given=False):
        self._core = core
        self._core_module = _core()
        self._mode_given = mode_given
        info = core.info
        self.info = info
        self.observation_space = _spaces.box(info["observation_size"])
        self.continuous = bool(info.get("continuous", False))
        if self.continuous:
            self.action_space = _spaces.action_space(
                {"continuous": True, "n": info["num_actions"], "low": info["action_low"], "high": info["action_high"]})
            self._low = np.asarray(info["action_low"], dtype=np.float64)
            self._high = np.asarray(info["action_high"], dtype=np.float64)
            self._std = np.exp(np.asarray(info["log_std"], dtype=np.float64))
        else:
            self.action_space = _spaces.discrete(info["num_actions"])
        self._state = None
        from . import _exac

        self._rng = _exac.Rng(seed)

    @property
    def env_id(self):
        """The environment the agent was trained on."""
        return self.info["env_id"]

    @property
    def memory(self):
        """'window' (each decision reads the last window_length observations) or 'carried'."""
        return self.info["memory"]

    def reset(self):
        """Forget the context the agent keeps: the next call starts new streams."""
        self._state = None

    def initial_state(self, rows):
        """A fresh context for `rows` streams (every one at an episode's start)."""
        return self._core.initial_state(int(rows))

    def _context(self, rows, state, episode_start):
        explicit = state is not None
        if explicit:
            if not isinstance(state, _core().AgentState):
                raise TypeError("state must be an exac.AgentState (from initial_state or a previous call), got "
                                + type(state).__name__)
            if state.rows != rows:
                raise ValueError(f"the state holds {state.rows} streams, the observations {rows}")
        else:
            if self._state is None:
                self._state = self._core.initial_state(rows)
            elif self._state.rows != rows:
                raise ValueError(f"the agent holds the context of {self._state.rows} streams, the observations "
                                 f"are {rows}: call agent.reset() to start new ones, or pass state=")
            state = self._state
        if episode_start is not None:
            self._core.reset_rows(state, np.asarray(episode_start, dtype=bool).reshape(-1))
        return state, explicit

    def _rows(self, obs):
        """Streams in obs: 1 for an observation [F], B for a batch [B, F]; anything else is refused."""
        a = np.asarray(obs)
        rows = 1 if a.ndim == 1 else (a.shape[0] if a.ndim == 2 else 0)
        if rows < 1:
            f = self.info["observation_size"]
            raise ValueError(f"observations must have shape ({f},) or (B, {f}), got {np.shape(obs)}")
        return rows

    def act(self, obs, state=None, episode_start=None, greedy=True):
        """The action for each stream after this observation: the argmax of the policy (greedy), or
        a sample from it drawn with exac's generator (seeded by exac.load's seed). Continuous
        actions: the Gaussian's mean (greedy) or mean + std * z, clipped to the bounds, as exac
        evaluate applies them.

        Returns an int for one observation [F], int64 [B] for a batch (continuous: float64 [A] and
        [B, A]); with state=..., a pair (actions, state) where state is the updated context (the
        one passed is left unchanged).
        """
        rows = self._rows(obs)
        if state is not None:
            state = copy.copy(state)
        ctx, explicit = self._context(rows, state, episode_start)
        probs, _, single = self._core.step(obs, ctx)
        if self.continuous:
            values = probs.astype(np.float64)
            if not greedy:
                z = np.array([[self._rng.normal() for _ in range(values.shape[1])] for _ in range(values.shape[0])])
                values = values + self._std * z
            values = np.clip(values, self._low, self._high)
            out = values[0] if single else values
            return (out, ctx) if explicit else out
        if greedy:
            actions = probs.argmax(axis=1).astype(np.int64)
        else:
            u = np.array([self._rng.uniform() for _ in range(probs.shape[0])])
            cdf = np.cumsum(probs, axis=1)
            actions = np.minimum((cdf < u[:, None] * cdf[:, -1:]).sum(axis=1), probs.shape[1] - 1).astype(np.int64)
        out = int(actions[0]) if single else actions
        return (out, ctx) if explicit else out

    def probabilities(self, obs, state=None, episode_start=None):
        """The policy's action probabilities [B, A] ([A] for one observation), without advancing the
        context the agent keeps (an explicit state is not changed either)."""
        if self.continuous:
            raise ValueError(f"{self.env_id} takes continuous actions: a Gaussian policy has no action "
                             "probabilities; agent.distribution(obs) gives its mean and standard deviation")
        probs, _ = self._peek(obs, state, episode_start)
        return probs

    def distribution(self, obs, state=None, episode_start=None):
        """Continuous actions: the Gaussian policy's (mean, std), each float64 [B, A] ([A] for one
        observation), before any clipping, without advancing the context."""
        if not self.continuous:
            raise ValueError(f"{self.env_id} takes discrete actions: agent.probabilities(obs) gives the policy")
        mean, _ = self._peek(obs, state, episode_start)
        mean = np.asarray(mean, dtype=np.float64)
        return mean, np.broadcast_to(self._std, mean.shape).copy()

    def value(self, obs, state=None, episode_start=None):
        """The critic's value of each stream after this observation, in reward units (as `exac act
        --probs`), without advancing the context (an explicit state is not changed either)."""
        _, values = self._peek(obs, state, episode_start)
        return values

    def _peek(self, obs, state, episode_start):
        rows = self._rows(obs)
        if state is None and self._state is None:
            ctx = self._core.initial_state(rows)
        else:
            base = state if state is not None else self._state
            if base.rows != rows:
                raise ValueError(f"the state holds {base.rows} streams, the observations {rows}")
            ctx = copy.copy(base)
        if episode_start is not None:
            self._core.reset_rows(ctx, np.asarray(episode_start, dtype=bool).reshape(-1))
        probs, values, single = self._core.step(obs, ctx)
        return (probs[0], float(values[0])) if single else (probs, values.astype(np.float64))

    def evaluate(self, env=None, episodes=100, seed=1000000, greedy=True, **options):
        """Plays `episodes` whole episodes as `exac evaluate` does and returns their rewards
        (float64 [episodes]): episode i seeded seed + i, on the agent's own environment, or on `env`
        (a name of the same family) with `options` (as exac.make takes them). An agent trained on
        your own environment takes its factory as env= (the one exac.load was given is kept)."""
        from . import _option_text

        if isinstance(episodes, bool) or not isinstance(episodes, int):
            raise TypeError(f"episodes must be an int, got {type(episodes).__name__}")
        if env is not None and not isinstance(env, str):
            if not callable(env):
                raise TypeError(f"env must be an environment's name or a factory, got a {type(env).__name__}")
            if not self.env_id.startswith(_external.PREFIX):
                raise ValueError(f"this agent was trained on exac's {self.env_id}; a factory is for an agent "
                                 "trained on your own environment")
            _external.register(env, self.env_id)
            env = None
        text = {k: _option_text(k, v) for k, v in options.items()}
        return self._core.evaluate(env or "", text, episodes, seed, not greedy)

    def saliency(self, method="grad", target="policy", episodes=10, seed=2000000, horizon=None):
        """The saliency maps `exac saliency` computes (eq. 25 of the paper): plays `episodes` greedy
        episodes (episode i seeded seed + i, unseen in training and evaluation) and differentiates
        the chosen action's log-probability (target "policy") or the value ("value") with respect to
        each normalised input of every decision, by |gradient| ("grad") or integrated gradients
        ("ig", from a zero window).

        Returns a dict of NumPy arrays: maps [N, T, F] (N recorded steps, T the window or, for
        carried memory, the horizon of the last `horizon` observations, 32 by default; F the
        variables), importance [F] (|maps| summed over T, averaged over steps, normalised to sum to
        1: the numbers `exac saliency` prints), variables, episode and step [N], observations
        [N, F] (raw), actions [N], episode_rewards, and with T > 1 lag (mass [T] by lag, 0 the
        newest; median; p90). A checkpoint only, in its own mode.
        """
        if self.info["source"] != "checkpoint":
            raise ValueError("saliency needs a checkpoint (the file exac export was made from), not an export")
        if self._mode_given:
            raise ValueError("saliency explains the checkpoint in its own mode; load it without mode=")
        if isinstance(episodes, bool) or not isinstance(episodes, int):
            raise TypeError(f"episodes must be an int, got {type(episodes).__name__}")
        if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int)):
            raise TypeError(f"horizon must be an int, got {type(horizon).__name__}")
        return self._core_module.saliency(self.info["path"], method, target, episodes, seed, horizon or 0)

    def __repr__(self):
        i = self.info
        return f"exac.Agent({i['path']!r}: {i['model_kind']} {i['memory']}, {i['env_id']})"


def load(path, mode=None, seed=0, env=None):
    """Loads a checkpoint (exac train's .pt) or an export (exac export's TorchScript file).

    mode: model4's path, "bi", "uni" or "dual" (a checkpoint only; None: the file's own). seed:
    the generator of act(greedy=False). env: for an agent trained on your own environment, its
    factory (or "module:factory"), needed unless the name the file records imports. Raises
    FileNotFoundError for a missing file, RuntimeError for a file that is neither, ValueError for
    a bad mode.
    """
    from . import _seed

    seed = _seed(seed)
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no such checkpoint or export: {path}")
    _external.ensure(_core().recorded_env(path), env, path)
    return Agent(_core().AgentCore.load(path, mode or ""), seed, mode_given=mode is not None)
