"""exac from Python: exac's native environments with Gymnasium's conventions, and trained agents.

    import exac
    env = exac.make("CartPole-v1", seed=0)                 # one environment (Gymnasium's Env methods)
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(1)

    envs = exac.make("CartPole-v1", num_envs=64, seed=0)   # a vector environment (Gymnasium's VectorEnv)
    obs, infos = envs.reset()                              # obs: float32 [64, 4]
    obs, rewards, terminated, truncated, infos = envs.step(actions)   # actions: int [64]

    exac.train(config="models/configs/model1.toml", out="runs/m1", overrides={"env.name": "CartPole-v1"})
    agent = exac.load("runs/m1/latest.pt")                 # a checkpoint or an export
    action = agent.act(obs[0])                             # keeps each stream's window or state

    exac.train(config="models/configs/model1.toml", out="runs/mine", env=my_module.make)   # your own env
    exac.explain("runs/mine/latest.pt", "runs/mine/explain")                              # its report

The environments are exac's own C++ ones (`exac.envs()` lists them, `exac envs` on the command line
describes them), stepped in C++ with the GIL released; env= takes your own Gymnasium environment's
factory instead (`python3 -m exac train --env MODULE:FACTORY` from a shell). Spaces are
gymnasium.spaces objects when gymnasium is importable, otherwise exac.spaces objects with the same
attributes. docs/python.md is the guide: seeding, autoreset, options, your own environment, errors.
"""

from . import _exac
from . import spaces as _spaces
from .agent import Agent, load
from .train import train
from .explain import explain

__version__ = _exac.__version__
Rng = _exac.Rng

__all__ = ["Agent", "Env", "Rng", "VectorEnv", "__version__", "envs", "explain", "load", "make", "train"]


def _option_text(key, value):
    """An option's value as the text exac's configs use (booleans true/false, numbers round-trip)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return repr(value) if isinstance(value, float) else str(value)
    raise TypeError(f"option {key} must be a bool, a number or a string, got {type(value).__name__}")


def _seed(seed, what="seed"):
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise TypeError(f"{what} must be an int, got {type(seed).__name__}")
    if seed < 0 or seed >= 2**64:
        raise ValueError(f"{what} must be in [0, 2**64), got {seed}")
    return seed


def _fresh_seed():
    # Gymnasium seeds an unseeded environment from the operating system's entropy.
    import secrets

    return secrets.randbits(63)


def envs():
    """The registered environments: a list of dicts with id, summary, family, reward_threshold and
    options (key, default, help), as `exac envs` prints them."""
    return [dict(s, options=[dict(zip(("key", "default", "help"), o)) for o in s["options"]])
            for s in _exac.env_specs()]


class _Described:
    """What both environment classes say about their env (from the core's description)."""

    @property
    def id(self):
        """The registered name."""
        return self._core.id

    @property
    def options(self):
        """Every option of the environment as text, its defaults included."""
        return dict(self._core.options)

    @property
    def observation_names(self):
        return list(self._core.observation_names)

    @property
    def action_names(self):
        return list(self._core.action_names)

    @property
    def unwrapped(self):
        return self

    def _reset(self, seed, options):
        if options:
            raise ValueError("exac environments take their options at make(), not at reset()")
        return self._core.reset(None if seed is None else _seed(seed)), {}

    def close(self):
        pass


class Env(_Described, _spaces.EnvBase):
    """One native environment with Gymnasium's Env methods: reset(seed=None, options=None) returns
    (observation, info), step(action) returns (observation, reward, terminated, truncated, info).

    Stepping past an episode's end raises RuntimeError: reset first. The observation is float32 of
    shape observation_space.shape; the reward a float. `physical_state()` is the simulated state
    (Gymnasium's `state`), `ground_truth()` what exac explain probes for.
    """

    metadata = {"render_modes": []}
    render_mode = None

    def __init__(self, core):
        self._core = core
        self.observation_space = _spaces.box(len(core.observation_names))
        self._continuous = core.action_space["continuous"]
        self.action_space = _spaces.action_space(core.action_space)

    def reset(self, *, seed=None, options=None):
        return self._reset(seed, options)

    def step(self, action):
        if self._continuous:
            obs, reward, terminated, truncated = self._core.step_continuous(action)
        else:
            obs, reward, terminated, truncated = self._core.step(_spaces.discrete_action(action))
        return obs, reward, terminated, truncated, {}

    def physical_state(self):
        return list(self._core.physical_state())

    def ground_truth(self):
        return list(self._core.ground_truth())

    def __repr__(self):
        return f"exac.Env({self.id!r})"


class VectorEnv(_Described, _spaces.VectorEnvBase):
    """num_envs native environments stepped together, with Gymnasium 1.x's VectorEnv conventions.

    reset(seed=None) returns (observations, infos): observations float32 [num_envs, F]; with a seed S,
    env i is reseeded S + i (as exac's trainer seeds its envs). step(actions) takes an integer array
    [num_envs] (continuous actions: a float array [num_envs, n]) and returns (observations, rewards float64, terminated bool, truncated bool, infos).

    Autoreset (autoreset_mode at make):
      "next_step" (Gymnasium 1.x's default): the step that ends an episode returns its last
        observation with terminated or truncated set; the following step() ignores that env's
        action, resets it, and returns the new episode's first observation with reward 0 and both
        flags false.
      "same_step": the ending step resets at once and returns the new episode's first observation;
        the ended episode's last observation is infos["final_obs"][i] (infos["_final_obs"] marks
        which envs ended), as Gymnasium's SAME_STEP mode.
    """

    metadata = {"autoreset_mode": "next_step"}
    render_mode = None

    def __init__(self, core):
        self._core = core
        self.num_envs = core.num_envs
        self.single_observation_space = _spaces.box(core.observation_size)
        self.single_action_space = _spaces.action_space(core.action_space)
        self.observation_space = _spaces.box(core.observation_size, num_envs=core.num_envs)
        self.action_space = _spaces.action_space(core.action_space, core.num_envs)
        self.metadata = {"autoreset_mode": _spaces.autoreset_mode(core.autoreset_mode)}

    def reset(self, *, seed=None, options=None):
        return self._reset(seed, options)

    def step(self, actions):
        obs, rewards, terminated, truncated, finals = self._core.step(actions)
        infos = {}
        if finals is not None:
            import numpy as np

            ended = terminated | truncated
            if ended.any():
                final_obs = np.empty(self.num_envs, dtype=object)
                for i in np.flatnonzero(ended):
                    final_obs[i] = finals[i]
                infos = {"final_obs": final_obs, "_final_obs": ended}
        return obs, rewards, terminated, truncated, infos

    def __repr__(self):
        return f"exac.VectorEnv({self.id!r}, num_envs={self.num_envs})"


def make(id, num_envs=None, seed=None, autoreset_mode="next_step", **options):
    """An exac environment by name, with its options as keywords (`exac envs` lists both):

        exac.make("CartPole-v1", seed=0, mask_velocity=True)               # an Env
        exac.make("RepeatFirst-v0", num_envs=16, seed=0, difficulty="medium")  # a VectorEnv

    seed: the first reset's seed (env i of a VectorEnv: seed + i); None draws one from the
    operating system, as Gymnasium does for an unseeded environment. num_envs None gives one Env;
    an int gives a VectorEnv with that many. autoreset_mode: "next_step" or "same_step" (VectorEnv).
    A name or option that does not exist, or a value that does not fit, raises ValueError naming it.
    """
    if not isinstance(id, str):
        raise TypeError(f"id must be a string such as 'CartPole-v1', got {type(id).__name__}")
    seed = _fresh_seed() if seed is None else _seed(seed)
    spec = next((s for s in _exac.env_specs() if s["id"] == id), None)
    if spec is not None:  # an unknown id: the core's error lists the known ones
        known = [o[0] for o in spec["options"]]
        for key in options:
            if key not in known and key != "normalize":  # the core explains normalize
                raise ValueError(f"{id} has no option '{key}' (its options: {', '.join(known)})")
    text = {k: _option_text(k, v) for k, v in options.items()}
    if num_envs is None:
        if autoreset_mode != "next_step":
            raise ValueError("autoreset_mode applies to a VectorEnv: pass num_envs")
        return Env(_exac.SingleEnv(id, seed, text))
    if isinstance(num_envs, bool) or not isinstance(num_envs, int):
        raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    if not isinstance(autoreset_mode, str):
        autoreset_mode = getattr(autoreset_mode, "name", str(autoreset_mode)).lower()
    return VectorEnv(_exac.BatchEnv(id, num_envs, seed, text, autoreset_mode))


def __getattr__(name):
    # exac.AgentState lives in the LibTorch extension, loaded only when asked for.
    if name == "AgentState":
        from . import _torch

        return _torch.AgentState
    raise AttributeError(f"module 'exac' has no attribute {name!r}")
