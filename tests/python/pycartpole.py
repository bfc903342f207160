"""CartPole-v1 in pure Python with the float64 equations of exac's native CartPole (envs/cartpole.cpp),
in the same order, drawing its resets from exac's generator: trained on, it gives the native run's
parameters bit for bit (test_external_env.py). Also the example of docs/python.md, "Your own
environment", and the Python side of tests/bench/python_train.py.

Gymnasium's Env API: reset(seed=None) -> (obs, info), step(action) -> (obs, reward, terminated,
truncated, info), observation_space and action_space (gymnasium.spaces when gymnasium is
importable, exac.spaces look-alikes otherwise).
"""

import math

import numpy as np

import exac
from exac import spaces

GRAVITY = 9.8
MASS_CART = 1.0
MASS_POLE = 0.1
HALF_LENGTH = 0.5
FORCE_MAG = 10.0
TAU = 0.02
THETA_THRESHOLD = 12.0 * 2.0 * math.pi / 360.0
X_THRESHOLD = 2.4
MAX_EPISODE_STEPS = 500


class _Spec:
    max_episode_steps = MAX_EPISODE_STEPS


class PyCartPole:
    spec = _Spec()
    observation_names = ["cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"]

    def __init__(self):
        high = np.array([X_THRESHOLD * 2, np.finfo(np.float32).max, THETA_THRESHOLD * 2,
                         np.finfo(np.float32).max], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, (4,), np.float32)
        self.action_space = spaces.Discrete(2)
        self.rng = exac.Rng(0)
        self.state = None
        self.steps = 0

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = exac.Rng(seed)
        self.state = [self.rng.uniform(-0.05, 0.05) for _ in range(4)]
        self.rng.uniform(0.1, 1.0)  # the native env draws its perturbation frequency at every reset
        self.steps = 0
        return np.array(self.state), {}

    def step(self, action):
        x, x_dot, theta, theta_dot = self.state
        force = FORCE_MAG if action == 1 else -FORCE_MAG
        total_mass = MASS_POLE + MASS_CART
        polemass_length = MASS_POLE * HALF_LENGTH
        costheta = math.cos(theta)
        sintheta = math.sin(theta)
        temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass
        thetaacc = (GRAVITY * sintheta - costheta * temp) / (
            HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / total_mass))
        xacc = temp - polemass_length * thetaacc * costheta / total_mass
        x = x + TAU * x_dot
        x_dot = x_dot + TAU * xacc
        theta = theta + TAU * theta_dot
        theta_dot = theta_dot + TAU * thetaacc
        x += 0.0 - 0.0  # the native env's perturbation offsets, zero in CartPole-v1 (kept: the sign of a zero)
        x_dot += 0.0 - 0.0
        self.state = [x, x_dot, theta, theta_dot]
        self.steps += 1
        terminated = x < -X_THRESHOLD or x > X_THRESHOLD or theta < -THETA_THRESHOLD or theta > THETA_THRESHOLD
        truncated = self.steps >= MAX_EPISODE_STEPS
        return np.array(self.state), 1.0, terminated, truncated, {}

    def close(self):
        pass


def make():
    return PyCartPole()
