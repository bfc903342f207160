"""Your own environment behind exac's trainer, evaluation and explain. docs/python.md, "Your own
environment".

An environment is given by its factory: a callable that returns an object with Gymnasium's Env API
(reset(seed=...) -> (obs, info), step(action) -> (obs, reward, terminated, truncated, info),
observation_space a 1-D Box, action_space a Discrete or a 1-D Box), or the text "module:factory". exac records it
in configs, checkpoints and exports as "python:module:qualname"; a file whose factory can be imported
by that name finds it again by itself, any other (a lambda, a local function) needs env= again.
"""

import importlib

PREFIX = "python:"


def _torch():
    from . import _torch

    return _torch


def import_factory(text):
    """The callable that "module:attr" (attr may be dotted) names; raises naming what is missing."""
    module, sep, attr = text.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"a Python environment is named 'module:factory', got {text!r}")
    try:
        obj = importlib.import_module(module)
    except ImportError as e:
        raise ImportError(f"environment {text!r}: cannot import module {module!r} ({e})") from e
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise AttributeError(f"environment {text!r}: module {module!r} has no {attr!r}") from None
    if not callable(obj):
        raise TypeError(f"environment {text!r} is a {type(obj).__name__}, not a factory (a callable)")
    return obj


def name_and_factory(env):
    """(the name exac records, the factory) for env: a callable, or "module:factory" text."""
    if isinstance(env, str):
        text = env[len(PREFIX):] if env.startswith(PREFIX) else env
        return PREFIX + text, import_factory(text)
    if callable(env):
        module = getattr(env, "__module__", None) or "__main__"
        qualname = getattr(env, "__qualname__", None) or type(env).__qualname__
        return f"{PREFIX}{module}:{qualname}", env
    raise TypeError("env must be a factory (a callable that returns a Gymnasium environment) or "
                    f"'module:factory', got a {type(env).__name__}")


def register(env, name=None):
    """Makes env's factory an environment exac can make, under name (default: the one it records);
    returns the name. The factory is called once here, to read the spaces."""
    derived, factory = name_and_factory(env)
    name = name or derived
    _torch().register_env(name, factory)
    return name


def ensure(name, env, what):
    """Before a run or file that records environment `name` is opened: registers env under it, or
    for a Python environment given no env=, imports the factory the name names."""
    if not name.startswith(PREFIX):
        if env is not None:
            raise ValueError(f"{what} records exac's own environment {name!r}; give no env=")
        return
    if env is not None:
        register(env, name)
        return
    if _torch().has_env(name):
        return
    try:
        factory = import_factory(name[len(PREFIX):])
    except (ImportError, AttributeError, ValueError, TypeError) as e:
        raise ValueError(f"{what} records the Python environment {name!r}, which cannot be imported by that name "
                         f"({e}); pass its factory as env=") from None
    register(factory, name)
