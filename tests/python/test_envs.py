"""The Python module's environments against exac's own: the same trajectories as `exac rollout`,
Gymnasium's VectorEnv conventions (seeding, both autoreset modes), the spaces, and bad input.

Run by ctest (test `python`) with PYTHONPATH=build/python and EXAC=build/exac.
"""

import csv
import inspect
import io
import os
import subprocess

import numpy as np
import pytest

import exac

EXAC = os.environ.get("EXAC", "build/exac")


def rollout(env, seed, actions, *options):
    """`exac rollout` as rows of floats: observation, reward, terminated, truncated."""
    out = subprocess.run([EXAC, "rollout", "--env", env, "--seed", str(seed), "--actions",
                          ",".join(map(str, actions)), *options], check=True, capture_output=True, text=True)
    rows = list(csv.reader(io.StringIO(out.stdout)))[1:]
    return [[float(x) for x in r[1:]] for r in rows]


def test_version_is_the_command_lines():
    out = subprocess.run([EXAC, "--version"], check=True, capture_output=True, text=True).stdout
    assert exac.__version__ in out.split("\n")[0]


@pytest.mark.parametrize("env_id,options,cli", [
    ("CartPole-v1", {}, []),
    ("ChallengingCartPole-v1", {}, []),
    ("Acrobot-v1", {"mask_velocity": True}, ["--env.mask_velocity", "true"]),
    ("RepeatFirst-v0", {"difficulty": "medium"}, ["--env.difficulty", "medium"]),
    ("CountRecall-v0", {}, []),
    ("Pendulum-v1", {"mask_velocity": True}, ["--env.mask_velocity", "true"]),
    ("MountainCarContinuous-v0", {}, []),
])
def test_single_env_plays_the_trajectory_of_exac_rollout(env_id, options, cli):
    env = exac.make(env_id, seed=7, **options)
    continuous = not hasattr(env.action_space, "n")
    if continuous:  # values past the bounds too: the env clips them
        actions = [round(-2.5 + (7 * k % 11) * 0.5, 1) for k in range(40)]
    else:
        n = env.action_space.n
        actions = [(3 * k + 1) % n for k in range(40)]
    expected = rollout(env_id, 7, actions, *cli)
    obs, info = env.reset()
    assert info == {}
    f = obs.shape[0]
    np.testing.assert_array_equal(obs, np.float32(expected[0][:f]))
    for k, a in enumerate(actions, start=1):
        if k >= len(expected):
            break
        obs, reward, terminated, truncated, info = env.step(np.array([a]) if continuous else a)
        row = expected[k]
        np.testing.assert_array_equal(obs, np.float32(row[:f]))
        assert reward == pytest.approx(row[f], rel=1e-8, abs=1e-12)
        assert (terminated, truncated) == (bool(row[f + 1]), bool(row[f + 2]))


def test_an_unseeded_first_reset_uses_the_seed_given_at_make():
    a = exac.make("CartPole-v1", seed=12).reset()[0]
    b = exac.make("CartPole-v1", seed=0).reset(seed=12)[0]
    np.testing.assert_array_equal(a, b)
    v = exac.make("CartPole-v1", num_envs=3, seed=12).reset()[0]
    w = exac.make("CartPole-v1", num_envs=3, seed=0).reset(seed=12)[0]
    np.testing.assert_array_equal(v, w)
    for i in range(3):  # env i: seed + i
        np.testing.assert_array_equal(v[i], exac.make("CartPole-v1", seed=12 + i).reset()[0])


def test_unseeded_make_draws_a_seed():
    firsts = {tuple(exac.make("CartPole-v1").reset()[0]) for _ in range(4)}
    assert len(firsts) > 1


def test_the_generator_is_the_one_the_envs_draw_from():
    # CartPole's reset draws x, x_dot, theta, theta_dot uniform in [-0.05, 0.05) in that order.
    rng = exac.Rng(5)
    drawn = np.float32([rng.uniform(-0.05, 0.05) for _ in range(4)])
    np.testing.assert_array_equal(exac.make("CartPole-v1", seed=5).reset()[0], drawn)
    r1, r2 = exac.Rng(9), exac.Rng(0)
    r2.seed(9)
    assert [r1.next_u64() for _ in range(3)] == [r2.next_u64() for _ in range(3)]
    assert all(0 <= exac.Rng(1).below(7) < 7 for _ in range(10))
    with pytest.raises(ValueError, match="n >= 1"):
        exac.Rng(1).below(0)


def mirror(env_id, num_envs, seed, steps, mode, **options):
    """A VectorEnv beside num_envs single Envs stepped by hand with Gymnasium's autoreset rule."""
    vec = exac.make(env_id, num_envs=num_envs, seed=seed, autoreset_mode=mode, **options)
    singles = [exac.make(env_id, seed=seed + i, **options) for i in range(num_envs)]
    obs, infos = vec.reset()
    assert infos == {}
    np.testing.assert_array_equal(obs, np.stack([s.reset()[0] for s in singles]))
    rng = np.random.default_rng(0)
    pending = [False] * num_envs
    ends = 0
    for _ in range(steps):
        actions = rng.integers(0, vec.single_action_space.n, size=num_envs)
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        assert obs.dtype == np.float32 and rewards.dtype == np.float64
        assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
        for i, s in enumerate(singles):
            if pending[i]:  # next_step: this step reset env i and ignored its action
                o = s.reset()[0]
                np.testing.assert_array_equal(obs[i], o)
                assert (rewards[i], terminated[i], truncated[i]) == (0.0, False, False)
                pending[i] = False
                continue
            o, r, te, tr, _ = s.step(int(actions[i]))
            assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr)
            if te or tr:
                ends += 1
                if mode == "next_step":
                    np.testing.assert_array_equal(obs[i], o)  # the ended episode's last observation
                    pending[i] = True
                else:
                    np.testing.assert_array_equal(infos["final_obs"][i], o)
                    assert infos["_final_obs"][i]
                    np.testing.assert_array_equal(obs[i], s.reset()[0])
            else:
                np.testing.assert_array_equal(obs[i], o)
                if mode == "same_step" and infos:
                    assert not infos["_final_obs"][i] and infos["final_obs"][i] is None
    return ends


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_env_autoresets_as_gymnasium(mode):
    assert mirror("CartPole-v1", 5, 100, 300, mode) > 10
    assert mirror("RepeatFirst-v0", 3, 4, 130, mode) >= 6  # 51-step episodes, terminated


def test_truncation_at_the_time_limit():
    env = exac.make("CartPole-v1", seed=0, max_episode_steps=3)
    env.reset()
    results = [env.step(0)[2:4] for _ in range(3)]
    assert results[-1] == (False, True)
    assert env.action_names == ["push left", "push right"] or len(env.action_names) == 2


def test_spaces_have_gymnasiums_attributes():
    env = exac.make("Acrobot-v1", seed=0)
    assert env.observation_space.shape == (6,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.n == 3
    obs, _ = env.reset()
    assert env.observation_space.contains(obs)
    assert env.action_space.contains(2) and not env.action_space.contains(3)
    vec = exac.make("CountRecall-v0", num_envs=4, seed=0)
    assert vec.num_envs == 4
    assert vec.single_observation_space.shape == (vec.observation_space.shape[1],)
    assert vec.observation_space.shape == (4, vec.single_observation_space.shape[0])
    assert vec.single_action_space.n == 26
    assert list(vec.action_space.nvec) == [26] * 4
    assert vec.action_space.contains(vec.action_space.sample())
    assert vec.metadata["autoreset_mode"] in ("next_step", getattr(vec.metadata["autoreset_mode"], "name", None))


def test_options_reach_the_environment():
    masked = exac.make("CartPole-v1", seed=0, mask_velocity=True)
    assert masked.observation_space.shape == (2,)
    assert masked.options["mask_velocity"] == "true"
    hard = exac.make("RepeatFirst-v0", num_envs=2, seed=0, difficulty="hard")
    assert hard._core.time_limit == 831
    assert exac.make("CartPole-v1", seed=0, noise_std=0.5).options["noise_std"] == "0.5"


def test_envs_lists_every_registered_environment():
    listed = exac.envs()
    ids = [e["id"] for e in listed]
    assert "CartPole-v1" in ids and "RepeatFirst-v0" in ids
    cartpole = listed[ids.index("CartPole-v1")]
    assert cartpole["reward_threshold"] == 475.0
    assert "mask_velocity" in [o["key"] for o in cartpole["options"]]


def test_actions_as_a_list_or_any_integer_dtype():
    vec = exac.make("CartPole-v1", num_envs=2, seed=0)
    vec.reset()
    vec.step([0, 1])
    vec.step(np.array([1, 0], dtype=np.uint8))
    env = exac.make("CartPole-v1", seed=0)
    env.reset()
    env.step(np.int64(1))
    env.step(np.array(0))


@pytest.mark.parametrize("call,error,message", [
    (lambda: exac.make("Cartpole-v1"), ValueError, "unknown environment 'Cartpole-v1'"),
    (lambda: exac.make("CartPole-v1", mask_velocty=True), ValueError, "no option 'mask_velocty'"),
    (lambda: exac.make("CartPole-v1", noise_std=-1.0), ValueError, "noise_std"),
    (lambda: exac.make("CartPole-v1", noise_std=[1]), TypeError, "noise_std"),
    (lambda: exac.make("CartPole-v1", normalize=True), ValueError, "normalize is applied by exac's agents"),
    (lambda: exac.make("RepeatFirst-v0", difficulty="extreme"), ValueError, "difficulty"),
    (lambda: exac.make("CartPole-v1", num_envs=0), ValueError, "num_envs must be >= 1"),
    (lambda: exac.make("CartPole-v1", num_envs="4"), TypeError, "num_envs must be an int"),
    (lambda: exac.make("CartPole-v1", seed=-1), ValueError, "seed must be in"),
    (lambda: exac.make("CartPole-v1", seed=1.5), TypeError, "seed must be an int"),
    (lambda: exac.make(3), TypeError, "id must be a string"),
    (lambda: exac.make("CartPole-v1", num_envs=2, autoreset_mode="later"), ValueError, "autoreset_mode"),
    (lambda: exac.make("CartPole-v1", autoreset_mode="same_step"), ValueError, "pass num_envs"),
])
def test_bad_arguments_to_make(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_continuous_actions_are_box_arrays_and_bad_ones_are_refused():
    env = exac.make("Pendulum-v1", seed=0)
    assert env.action_space.shape == (1,) and env.action_space.low[0] == -2.0 and env.action_space.high[0] == 2.0
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(1)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([np.inf]))
    with pytest.raises(TypeError, match="numbers"):
        env.step(np.array(["x"]))
    envs = exac.make("MountainCarContinuous-v0", num_envs=2, seed=0)
    assert envs.action_space.shape == (2, 1) and envs.single_action_space.shape == (1,)
    envs.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 1\)"):
        envs.step(np.zeros(2))
    obs, rewards, *_ = envs.step(np.array([[2.0], [-0.5]]))  # past the bound: charged as given
    assert rewards[0] == pytest.approx(-0.4) and rewards[1] == pytest.approx(-0.025)
    assert envs.action_space.sample().shape == (2, 1)
    assert [s["reward_threshold"] for s in exac.envs() if s["id"] == "Pendulum-v1"] == [None]


def test_bad_steps_raise_and_leave_the_envs_as_they_were():
    vec = exac.make("CartPole-v1", num_envs=3, seed=1)
    with pytest.raises(RuntimeError, match="before reset"):
        vec.step([0, 0, 0])
    first, _ = vec.reset()
    for actions, error, message in [
        (np.array([0.0, 1.0, 0.0]), TypeError, "actions must be integers"),
        (np.array([0, 1]), ValueError, r"shape \(3,\)"),
        (np.zeros((3, 1), dtype=np.int64), ValueError, r"shape \(3,\)"),
        (np.array([0, 1, 2]), ValueError, "action 2 of env 2 is out of range"),
        (np.array([-1, 0, 0]), ValueError, "action -1 of env 0"),
        ("left", TypeError, "actions must be integers"),
    ]:
        with pytest.raises(error, match=message):
            vec.step(actions)
    reference = exac.make("CartPole-v1", num_envs=3, seed=1)
    reference.reset()
    np.testing.assert_array_equal(vec.step([1, 1, 1])[0], reference.step([1, 1, 1])[0])
    with pytest.raises(ValueError, match="options at make"):
        vec.reset(options={"mask_velocity": True})


def test_a_single_env_refuses_steps_past_the_end_and_bad_actions():
    env = exac.make("CartPole-v1", seed=0)
    with pytest.raises(RuntimeError):
        env.step(0)
    env.reset()
    with pytest.raises(ValueError):
        env.step(2)
    with pytest.raises(TypeError, match="integer"):
        env.step(0.5)
    with pytest.raises(TypeError, match="integer"):
        env.step(True)
    while not any(env.step(0)[2:4]):
        pass
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset()
    env.step(0)


def test_everything_public_has_a_docstring():
    for name in exac.__all__:
        obj = getattr(exac, name)
        if callable(obj):
            assert inspect.getdoc(obj), name
    for cls in (exac.Env, exac.VectorEnv):
        for name in ("reset", "step"):
            assert cls.__doc__ and name in cls.__doc__


GYMNASIUM_STUB = '''
import enum
class Env: pass
class spaces:
    class Box:
        def __init__(self, low, high, shape, dtype): self.low, self.high, self.shape, self.dtype = low, high, shape, dtype
    class Discrete:
        def __init__(self, n): self.n = n
    class MultiDiscrete:
        def __init__(self, nvec): self.nvec = nvec
class vector:
    class VectorEnv: pass
    class AutoresetMode(enum.Enum):
        NEXT_STEP = "NextStep"
        SAME_STEP = "SameStep"
'''


def test_with_gymnasium_importable_the_spaces_and_bases_are_gymnasiums(tmp_path):
    # gymnasium cannot be installed here (no PyPI): a stub with the names exac uses (Gymnasium 1.x:
    # gymnasium.Env, gymnasium.spaces, gymnasium.vector.VectorEnv and AutoresetMode) checks that
    # exac takes them when they exist.
    (tmp_path / "gymnasium.py").write_text(GYMNASIUM_STUB)
    script = """
import exac, gymnasium
e = exac.make("CartPole-v1", seed=0)
assert isinstance(e, gymnasium.Env) and isinstance(e.action_space, gymnasium.spaces.Discrete)
assert isinstance(e.observation_space, gymnasium.spaces.Box) and e.observation_space.shape == (4,)
v = exac.make("CartPole-v1", num_envs=3, seed=0, autoreset_mode="same_step")
assert isinstance(v, gymnasium.vector.VectorEnv)
assert v.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.SAME_STEP
assert list(v.action_space.nvec) == [2, 2, 2] and v.observation_space.shape == (3, 4)
w = exac.make("CartPole-v1", num_envs=2, seed=0, autoreset_mode=gymnasium.vector.AutoresetMode.NEXT_STEP)
assert w.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.NEXT_STEP
print("ok")
"""
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}:{os.environ.get('PYTHONPATH', '')}")
    out = subprocess.run(["/usr/bin/python3", "-c", script], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
