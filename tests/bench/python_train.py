#!/usr/bin/env python3
"""Training model1 on the pure-Python CartPole (tests/python/pycartpole.py, through exac.train's env=)
beside the native CartPole-v1, in one run, alternating: env steps/s of each, and where the Python
run's extra time goes.

usage: PYTHONPATH=build/python:tests/python /usr/bin/python3 tests/bench/python_train.py [--reps 5] [--steps 100000]

Both arms train models/configs/model1.toml with the same seeds and no periodic evaluation (the
two runs are the same run, bit for bit: tests/python/test_external_env.py), so they differ only in
how the environment is stepped. Prints the median over reps of env steps/s per arm, the extra
microseconds per env step of the Python arm, and, measured in the same process, the two parts of
that step: the Python environment's own step() (a loop calling it directly) and the rest, the
bridge (the GIL taken and released, the call, the result checked and converted).
"""

import argparse
import os
import statistics
import sys
import tempfile
import time

import exac

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))
import pycartpole  # noqa: E402

MODEL1 = os.path.join(HERE, "..", "..", "models", "configs", "model1.toml")


def train_rate(env, steps, seed):
    overrides = {"train.max_env_steps": steps, "train.eval_every": 0, "train.stop_reward": 0, "train.seed": seed,
                 "train.episodes": 10**9}
    if env is None:
        overrides["env.name"] = "CartPole-v1"
    with tempfile.TemporaryDirectory() as d:
        r = exac.train(config=MODEL1, out=os.path.join(d, "run"), overrides=overrides, env=env)
    return r["env_steps"] / r["wall_s"]


def python_step_us(steps=200000):
    env = pycartpole.make()
    env.reset(seed=0)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(i & 1)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / steps * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--steps", type=int, default=100000, help="env steps per training run")
    args = parser.parse_args()
    native, python, own = [], [], []
    train_rate(None, 4096, seed=99)  # warm-up, untimed: the process's first run loads and tunes LibTorch
    train_rate(pycartpole.make, 4096, seed=99)
    for rep in range(args.reps):
        arms = [("native", None), ("python", pycartpole.make)]
        if rep % 2:
            arms.reverse()
        for name, env in arms:
            (native if name == "native" else python).append(train_rate(env, args.steps, seed=rep))
        own.append(python_step_us())
        print(f"rep {rep}: native {native[-1]:.0f}, python {python[-1]:.0f} env steps/s; "
              f"PyCartPole.step {own[-1]:.2f} us", flush=True)
    n, p, o = statistics.median(native), statistics.median(python), statistics.median(own)
    extra = 1e6 / p - 1e6 / n
    print(f"\nmodel1 training, {args.steps} env steps per run, medians of {args.reps}:")
    print(f"  native CartPole-v1:     {n:.0f} env steps/s")
    print(f"  Python CartPole (env=): {p:.0f} env steps/s ({p / n:.2f} of native)")
    print(f"  extra per env step:     {extra:.2f} us = PyCartPole.step {o:.2f} us + bridge {extra - o:.2f} us")


if __name__ == "__main__":
    main()
