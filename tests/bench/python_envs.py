#!/usr/bin/env python3
"""exac's environments stepped from Python, beside the same envs stepped in C++ (bench_envs), in one
run, alternating: env steps/s of 64 CartPoles and the cost of one call.

usage: PYTHONPATH=build/python /usr/bin/python3 tests/bench/python_envs.py [--reps 5] [--bench build/tests/bench/bench_envs]

Prints, per configuration, the median over reps of: microseconds per call, env steps per second.
The native figures come from bench_envs (Google Benchmark, built with -DEXAC_BUILD_BENCHMARKS=ON),
run between the Python repetitions. The per-call overhead is the Python call's time minus the
native time of the same steps.
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np

import exac


def timed(fn, calls):
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls


def python_figures(num_envs, calls):
    vec = exac.make("CartPole-v1", num_envs=num_envs, seed=0)
    vec.reset()
    actions = np.ones(num_envs, dtype=np.int64)
    actions[::2] = 0
    vec_call = timed(lambda: vec.step(actions), calls)
    env = exac.make("CartPole-v1", seed=0)
    env.reset()
    state = {"done": False}

    def single():
        if state["done"]:
            env.reset()
        state["done"] = any(env.step(1)[2:4])

    single_call = timed(single, calls)
    return vec_call, single_call


def native_figures(bench):
    out = subprocess.run([bench, "--benchmark_filter=step_(single|vector)/CartPole", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    rows = {b["name"]: b for b in json.loads(out)["benchmarks"]}
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}
    per_call = {name: b["real_time"] * scale[b["time_unit"]] for name, b in rows.items()}
    return per_call


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--calls", type=int, default=20000)
    p.add_argument("--bench", default="build/tests/bench/bench_envs")
    a = p.parse_args()
    py64, py1, single, native = [], [], [], []
    for _ in range(a.reps):
        v64, s = python_figures(64, a.calls // 8)
        v1, _ = python_figures(1, a.calls)
        py64.append(v64)
        py1.append(v1)
        single.append(s)
        native.append(native_figures(a.bench))
    med = statistics.median
    native_single = med(n["step_single/CartPole"] for n in native)
    native64 = med(n["step_vector/CartPole/64"] for n in native)
    print(f"exac {exac.__version__}, CartPole-v1, medians of {a.reps} alternating repetitions")
    print("| what | us per call | env steps/s |")
    print("| --- | --- | --- |")
    rows = [
        ("Python: exac.VectorEnv.step, 64 envs", med(py64), 64 / med(py64)),
        ("C++: VectorEnv::step, 64 envs (bench_envs)", native64, 64 / native64),
        ("Python: exac.VectorEnv.step, 1 env", med(py1), 1 / med(py1)),
        ("Python: exac.Env.step (+ reset at episode ends)", med(single), 1 / med(single)),
        ("C++: Env::step (bench_envs)", native_single, 1 / native_single),
    ]
    for what, t, rate in rows:
        print(f"| {what} | {t * 1e6:.3f} | {rate:,.0f} |")
    print(f"per-call overhead from Python: {(med(py1) - native_single) * 1e6:.2f} us (VectorEnv, 1 env), "
          f"{(med(py64) - native64) * 1e6:.2f} us (64 envs), {(med(single) - native_single) * 1e6:.2f} us (Env)")


if __name__ == "__main__":
    main()
