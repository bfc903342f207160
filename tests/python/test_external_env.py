"""The user's own environment: exac.train(env=factory) steps a Python environment through exac's
collector. A pure-Python CartPole with the native one's float64 equations (pycartpole.py) trains to
the native run's parameters bit for bit; evaluation, saliency, explain, resumption and `python3 -m
exac` take the factory; bad environments raise clear Python exceptions and leave the run resumable."""

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import exac
import pycartpole

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("EXAC_SOURCE", ".")
MODEL1 = os.path.abspath(os.path.join(SOURCE, "models", "configs", "model1.toml"))
# Subprocesses find exac where this process did, and pycartpole here.
PY_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([HERE, os.path.dirname(os.path.dirname(exac.__file__))])}
RUN = {"train.max_env_steps": 4096, "train.num_envs": 4, "train.eval_every": 10, "train.eval_episodes": 2,
       "train.stop_reward": 0, "train.seed": 5, "train.checkpoint_every_s": 0}


def without_wall_time(path):
    lines = open(path).read().splitlines()
    header = lines[0].split(",")
    k = header.index("wall_s") if "wall_s" in header else None
    return [",".join(c for j, c in enumerate(line.split(",")) if j != k) for line in lines]


@pytest.fixture(scope="module")
def twin_runs(tmp_path_factory):
    """The same model1 run on the native CartPole-v1 and on the Python one."""
    root = tmp_path_factory.mktemp("twins")
    native = exac.train(config=MODEL1, out=root / "native", overrides={**RUN, "env.name": "CartPole-v1"})
    python = exac.train(config=MODEL1, out=root / "python", overrides=RUN, env=pycartpole.make)
    return root, native, python


def test_the_python_cartpole_trains_to_the_same_parameters_bit_for_bit(twin_runs):
    root, native, python = twin_runs
    assert python["parameters_crc"] == native["parameters_crc"]
    assert python["env_steps"] == native["env_steps"] >= 4096 and python["episodes"] == native["episodes"]
    for name in ("metrics.csv", "updates.csv", "evals.csv"):
        assert without_wall_time(root / "python" / name) == without_wall_time(root / "native" / name), name
    config = open(root / "python" / "config.toml").read()
    assert 'name = "python:pycartpole:make"' in config


def test_evaluation_saliency_and_explain_take_the_recorded_factory(twin_runs, tmp_path):
    root, native, python = twin_runs
    agent = exac.load(python["checkpoint"])  # python:pycartpole:make imports by itself
    assert agent.env_id == "python:pycartpole:make"
    assert agent.info["observation_names"] == pycartpole.PyCartPole.observation_names
    reference = exac.load(native["checkpoint"])
    np.testing.assert_array_equal(agent.evaluate(episodes=3), reference.evaluate(episodes=3))
    np.testing.assert_array_equal(agent.evaluate(env=pycartpole.make, episodes=2), reference.evaluate(episodes=2))
    a = agent.saliency(episodes=1)
    b = reference.saliency(episodes=1)
    np.testing.assert_array_equal(a["maps"], b["maps"])
    lines = []
    report = exac.explain(python["checkpoint"], tmp_path / "explain", episodes=2, progress=lines.append)
    assert os.path.exists(report["report"]) and lines and report["readings"]


def test_a_factory_that_does_not_import_by_name_is_given_again(tmp_path):
    factory = lambda: pycartpole.PyCartPole()  # noqa: E731 - the point: a name that does not import
    run = exac.train(config=MODEL1, out=tmp_path / "run", overrides={**RUN, "train.max_env_steps": 512,
                                                                      "train.eval_every": 0}, env=factory)
    name = exac.load(run["checkpoint"], env=factory).env_id
    assert name == "python:test_external_env:test_a_factory_that_does_not_import_by_name_is_given_again.<locals>.<lambda>"
    # A process that has not registered it is told to pass the factory.
    fresh = subprocess.run([sys.executable, "-c", f"import exac; exac.load({run['checkpoint']!r})"],
                           capture_output=True, text=True, cwd=HERE, env=PY_ENV)
    assert fresh.returncode != 0 and "which cannot be imported by that name" in fresh.stderr
    assert "pass its factory as env=" in fresh.stderr, fresh.stderr
    with pytest.raises(ValueError, match="exac's own environment"):
        exac.load(_native_checkpoint(tmp_path), env=pycartpole.make)


def _native_checkpoint(tmp_path):
    return exac.train(config=MODEL1, out=tmp_path / "native", overrides={
        **RUN, "env.name": "CartPole-v1", "train.max_env_steps": 256, "train.eval_every": 0})["checkpoint"]


def test_resuming_continues_the_python_episodes_exactly(tmp_path):
    settings = {**RUN, "train.max_env_steps": 0, "train.episodes": 40, "train.eval_every": 0}
    straight = exac.train(config=MODEL1, out=tmp_path / "straight", overrides={**settings, "train.episodes": 80},
                          env=pycartpole.make)
    exac.train(config=MODEL1, out=tmp_path / "split", overrides=settings, env=pycartpole.make)
    resumed = exac.train(resume=tmp_path / "split", overrides={"train.episodes": 80})
    assert resumed["parameters_crc"] == straight["parameters_crc"]
    assert without_wall_time(tmp_path / "split" / "metrics.csv") == without_wall_time(
        tmp_path / "straight" / "metrics.csv")


# Environments that break the API, each in its own way.
class Broken(pycartpole.PyCartPole):
    fail_after = None  # a step count after which step() raises (a class attribute: the test turns it off)

    def step(self, action):
        if Broken.fail_after is not None and self.steps >= Broken.fail_after:
            raise RuntimeError("the user's environment failed")
        return super().step(action)


class OldGym(pycartpole.PyCartPole):
    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated or truncated, info


class OldReset(pycartpole.PyCartPole):
    def reset(self, seed=None, options=None):
        return super().reset(seed=seed)[0]


class Shrinking(pycartpole.PyCartPole):
    def step(self, action):
        obs, *rest = super().step(action)
        return (obs[:3] if self.steps == 7 else obs, *rest)


class NanReward(pycartpole.PyCartPole):
    def step(self, action):
        obs, reward, *rest = super().step(action)
        return (obs, float("nan") if self.steps == 3 else reward, *rest)


class StringObservation(pycartpole.PyCartPole):
    def step(self, action):
        obs, *rest = super().step(action)
        return ("four floats", *rest)


class Inconstant(pycartpole.PyCartPole):
    """The first environment the factory makes has 4 observed values, every later one 3."""
    made = 0

    def __init__(self):
        super().__init__()
        Inconstant.made += 1
        if Inconstant.made > 1:
            self.observation_space = exac.spaces.Box(-1.0, 1.0, (3,))
            self.observation_names = ["a", "b", "c"]


class BoxActions(pycartpole.PyCartPole):
    def __init__(self):
        super().__init__()
        self.action_space = exac.spaces.Box(-1.0, 1.0, (2, 2))


class NativePendulum:
    """exac's own Pendulum-v1 behind Gymnasium's API, its Box actions declared float64 so that
    they reach the native step unrounded (a float32 Box would round them, as Gymnasium's would)."""

    def __init__(self):
        self._env = exac.make("Pendulum-v1")
        self.observation_space = self._env.observation_space
        self.action_space = exac.spaces.Box(-2.0, 2.0, (1,), np.float64)
        self.observation_names = ["cos_theta", "sin_theta", "theta_dot"]

    def reset(self, seed=None, options=None):
        return self._env.reset(seed=seed)

    def step(self, action):
        assert isinstance(action, np.ndarray) and action.dtype == np.float64 and action.shape == (1,)
        return self._env.step(action)


@pytest.mark.filterwarnings("ignore:.*cannot be pickled")  # exac.make's env is not picklable
def test_a_box_action_space_trains_as_the_native_continuous_env(tmp_path):
    """Continuous actions through the bridge (docs/continuous.md): the same run as on exac's own
    Pendulum-v1, bit for bit, and an agent that acts within the bounds."""
    config = os.path.join(SOURCE, "models", "configs", "pendulum-baseline.toml")
    run = {**RUN, "train.eval_every": 4}
    native = exac.train(config=config, out=tmp_path / "native", overrides={**run, "env.name": "Pendulum-v1"})
    python = exac.train(config=config, out=tmp_path / "python", overrides=run, env=NativePendulum)
    assert python["parameters_crc"] == native["parameters_crc"]
    assert without_wall_time(tmp_path / "python" / "evals.csv") == without_wall_time(tmp_path / "native" / "evals.csv")
    agent = exac.load(python["checkpoint"])
    assert agent.continuous and list(agent.action_space.high) == [2.0]
    action = agent.act(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    assert action.shape == (1,) and -2.0 <= action[0] <= 2.0
    np.testing.assert_array_equal(agent.evaluate(episodes=3), exac.load(native["checkpoint"]).evaluate(episodes=3))


@pytest.mark.parametrize("factory,error,message", [
    (OldGym, TypeError, r"step\(\) returned 4 values \(obs, reward, done, info: the old Gym API\)"),
    (OldReset, TypeError, r"reset\(\) returned a ndarray; Gymnasium's API returns a tuple \(obs, info\)"),
    (Shrinking, ValueError, r"step\(\) returned an observation of shape \(3,\); the observation_space has \(4,\)"),
    (NanReward, ValueError, r"step\(\) returned a reward that is not finite"),
    (StringObservation, TypeError, r"step\(\) returned an observation of dtype <U11"),
])
def test_an_environment_that_breaks_the_api_raises_naming_it(tmp_path, factory, error, message):
    with pytest.raises(error, match=message) as info:
        exac.train(config=MODEL1, out=tmp_path / "run", overrides=RUN, env=factory)
    assert f"python:test_external_env:{factory.__name__}" in str(info.value)
    if factory is OldReset:  # the first reset fails before the run begins: nothing is written
        assert not os.path.exists(tmp_path / "run")
    else:  # a fresh run is resumable from its start
        assert os.path.exists(tmp_path / "run" / "latest.pt")
        assert "exac: training stopped at episode" in info.value.__notes__[0]


@pytest.mark.parametrize("env,error,message", [
    (3, TypeError, "env must be a factory"),
    ("pycartpole", ValueError, "named 'module:factory'"),
    ("pycartpole:nothing", AttributeError, "has no 'nothing'"),
    ("no_such_module:make", ImportError, "cannot import module 'no_such_module'"),
    (BoxActions, TypeError, r"exac's agents act in a Discrete or a 1-D Box action space; the action_space is "
                            r"Box\(-1.0, 1.0, \(2, 2\)"),
    (lambda: object(), TypeError, r"has no reset\(\) method"),
])
def test_a_bad_factory_is_refused_before_anything_is_written(tmp_path, env, error, message):
    with pytest.raises(error, match=message):
        exac.train(config=MODEL1, out=tmp_path / "run", overrides=RUN, env=env)
    assert not os.path.exists(tmp_path / "run")


def test_a_factory_whose_environments_differ_is_refused(tmp_path):
    Inconstant.made = 0
    with pytest.raises(ValueError, match="the factory made an environment with 3 observed values and 2 actions; "
                                         "its first had 4 and 2"):
        exac.train(config=MODEL1, out=tmp_path / "run", overrides=RUN, env=Inconstant)
    assert not os.path.exists(tmp_path / "run")


def test_an_exception_in_the_environment_reaches_the_user_and_the_run_resumes(tmp_path):
    Broken.fail_after = 30
    try:
        with pytest.raises(RuntimeError, match="the user's environment failed") as info:
            exac.train(config=MODEL1, out=tmp_path / "run",
                       overrides={**RUN, "train.checkpoint_every_s": 30}, env=Broken)
    finally:
        Broken.fail_after = None
    assert any("Broken" in str(frame.name) or "step" == frame.name for frame in info.traceback)
    notes = getattr(info.value, "__notes__", [])
    assert notes and "latest.pt holds episode 0" in notes[0] and "exac.train(resume=" in notes[0], notes
    done = exac.train(resume=tmp_path / "run")
    assert done["outcome"] == "finished" and done["env_steps"] >= 4096


def test_ctrl_c_stops_a_python_environment_run_at_a_resumable_point(tmp_path):
    script = f"""
import exac, pycartpole
exac.train(config={MODEL1!r}, out={str(tmp_path / 'run')!r}, env=pycartpole.make,
           overrides={{"train.episodes": 10**8, "train.stop_reward": 0, "train.eval_every": 0}},
           progress=lambda p: print("progress", flush=True), progress_every=0.2)
"""
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=PY_ENV, cwd=HERE)
    assert proc.stdout.readline().strip() == "progress"  # training has started
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "KeyboardInterrupt: training interrupted at episode" in err, err
    assert "Traceback" in err and "pycartpole.py" not in err  # stopped between iterations, not inside step()
    stopped = int(re.search(r"interrupted at episode (\d+)", err).group(1))
    done = exac.train(resume=tmp_path / "run", overrides={"train.episodes": stopped + 5})
    assert done["outcome"] == "finished" and done["episodes"] >= stopped + 5


def test_python_m_exac_trains_evaluates_and_refuses_bad_input(tmp_path):
    env = PY_ENV
    run = [sys.executable, "-m", "exac"]
    out = subprocess.run(run + ["train", "--config", MODEL1, "--out", str(tmp_path / "run"), "--env",
                                "pycartpole:make", "--train.max_env_steps", "1024", "--train.eval_every=0"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "finished after" in out.stdout and "checkpoint:" in out.stdout
    ev = subprocess.run(run + ["evaluate", str(tmp_path / "run" / "latest.pt"), "--episodes", "3"],
                        capture_output=True, text=True, env=env, cwd=tmp_path)
    assert ev.returncode == 0 and "3 greedy episodes on python:pycartpole:make: mean reward" in ev.stdout, ev.stderr
    bad = subprocess.run(run + ["train", "--config", MODEL1, "--out", str(tmp_path / "bad"), "--env", "pycartpole:nope"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "has no 'nope'" in bad.stderr, bad.stderr
    assert not os.path.exists(tmp_path / "bad")
