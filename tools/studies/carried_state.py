#!/usr/bin/env python3
"""How saturated a carried agent's GRU state is along greedy episodes (docs/memory.md, "Value scale").

usage: PYTHONPATH=build/python /usr/bin/python3 tools/studies/carried_state.py CHECKPOINT... [--episodes N]

For each checkpoint (model.memory = carried), plays N greedy episodes (seeds 1000000 + i, unseen in
training) of the env it was trained on and prints, over every step of every episode: the mean |h| of
the carried state's units, the share of units with |h| > 0.99 (saturated: tanh's output at 0.99 has
2% of its slope left), and the mean |h_t - h_(t-1)| of a unit in one step.
"""
import argparse
import sys

import numpy as np

import exac


def state_stats(path, episodes):
    agent = exac.load(path)
    if agent.info["memory"] != "carried":
        sys.exit(f"carried_state.py: {path} has {agent.info['memory']} memory, not carried")
    # The agent normalises observations itself (exac.make refuses the option).
    options = {k: v for k, v in agent.info["env_options"].items() if k != "normalize"}
    states, changes, lengths = [], [], []
    for i in range(episodes):
        env = exac.make(agent.env_id, **options)
        obs, _ = env.reset(seed=1000000 + i)
        state = agent.initial_state(1)
        previous = np.array(state.carried)
        done, length = False, 0
        while not done:
            action, state = agent.act(obs, state=state)
            h = np.array(state.carried)
            states.append(h)
            changes.append(np.abs(h - previous))
            previous = h
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            length += 1
        lengths.append(length)
    h = np.abs(np.array(states))
    return {
        "steps": int(sum(lengths)),
        "mean_length": float(np.mean(lengths)),
        "mean_abs": float(h.mean()),
        "saturated": float((h > 0.99).mean()),
        "step_change": float(np.array(changes).mean()),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    if args.episodes < 1:
        sys.exit(f"carried_state.py: --episodes must be >= 1, got {args.episodes}")
    print("checkpoint | episodes | mean length | mean abs(h) | share abs(h) > 0.99 | mean step change")
    for path in args.checkpoints:
        s = state_stats(path, args.episodes)
        print(f"{path} | {args.episodes} | {s['mean_length']:.1f} | {s['mean_abs']:.3f} | "
              f"{s['saturated']:.3f} | {s['step_change']:.4f}")


if __name__ == "__main__":
    main()
