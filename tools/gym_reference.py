#!/usr/bin/env python3
"""Whole trajectories of exac's Acrobot-v1, MountainCar-v0, Pendulum-v1 and
MountainCarContinuous-v0 against Gymnasium's equations, written here in numpy
exactly as Gymnasium's classic_control/acrobot.py, mountain_car.py,
pendulum.py and continuous_mountain_car.py compute them (numpy arrays,
numpy's sin and cos, its rk4, wrap and bound, np.clip, the float32 state of
the continuous mountain car, the TimeLimit truncation), with NumPy 1.x's
scalar promotion (Debian 12's NumPy 1.24: a float32 scalar and a Python
float give a float64; NumPy 2 would compute the continuous mountain car's
steps in float32). Gymnasium itself cannot be installed on the development machine
(no PyPI); this is the closest independent check, and the one the ctest
`gym_reference` runs.

    /usr/bin/python3 tools/gym_reference.py [--exac build/exac] [--episodes 6]

For each environment it draws initial states and uniformly random actions
(numpy's default_rng, fixed seeds), plays them in the transcription and with
`exac rollout --init ... --actions ...`, and requires every observation to
agree within 1e-5, every flag to be equal and every reward equal (within
1e-9 for the continuous tasks, whose rewards are computed from sines that
NumPy and the C library may round differently in the last bit). The
continuous tasks take actions outside their bounds (Gymnasium clips them
inside step), and the continuous mountain car also an energy-pumping
policy's actions, so that episodes reach the goal. Prints the largest
difference seen; exit 1 on any mismatch.
"""
import argparse
import math
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOLERANCE = 1e-5


# --- Acrobot-v1, "book" dynamics -------------------------------------------
class Acrobot:
    dt = 0.2
    LINK_LENGTH_1 = 1.0
    LINK_MASS_1 = 1.0
    LINK_MASS_2 = 1.0
    LINK_COM_POS_1 = 0.5
    LINK_COM_POS_2 = 0.5
    LINK_MOI = 1.0
    MAX_VEL_1 = 4 * np.pi
    MAX_VEL_2 = 9 * np.pi
    AVAIL_TORQUE = [-1.0, 0.0, +1]
    max_episode_steps = 500

    def __init__(self, state):
        self.state = np.array(state, dtype=np.float64)

    def obs(self):
        s = self.state
        return np.array([np.cos(s[0]), np.sin(s[0]), np.cos(s[1]), np.sin(s[1]), s[2], s[3]], dtype=np.float32)

    def dsdt(self, s_augmented):
        m1, m2 = self.LINK_MASS_1, self.LINK_MASS_2
        l1 = self.LINK_LENGTH_1
        lc1, lc2 = self.LINK_COM_POS_1, self.LINK_COM_POS_2
        I1 = I2 = self.LINK_MOI
        g = 9.8
        a = s_augmented[-1]
        s = s_augmented[:-1]
        theta1, theta2, dtheta1, dtheta2 = s[0], s[1], s[2], s[3]
        d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(theta2)) + I1 + I2
        d2 = m2 * (lc2**2 + l1 * lc2 * np.cos(theta2)) + I2
        phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - np.pi / 2.0)
        phi1 = (-m2 * l1 * lc2 * dtheta2**2 * np.sin(theta2)
                - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * np.sin(theta2)
                + (m1 * lc1 + m2 * l1) * g * np.cos(theta1 - np.pi / 2) + phi2)
        ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * np.sin(theta2) - phi2) / (
            m2 * lc2**2 + I2 - d2**2 / d1)
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0

    def rk4(self, y0, t):
        yout = np.zeros((len(t), len(y0)), np.float64)
        yout[0] = y0
        for i in np.arange(len(t) - 1):
            dt = t[i + 1] - t[i]
            dt2 = dt / 2.0
            y0 = yout[i]
            k1 = np.asarray(self.dsdt(y0))
            k2 = np.asarray(self.dsdt(y0 + dt2 * k1))
            k3 = np.asarray(self.dsdt(y0 + dt2 * k2))
            k4 = np.asarray(self.dsdt(y0 + dt * k3))
            yout[i + 1] = y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return yout[-1][:4]

    @staticmethod
    def wrap(x, m, M):
        diff = M - m
        while x > M:
            x = x - diff
        while x < m:
            x = x + diff
        return x

    @staticmethod
    def bound(x, m, M):
        return min(max(x, m), M)

    def step(self, a):
        s_augmented = np.append(self.state, self.AVAIL_TORQUE[a])
        ns = self.rk4(s_augmented, [0, self.dt])
        ns[0] = self.wrap(ns[0], -np.pi, np.pi)
        ns[1] = self.wrap(ns[1], -np.pi, np.pi)
        ns[2] = self.bound(ns[2], -self.MAX_VEL_1, self.MAX_VEL_1)
        ns[3] = self.bound(ns[3], -self.MAX_VEL_2, self.MAX_VEL_2)
        self.state = ns
        s = self.state
        terminated = bool(-np.cos(s[0]) - np.cos(s[1] + s[0]) > 1.0)
        return (-1.0 if not terminated else 0.0), terminated


# --- MountainCar-v0 --------------------------------------------------------
class MountainCar:
    min_position, max_position, max_speed = -1.2, 0.6, 0.07
    goal_position, goal_velocity = 0.5, 0
    force, gravity = 0.001, 0.0025
    max_episode_steps = 200

    def __init__(self, state):
        self.state = np.array(state, dtype=np.float64)

    def obs(self):
        return np.array(self.state, dtype=np.float32)

    def step(self, action):
        position, velocity = self.state
        velocity += (action - 1) * self.force + np.cos(3 * position) * (-self.gravity)
        velocity = np.clip(velocity, -self.max_speed, self.max_speed)
        position += velocity
        position = np.clip(position, self.min_position, self.max_position)
        if position == self.min_position and velocity < 0:
            velocity = 0
        terminated = bool(position >= self.goal_position and velocity >= self.goal_velocity)
        self.state = (position, velocity)
        return -1.0, terminated


# --- Pendulum-v1 -----------------------------------------------------------
def angle_normalize(x):
    return ((x + np.pi) % (2 * np.pi)) - np.pi


class Pendulum:
    max_speed, max_torque, dt, g, m, l = 8, 2.0, 0.05, 10.0, 1.0, 1.0
    max_episode_steps = 200
    continuous = True

    def __init__(self, state):
        self.state = np.array(state, dtype=np.float64)

    def obs(self):
        theta, thetadot = self.state
        return np.array([np.cos(theta), np.sin(theta), thetadot], dtype=np.float32)

    def step(self, u):
        th, thdot = self.state
        g, m, l, dt = self.g, self.m, self.l, self.dt
        u = np.clip(u, -self.max_torque, self.max_torque)[0]
        costs = angle_normalize(th) ** 2 + 0.1 * thdot**2 + 0.001 * (u**2)
        newthdot = thdot + (3 * g / (2 * l) * np.sin(th) + 3.0 / (m * l**2) * u) * dt
        newthdot = np.clip(newthdot, -self.max_speed, self.max_speed)
        newth = th + newthdot * dt
        self.state = np.array([newth, newthdot])
        return -costs, False


# --- MountainCarContinuous-v0 ----------------------------------------------
class MountainCarContinuous:
    min_action, max_action, min_position, max_position = -1.0, 1.0, -1.2, 0.6
    max_speed, goal_position, goal_velocity, power = 0.07, 0.45, 0, 0.0015
    max_episode_steps = 999
    continuous = True

    def __init__(self, state):
        self.state = np.array(state)

    def obs(self):
        return np.array(self.state, dtype=np.float32)

    def step(self, action):
        position = self.state[0]
        velocity = self.state[1]
        force = min(max(action[0], self.min_action), self.max_action)
        velocity += force * self.power - 0.0025 * math.cos(3 * position)
        if velocity > self.max_speed:
            velocity = self.max_speed
        if velocity < -self.max_speed:
            velocity = -self.max_speed
        position += velocity
        if position > self.max_position:
            position = self.max_position
        if position < self.min_position:
            position = self.min_position
        if position == self.min_position and velocity < 0:
            velocity = 0
        terminated = bool(position >= self.goal_position and velocity >= self.goal_velocity)
        reward = 0
        if terminated:
            reward = 100.0
        reward -= math.pow(action[0], 2) * 0.1
        self.state = np.array([position, velocity], dtype=np.float32)
        return reward, terminated


def reference(cls, init, actions):
    env = cls(init)
    rows = [(env.obs(), 0.0, False, False)]
    for k, a in enumerate(actions):
        reward, terminated = env.step(np.array([a]) if getattr(cls, "continuous", False) else int(a))
        truncated = k + 1 >= cls.max_episode_steps  # TimeLimit
        rows.append((env.obs(), reward, terminated, truncated))
        if terminated or truncated:
            break
    return rows


def exac_rollout(exac, name, init, actions, continuous):
    text = ",".join(repr(float(a)) if continuous else str(int(a)) for a in actions)
    out = subprocess.run([exac, "rollout", "--env", name, "--init", ",".join(repr(float(v)) for v in init),
                          "--actions", text],
                         check=True, capture_output=True, text=True).stdout
    rows = []
    for line in out.strip().splitlines()[1:]:
        cells = line.split(",")
        obs = np.array([float(c) for c in cells[1:-3]])
        rows.append((obs, float(cells[-3]), cells[-2] == "1", cells[-1] == "1"))
    return rows


def cases(rng, name, episodes):
    """(init, actions): Gymnasium's reset ranges, then wider starts that reach the bounds and the goal."""
    for e in range(episodes):
        if name == "Acrobot-v1":
            if e < episodes // 2:
                init = rng.uniform(-0.1, 0.1, 4)
            else:
                init = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.uniform(-4, 4, 2)])
            yield init, rng.integers(0, 3, 300)
        elif name == "Pendulum-v1":
            if e < episodes // 2:
                init = rng.uniform([-np.pi, -1.0], [np.pi, 1.0])
            else:  # angles past +-pi (angle_normalize) and speeds past the clip
                init = np.array([rng.uniform(-3 * np.pi, 3 * np.pi), rng.uniform(-8.0, 8.0)])
            yield init, rng.uniform(-3.0, 3.0, 200)  # past the +-2 bounds: clipped inside step
        elif name == "MountainCarContinuous-v0":
            init = np.array([rng.uniform(-0.6, -0.4), 0.0])
            if e % 2 == 0:
                yield init, rng.uniform(-1.5, 1.5, 999)
            else:  # push with the velocity (past the bounds): reaches the goal, and the left wall first
                yield init, pumping_actions(init, rng)
        else:
            if e < episodes // 2:
                init = np.array([rng.uniform(-0.6, -0.4), 0.0])
            else:  # anywhere on the track at any speed: reaches the left wall and sometimes the goal
                init = np.array([rng.uniform(-1.2, 0.5), rng.uniform(-0.07, 0.07)])
            yield init, rng.integers(0, 3, 200)


def pumping_actions(init, rng):
    """The actions of an energy-pumping policy (1.2 in the direction of motion, noise added) until
    the transcription's episode ends: a trajectory that reaches the goal."""
    env = MountainCarContinuous(init)
    actions = []
    for _ in range(MountainCarContinuous.max_episode_steps):
        v = float(env.state[1])
        a = (1.2 if v >= 0 else -1.2) + rng.normal(0, 0.2)
        actions.append(a)
        if env.step(np.array([a]))[1]:
            break
    return np.array(actions)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--exac", default=os.path.join(ROOT, "build", "exac"))
    parser.add_argument("--episodes", type=int, default=6, help="episodes per environment")
    args = parser.parse_args()
    failures = 0
    for name, cls in (("Acrobot-v1", Acrobot), ("MountainCar-v0", MountainCar), ("Pendulum-v1", Pendulum),
                      ("MountainCarContinuous-v0", MountainCarContinuous)):
        continuous = getattr(cls, "continuous", False)
        rng = np.random.default_rng(2026)
        worst, steps, ends = 0.0, 0, {"terminated": 0, "truncated": 0}
        for init, actions in cases(rng, name, args.episodes):
            want = reference(cls, init, actions)
            got = exac_rollout(args.exac, name, init, actions, continuous)
            if len(want) != len(got):
                print(f"FAIL {name} init={list(init)}: {len(got) - 1} steps, Gymnasium {len(want) - 1}")
                failures += 1
                continue
            for k, ((wo, wr, wt, wu), (go, gr, gt, gu)) in enumerate(zip(want, got)):
                diff = float(np.max(np.abs(wo.astype(np.float64) - go)))
                worst = max(worst, diff)
                reward_ok = abs(wr - gr) <= 1e-9 if continuous else wr == gr
                if diff > TOLERANCE or not reward_ok or wt != gt or wu != gu:
                    print(f"FAIL {name} init={list(init)} step {k}: obs {list(go)} reward {gr} flags {gt},{gu}; "
                          f"Gymnasium {list(wo)} {wr} {wt},{wu}")
                    failures += 1
                    break
            steps += len(want) - 1
            ends["terminated"] += want[-1][2]
            ends["truncated"] += want[-1][3]
        print(f"{name}: {args.episodes} episodes, {steps} steps ({ends['terminated']} terminated, "
              f"{ends['truncated']} truncated), largest observation difference {worst:.3g}")
    if failures:
        print(f"{failures} mismatches")
        return 1
    print("all trajectories agree within", TOLERANCE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
