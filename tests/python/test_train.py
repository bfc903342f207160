"""exac.train against `exac train`: the same run, file for file; progress; Ctrl-C and a failing
callback leave a resumable run; bad arguments write nothing."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

import exac

EXAC = os.environ.get("EXAC", "build/exac")
SOURCE = os.environ.get("EXAC_SOURCE", ".")
BASELINE = os.path.join(SOURCE, "models", "configs", "baseline.toml")
OVERRIDES = {"env.name": "CartPole-v1", "train.max_env_steps": 8192, "train.num_envs": 8, "train.eval_every": 20,
             "train.eval_episodes": 3, "train.stop_reward": 0, "train.seed": 3}


def without_wall_time(path):
    lines = open(path).read().splitlines()
    header = lines[0].split(",")
    if "wall_s" not in header:
        return lines
    k = header.index("wall_s")
    return [",".join(c for j, c in enumerate(line.split(",")) if j != k) for line in lines]


def test_the_same_run_as_the_command_line(tmp_path):
    seen = []
    result = exac.train(config=BASELINE, out=tmp_path / "py", overrides=OVERRIDES, progress=seen.append,
                        progress_every=0)
    flags = [f"--{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in OVERRIDES.items()]
    subprocess.run([EXAC, "train", "--config", BASELINE, "--out", str(tmp_path / "cli"), *flags], check=True,
                   capture_output=True)
    for name in ("metrics.csv", "updates.csv", "evals.csv", "config.toml"):
        assert without_wall_time(tmp_path / "py" / name) == without_wall_time(tmp_path / "cli" / name), name
    assert result["outcome"] == "finished" and result["env_steps"] >= 8192
    assert result["checkpoint"] == str(tmp_path / "py" / "latest.pt") and os.path.exists(result["checkpoint"])
    assert result["best"] == str(tmp_path / "py" / "best.pt")
    assert seen and seen[-1]["episodes"] <= result["episodes"] and "env_steps" in seen[0]
    # What was trained loads and acts.
    assert exac.load(result["checkpoint"]).evaluate(episodes=2).shape == (2,)


def test_a_failing_progress_callback_stops_at_a_resumable_point(tmp_path):
    calls = []

    def fail(p):
        calls.append(p)
        if len(calls) == 3:
            raise ZeroDivisionError("the user's callback failed")

    with pytest.raises(ZeroDivisionError, match="callback failed"):
        exac.train(config=BASELINE, out=tmp_path / "run", overrides=OVERRIDES, progress=fail, progress_every=0)
    assert os.path.exists(tmp_path / "run" / "latest.pt")
    done = exac.train(resume=tmp_path / "run")
    assert done["outcome"] == "finished" and done["env_steps"] >= 8192


def test_ctrl_c_writes_the_checkpoint_and_raises_keyboard_interrupt(tmp_path):
    script = f"""
import exac
exac.train(config={BASELINE!r}, out={str(tmp_path / 'run')!r}, overrides={{"env.name": "CartPole-v1",
           "train.episodes": 100000000, "train.stop_reward": 0, "train.eval_every": 0}},
           progress=lambda p: print("progress", flush=True), progress_every=0.2)
"""
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=os.environ)
    assert proc.stdout.readline().strip() == "progress"  # training has started
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "KeyboardInterrupt: training interrupted at episode" in err and "exac.train(resume=" in err, err
    assert os.path.exists(tmp_path / "run" / "latest.pt")
    stopped = int(re.search(r"interrupted at episode (\d+)", err).group(1))
    resumed = exac.train(resume=tmp_path / "run", overrides={"train.episodes": stopped + 20})
    assert resumed["outcome"] == "finished" and resumed["episodes"] >= stopped + 20


@pytest.mark.parametrize("kwargs,error,message", [
    ({"overrides": {"train.lrr": 1e-3}}, ValueError, "train.lrr"),
    ({"overrides": {"train.lr": -1.0}}, ValueError, "train.lr"),
    ({"overrides": {"model.memory": "carried", "model.kind": "model3"}}, ValueError, "carried"),
    ({"overrides": {"train.lr": [1]}}, TypeError, "train.lr"),
    ({"overrides": [("train.lr", 1)]}, TypeError, "overrides must be a dict"),
    ({"progress": 3}, TypeError, "progress must be callable"),
    ({"config": "no/such.toml"}, FileNotFoundError, "no such config"),
    ({"out": None}, ValueError, "out"),
])
def test_bad_arguments_write_nothing(tmp_path, kwargs, error, message):
    args = {"config": BASELINE, "out": tmp_path / "run", **kwargs}
    with pytest.raises(error, match=message):
        exac.train(**args)
    assert not os.path.exists(tmp_path / "run")


def test_resume_refuses_new_settings(tmp_path):
    exac.train(config=BASELINE, out=tmp_path / "run", overrides=OVERRIDES)
    with pytest.raises(ValueError, match="only train.episodes"):
        exac.train(resume=tmp_path / "run", overrides={"train.lr": 1e-4})
    with pytest.raises(ValueError, match="not both"):
        exac.train(resume=tmp_path / "run", out=tmp_path / "other")
    with pytest.raises(ValueError):
        exac.train(config=BASELINE, out=tmp_path / "run")  # a run is there already
