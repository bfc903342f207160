"""Spaces for exac's environments: gymnasium.spaces when gymnasium is importable, else these small
classes with the same attributes (shape, dtype, n, nvec, low, high) and methods (contains, sample,
seed), so that code written against Gymnasium's spaces reads them unchanged.

exac's environments do not declare observation bounds, so observation spaces are unbounded Boxes
(low -inf, high inf, float32).
"""

import numpy as np

try:  # optional: exac never requires gymnasium
    import gymnasium as _gym
except ImportError:  # pragma: no cover - depends on the machine
    _gym = None

HAVE_GYMNASIUM = _gym is not None


class _Space:
    """seed() and `in`, as gymnasium.spaces.Space has them."""

    def __init__(self, seed=None):
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    def __contains__(self, x):
        return self.contains(x)


class Box(_Space):
    """A box in R^shape: low, high, shape, dtype (gymnasium.spaces.Box's attributes)."""

    def __init__(self, low, high, shape, dtype=np.float32, seed=None):
        super().__init__(seed)
        self.shape = tuple(int(s) for s in shape)
        self.dtype = np.dtype(dtype)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and np.can_cast(x.dtype, self.dtype) and bool(
            np.all(x >= self.low) and np.all(x <= self.high))

    def sample(self):
        # As gymnasium.spaces.Box samples: uniform where bounded, standard normals where not.
        bounded = np.isfinite(self.low) & np.isfinite(self.high)
        x = self._rng.standard_normal(self.shape)
        x[bounded] = self._rng.uniform(self.low[bounded], self.high[bounded])
        return x.astype(self.dtype)

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


class Discrete(_Space):
    """The integers start .. start + n - 1 (gymnasium.spaces.Discrete's attributes)."""

    def __init__(self, n, start=0, seed=None):
        super().__init__(seed)
        self.n = np.int64(n)
        self.start = np.int64(start)
        self.shape = ()
        self.dtype = np.dtype(np.int64)

    def contains(self, x):
        if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
            return bool(self.start <= x < self.start + self.n)
        return False

    def sample(self):
        return np.int64(self.start + self._rng.integers(self.n))

    def __eq__(self, other):
        return isinstance(other, Discrete) and self.n == other.n and self.start == other.start

    def __repr__(self):
        return f"Discrete({self.n})"


class MultiDiscrete(_Space):
    """One Discrete per coordinate, nvec[i] values each (gymnasium.spaces.MultiDiscrete's attributes)."""

    def __init__(self, nvec, seed=None):
        super().__init__(seed)
        self.nvec = np.asarray(nvec, dtype=np.int64)
        self.shape = self.nvec.shape
        self.dtype = np.dtype(np.int64)

    def contains(self, x):
        x = np.asarray(x)
        return (x.shape == self.shape and np.issubdtype(x.dtype, np.integer)
                and bool(np.all(x >= 0) and np.all(x < self.nvec)))

    def sample(self):
        return (self._rng.random(self.shape) * self.nvec).astype(np.int64)

    def __eq__(self, other):
        return isinstance(other, MultiDiscrete) and np.array_equal(self.nvec, other.nvec)

    def __repr__(self):
        return f"MultiDiscrete({self.nvec})"


def box(features, num_envs=None):
    shape = (features,) if num_envs is None else (num_envs, features)
    if _gym is not None:
        return _gym.spaces.Box(-np.inf, np.inf, shape, np.float32)
    return Box(-np.inf, np.inf, shape, np.float32)


def action_space(space, num_envs=None):
    """The action space of an exac environment (its core's action_space dict): Discrete(n) or a
    float32 Box of the bounds; for num_envs environments MultiDiscrete or a Box [num_envs, n]."""
    if not space["continuous"]:
        return discrete(space["n"]) if num_envs is None else multi_discrete(space["n"], num_envs)
    low = np.asarray(space["low"], dtype=np.float32)
    high = np.asarray(space["high"], dtype=np.float32)
    if num_envs is not None:
        low, high = np.tile(low, (num_envs, 1)), np.tile(high, (num_envs, 1))
    cls = _gym.spaces.Box if _gym is not None else Box
    return cls(low, high, low.shape, np.float32)


def discrete(n):
    return _gym.spaces.Discrete(n) if _gym is not None else Discrete(n)


def multi_discrete(n, num_envs):
    nvec = np.full(num_envs, n, dtype=np.int64)
    return _gym.spaces.MultiDiscrete(nvec) if _gym is not None else MultiDiscrete(nvec)


def discrete_action(action):
    """An action of a Discrete space as a Python int; anything else raises TypeError."""
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        a = np.asarray(action)
        if a.shape == () and np.issubdtype(a.dtype, np.integer):
            return int(a)
        raise TypeError(f"the action must be an integer (Discrete), got {type(action).__name__}")
    return int(action)


def autoreset_mode(name):
    """Gymnasium's AutoresetMode member where gymnasium has it, else the name as text."""
    mode = getattr(getattr(_gym, "vector", None), "AutoresetMode", None) if _gym is not None else None
    return mode[name.upper()] if mode is not None else name


# Subclass Gymnasium's base classes where they exist, so that isinstance checks and wrappers accept
# exac's environments.
EnvBase = _gym.Env if _gym is not None else object
VectorEnvBase = getattr(getattr(_gym, "vector", None), "VectorEnv", object) if _gym is not None else object
