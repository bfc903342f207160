#!/usr/bin/python3
"""A plain PyTorch-Python version of exac's recurrent PPO loop, the reference
that tools/bench_python.sh runs side by side with `exac train`.

It does the work exac's loop does with the shipped configs
(models/configs/model4.toml, model1.toml): 16 vectorised CartPoles with
observation noise, windows of the last 8 normalised observations (front
padding for a new episode, padded steps rotated out of the forward GRU), the
same networks (model4: a BiGRU path with LayerNorm and a projection and a
UniGRU path with LayerNorm, shared temporal and feature attention heads,
dropout 0.1 on the context; model1: one GRU and the heads), 128 steps per env
per update, GAE, z-scored advantages, PPO 4 epochs x 4 minibatches of 512
with Adam and a 0.5 gradient-norm clip; model4 also trains its inactive path
off-policy in the first epoch, as exac does. It uses nn.GRU and one thread
(torch.set_num_threads(1)), as a user writing this loop in PyTorch would.

usage: python_ppo.py --model model4|model1 --steps N [--seed S]
prints one JSON line: env_steps, wall_s, cpu_s, steps_per_s.
"""
import argparse
import json
import math
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

NUM_ENVS, N_STEPS, WINDOW, HIDDEN, FEATURES, ACTIONS = 16, 128, 8, 64, 4, 2
EPOCHS, MINIBATCHES, CLIP, LR, GAMMA, LAMBDA, VALUE_COEF, MAX_NORM = 4, 4, 0.2, 1e-3, 0.99, 0.95, 0.5, 0.5


class CartPoles:
    """Gymnasium's CartPole-v1 equations over NUM_ENVS copies, with Gaussian observation noise."""

    def __init__(self, n, seed, noise=0.05):
        self.rng = np.random.default_rng(seed)
        self.n, self.noise = n, noise
        self.state = self.rng.uniform(-0.05, 0.05, (n, 4))
        self.steps = np.zeros(n, dtype=np.int64)

    def observe(self):
        return (self.state + self.rng.normal(0.0, self.noise, self.state.shape)).astype(np.float32)

    def step(self, actions):
        x, x_dot, theta, theta_dot = self.state.T
        force = np.where(actions == 1, 10.0, -10.0)
        cos, sin = np.cos(theta), np.sin(theta)
        temp = (force + 0.05 * theta_dot**2 * sin) / 1.1
        theta_acc = (9.8 * sin - cos * temp) / (0.5 * (4.0 / 3.0 - 0.1 * cos**2 / 1.1))
        x_acc = temp - 0.05 * theta_acc * cos / 1.1
        self.state = np.stack([x + 0.02 * x_dot, x_dot + 0.02 * x_acc, theta + 0.02 * theta_dot,
                               theta_dot + 0.02 * theta_acc], 1)
        self.steps += 1
        terminated = (np.abs(self.state[:, 0]) > 2.4) | (np.abs(self.state[:, 2]) > 0.2095)
        truncated = self.steps >= 500
        done = terminated | truncated
        if done.any():
            self.state[done] = self.rng.uniform(-0.05, 0.05, (int(done.sum()), 4))
            self.steps[done] = 0
        return np.ones(self.n, dtype=np.float32), terminated, done


class Normalizer:
    def __init__(self):
        self.mean, self.var, self.count = np.zeros(FEATURES), np.ones(FEATURES), 1e-4

    def __call__(self, obs):
        m, v, c = obs.mean(0), obs.var(0), obs.shape[0]
        d, total = m - self.mean, self.count + c
        self.mean = self.mean + d * c / total
        self.var = (self.var * self.count + v * c + d**2 * self.count * c / total) / total
        self.count = total
        return np.clip((obs - self.mean) / np.sqrt(self.var + 1e-8), -10, 10).astype(np.float32)


class WindowGRU(nn.Module):
    def __init__(self, bidirectional):
        super().__init__()
        self.fwd = nn.GRU(FEATURES, HIDDEN, batch_first=True)
        self.bwd = nn.GRU(FEATURES, HIDDEN, batch_first=True) if bidirectional else None

    def forward(self, x, mask):
        b, t, f = x.shape
        length = mask.sum(1).long()
        if bool((length == t).all()):
            out = self.fwd(x)[0]
        else:
            steps = torch.arange(t).unsqueeze(0)
            shift = (t - length).unsqueeze(1)
            left = x.gather(1, ((steps + shift) % t).unsqueeze(-1).expand(b, t, f))
            out_left = self.fwd(left)[0]
            out = out_left.gather(1, ((steps - shift + t) % t).unsqueeze(-1).expand(b, t, HIDDEN))
        if self.bwd is None:
            return out
        return torch.cat([out, self.bwd(x.flip(1))[0].flip(1)], -1)


class Head(nn.Module):
    def __init__(self, width, out, dropout):
        super().__init__()
        self.score, self.feature = nn.Linear(width, 1), nn.Linear(width, FEATURES)
        self.hidden, self.out = nn.Linear(width + FEATURES, width), nn.Linear(width, out)
        self.dropout = dropout

    def forward(self, h, mask, newest):
        alpha = torch.softmax(self.score(h).squeeze(-1).masked_fill(mask <= 0, -math.inf), 1)
        c = F.dropout((alpha.unsqueeze(-1) * h).sum(1), self.dropout, self.training)
        beta = torch.softmax(self.feature(c), -1)
        return self.out(torch.tanh(self.hidden(torch.cat([c, FEATURES * beta * newest], -1))))


class Model(nn.Module):
    def __init__(self, kind):
        super().__init__()
        self.kind = kind
        if kind == "model4":
            self.bi, self.bi_norm, self.bi_project = WindowGRU(True), nn.LayerNorm(2 * HIDDEN), nn.Linear(2 * HIDDEN, HIDDEN)
            self.uni, self.uni_norm = WindowGRU(False), nn.LayerNorm(HIDDEN)
            dropout = 0.1
        else:
            self.uni, self.uni_norm = WindowGRU(False), None
            dropout = 0.0
        self.actor, self.critic = Head(HIDDEN, ACTIONS, dropout), Head(HIDDEN, 1, dropout)

    def forward(self, w, mask, mode):
        if mode == "bi":
            h = self.bi_project(self.bi_norm(self.bi(w, mask)))
        else:
            h = self.uni(w, mask)
            if self.uni_norm is not None:
                h = self.uni_norm(h)
        newest = w[:, -1]
        return self.actor(h, mask, newest), self.critic(h, mask, newest).squeeze(-1)


def losses(model, mode, w, m, a, old_logp, adv, ret):
    logits, value = model(w, m, mode)
    logp = torch.log_softmax(logits, -1).gather(1, a.unsqueeze(1)).squeeze(1)
    ratio = (logp - old_logp).exp()
    policy = -torch.min(ratio * adv, ratio.clamp(1 - CLIP, 1 + CLIP) * adv).mean()
    return policy + VALUE_COEF * (ret - value).pow(2).mean()


def train(kind, budget, seed):
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    model = Model(kind)
    opt = torch.optim.Adam(model.parameters(), lr=LR)
    mode, inactive = ("bi", "uni") if kind == "model4" else ("uni", None)
    envs, norm = CartPoles(NUM_ENVS, seed), Normalizer()
    window = np.zeros((NUM_ENVS, WINDOW, FEATURES), np.float32)
    mask = np.zeros((NUM_ENVS, WINDOW), np.float32)

    def push(obs, reset):
        window[reset] = 0
        mask[reset] = 0
        window[:, :-1] = window[:, 1:].copy()
        mask[:, :-1] = mask[:, 1:].copy()
        window[:, -1] = obs
        mask[:, -1] = 1

    push(norm(envs.observe()), np.ones(NUM_ENVS, bool))
    steps = 0
    while steps < budget:
        W = np.zeros((N_STEPS, NUM_ENVS, WINDOW, FEATURES), np.float32)
        M = np.zeros((N_STEPS, NUM_ENVS, WINDOW), np.float32)
        A = np.zeros((N_STEPS, NUM_ENVS), np.int64)
        LP, V, R, D = (np.zeros((N_STEPS, NUM_ENVS), np.float32) for _ in range(4))
        model.eval()
        with torch.no_grad():
            for t in range(N_STEPS):
                W[t], M[t] = window, mask
                logits, value = model(torch.from_numpy(window), torch.from_numpy(mask), mode)
                logp = torch.log_softmax(logits, -1)
                action = torch.multinomial(logp.exp(), 1).squeeze(1)
                A[t], LP[t], V[t] = action.numpy(), logp.gather(1, action.unsqueeze(1)).squeeze(1).numpy(), value.numpy()
                reward, terminated, done = envs.step(A[t])
                R[t], D[t] = reward, terminated
                push(norm(envs.observe()), done)
            last = model(torch.from_numpy(window), torch.from_numpy(mask), mode)[1].numpy()
        steps += N_STEPS * NUM_ENVS
        adv = np.zeros_like(R)
        gae = np.zeros(NUM_ENVS, np.float32)
        for t in reversed(range(N_STEPS)):
            nxt = last if t == N_STEPS - 1 else V[t + 1]
            delta = R[t] + GAMMA * nxt * (1 - D[t]) - V[t]
            gae = delta + GAMMA * LAMBDA * (1 - D[t]) * gae
            adv[t] = gae
        ret = adv + V
        flat = lambda x, *shape: torch.from_numpy(x.reshape(N_STEPS * NUM_ENVS, *shape))
        w_all, m_all, a_all = flat(W, WINDOW, FEATURES), flat(M, WINDOW), flat(A)
        lp_all, ret_all, adv_all = flat(LP), flat(ret), flat(adv)
        adv_all = (adv_all - adv_all.mean()) / (adv_all.std() + 1e-8)
        model.train()
        rows = N_STEPS * NUM_ENVS
        for epoch in range(EPOCHS):
            order = torch.randperm(rows)
            for k in range(MINIBATCHES):
                idx = order[k * rows // MINIBATCHES:(k + 1) * rows // MINIBATCHES]
                args = (w_all[idx], m_all[idx], a_all[idx], lp_all[idx], adv_all[idx], ret_all[idx])
                loss = losses(model, mode, *args)
                if inactive is not None and epoch == 0:
                    loss = loss + losses(model, inactive, *args)
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(model.parameters(), MAX_NORM)
                opt.step()
    return steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", choices=["model4", "model1"], default="model4")
    ap.add_argument("--steps", type=int, default=51200, help="env steps (a multiple of 2048)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    wall, cpu = time.perf_counter(), time.process_time()
    steps = train(args.model, args.steps, args.seed)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(json.dumps({"model": args.model, "env_steps": steps, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
                      "steps_per_s": round(steps / wall, 1)}))


if __name__ == "__main__":
    main()
