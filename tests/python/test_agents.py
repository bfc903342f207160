"""exac.load against the command line: the same actions, probabilities and values as `exac act`
(checkpoints and exports, window and carried memory), the same rewards as `exac evaluate`, the
context the agent keeps or is given, and bad input.

Run by ctest (test `python`) with PYTHONPATH=build/python, EXAC=build/exac and EXAC_SOURCE=the
source tree (for weights/).
"""

import copy
import json
import os
import subprocess

import numpy as np
import pytest

import exac

EXAC = os.environ.get("EXAC", "build/exac")
SOURCE = os.environ.get("EXAC_SOURCE", ".")
MODEL4 = os.path.join(SOURCE, "weights", "model4-challenging.pt")
MODEL4_EXPORT = os.path.join(SOURCE, "weights", "model4-challenging.torchscript.pt")
BASELINE = os.path.join(SOURCE, "weights", "baseline-challenging.pt")


def cli_act(flag, path, lines):
    """`exac act` on observation lines (blank line: a new episode): per line (action, probs, value) or None."""
    text = "\n".join("" if o is None else ",".join(f"{v:.9g}" for v in o) for o in lines) + "\n"
    out = subprocess.run([EXAC, "act", flag, path, "--probs", "--json"], input=text, check=True,
                         capture_output=True, text=True).stdout.split("\n")
    rows = []
    for line in out[:len(lines)]:
        if not line:
            rows.append(None)
            continue
        j = json.loads(line)
        rows.append((j["action"], np.array(j["probs"]), j["value"]))
    return rows


def observations(env_id, seed, steps, **options):
    """A trajectory of raw observations from exac's own env, acting 0/1 alternately (continuous: -1/+1)."""
    env = exac.make(env_id, seed=seed, **options)
    obs, _ = env.reset()
    out = [obs]
    for k in range(steps - 1):
        discrete = hasattr(env.action_space, "n")
        action = k % env.action_space.n if discrete else np.array([1.0 if k % 2 else -1.0], dtype=np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
        out.append(obs)
    return out


def trained_and_exported(tmp_path_factory, name, config, *flags):
    """A run of a few updates of `config` with `flags`: its latest.pt and that checkpoint's export."""
    d = tmp_path_factory.mktemp(name)
    subprocess.run([EXAC, "train", "--config", os.path.join(SOURCE, "models", "configs", config), *flags,
                    "--train.max_env_steps", "4096", "--train.eval_every", "0", "--out", str(d / "run")],
                   check=True, capture_output=True)
    ck = str(d / "run" / "latest.pt")
    ts = str(d / f"{name}.ts.pt")
    subprocess.run([EXAC, "export", "--checkpoint", ck, "--out", ts], check=True, capture_output=True)
    return ck, ts


@pytest.fixture(scope="module")
def carried(tmp_path_factory):
    """A small carried model1 trained for a few updates, and its export."""
    return trained_and_exported(tmp_path_factory, "carried", "model1.toml", "--env", "CartPole-v1",
                                "--env.mask_velocity", "true", "--model.memory", "carried", "--train.bptt", "32")


def streams_match_cli(agent, flag, path, episodes):
    """Plays the episodes through agent.act/value one stream at a time and checks every line against exac act."""
    lines = []
    for e in episodes:
        lines += list(e) + [None]
    expected = cli_act(flag, path, lines)
    agent.reset()
    start = True
    for obs, want in zip(lines, expected):
        if obs is None:
            start = True
            continue
        value = agent.value(obs, episode_start=[start])
        probs = agent.probabilities(obs, episode_start=[start])
        action = agent.act(obs, episode_start=[start])
        start = False
        assert action == want[0]
        np.testing.assert_array_equal(probs, np.float32(want[1]))  # the same float32 computation
        assert value == pytest.approx(want[2], rel=1e-6)


def test_checkpoint_and_export_act_as_exac_act():
    episodes = [observations("ChallengingCartPole-v1", s, 20) for s in (1, 2)]
    streams_match_cli(exac.load(MODEL4), "--checkpoint", MODEL4, episodes)
    streams_match_cli(exac.load(MODEL4_EXPORT), "--model", MODEL4_EXPORT, episodes)
    streams_match_cli(exac.load(BASELINE), "--checkpoint", BASELINE, episodes)


def test_carried_memory_acts_as_exac_act(carried):
    ck, ts = carried
    episodes = [observations("CartPole-v1", s, 30, mask_velocity=True) for s in (3, 4)]
    a = exac.load(ck)
    assert a.memory == "carried" and a.info["state_size"] == 64
    streams_match_cli(a, "--checkpoint", ck, episodes)
    streams_match_cli(exac.load(ts), "--model", ts, episodes)


def test_a_batch_is_independent_streams():
    agent = exac.load(MODEL4)
    episodes = [observations("ChallengingCartPole-v1", s, 12) for s in (5, 6, 7)]
    batch = [agent.act(np.stack([e[k] for e in episodes])) for k in range(12)]
    for i, e in enumerate(episodes):
        single = exac.load(MODEL4)
        assert [single.act(o) for o in e] == [int(b[i]) for b in batch]


def test_explicit_state_is_returned_and_the_one_given_is_kept(carried):
    agent = exac.load(carried[0])
    obs = observations("CartPole-v1", 8, 6, mask_velocity=True)
    state = agent.initial_state(1)
    kept = []
    for o in obs:
        before = state.carried.copy()
        action, new = agent.act(o, state=state)
        np.testing.assert_array_equal(state.carried, before)  # the state passed is not changed
        kept.append(action)
        state = new
    assert not np.array_equal(state.carried, agent.initial_state(1).carried)
    agent.reset()
    assert [agent.act(o) for o in obs] == kept
    snapshot = copy.copy(state)
    np.testing.assert_array_equal(snapshot.carried, state.carried)


def test_sampling_is_seeded():
    obs = observations("ChallengingCartPole-v1", 9, 30)
    runs = []
    for _ in range(2):
        agent = exac.load(MODEL4, seed=11)
        runs.append([agent.act(o, greedy=False) for o in obs])
    assert runs[0] == runs[1]
    assert set(runs[0]) <= {0, 1}


def test_evaluate_gives_exac_evaluates_rewards(carried):
    for path, flag in [(MODEL4, "--checkpoint"), (carried[0], "--checkpoint"), (MODEL4_EXPORT, "--model")]:
        out = subprocess.run([EXAC, "evaluate", flag, path, "--episodes", "4", "--seed", "77", "--json"],
                             check=True, capture_output=True, text=True).stdout
        want = json.loads(out)["rewards"]
        got = exac.load(path).evaluate(episodes=4, seed=77)
        assert got.dtype == np.float64 and list(got) == want
    masked = exac.load(carried[0]).evaluate(env="CartPole-v1", episodes=2, seed=5, mask_velocity=True)
    assert len(masked) == 2


def test_mode_and_info():
    agent = exac.load(MODEL4, mode="uni")
    assert agent.info["mode"] == "uni" and agent.info["model_kind"] == "model4"
    assert agent.env_id == "ChallengingCartPole-v1"
    assert agent.observation_space.shape == (4,) and agent.action_space.n == 2
    assert "model4" in repr(agent)


@pytest.mark.parametrize("call,error,message", [
    (lambda: exac.load("no/such/file.pt"), FileNotFoundError, "no such checkpoint or export"),
    (lambda: exac.load(os.path.join(SOURCE, "weights", "README.md")), RuntimeError, "README.md"),
    (lambda: exac.load(MODEL4, mode="tri"), ValueError, "mode"),
    (lambda: exac.load(MODEL4_EXPORT, mode="uni"), ValueError, "exported in"),
    (lambda: exac.load(MODEL4, seed=-1), ValueError, "seed"),
    (lambda: exac.load(MODEL4).act(np.zeros(3)), ValueError, r"shape \(4,\) or \(B, 4\)"),
    (lambda: exac.load(MODEL4).act(np.zeros((2, 5))), ValueError, r"shape \(4,\) or \(B, 4\)"),
    (lambda: exac.load(MODEL4).act(np.array([0.0, np.nan, 0.0, 0.0])), ValueError, "not finite"),
    (lambda: exac.load(MODEL4).act(np.array(["a", "b", "c", "d"])), TypeError, "numbers"),
    (lambda: exac.load(MODEL4).act(np.zeros(4), state="x"), TypeError, "AgentState"),
    (lambda: exac.load(MODEL4).act(np.zeros(4), episode_start=[True, False]), ValueError, "episode_start"),
    (lambda: exac.load(MODEL4).evaluate(episodes=0), ValueError, "episodes"),
    (lambda: exac.load(MODEL4).evaluate(env="Acrobot-v1"), ValueError, "Acrobot"),
    (lambda: exac.load(MODEL4).evaluate(episodes=2.5), TypeError, "episodes"),
])
def test_bad_input(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_a_batch_of_another_size_needs_a_reset():
    agent = exac.load(MODEL4)
    agent.act(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="agent.reset()"):
        agent.act(np.zeros((3, 4)))
    agent.reset()
    assert agent.act(np.zeros((3, 4))).shape == (3,)


@pytest.mark.parametrize("method,target", [("grad", "policy"), ("ig", "value")])
def test_saliency_gives_exac_saliencys_numbers(method, target):
    out = subprocess.run([EXAC, "saliency", "--checkpoint", MODEL4, "--method", method, "--target", target,
                          "--episodes", "2", "--seed", "31", "--json"], check=True, capture_output=True,
                         text=True).stdout
    want = json.loads(out)
    got = exac.load(MODEL4).saliency(method=method, target=target, episodes=2, seed=31)
    assert got["variables"] == want["variables"]
    np.testing.assert_allclose(got["importance"], want["importance"], rtol=1e-12)
    n = want["steps"]
    assert got["maps"].shape == (n, 8, 4) and got["observations"].shape == (n, 4) and got["actions"].shape == (n,)
    assert got["lag"]["median"] == want["lag"]["median"] and got["lag"]["p90"] == want["lag"]["p90"]
    np.testing.assert_allclose(got["lag"]["mass"], want["lag"]["mass"], rtol=1e-12)


def test_saliency_through_carried_memory(carried):
    got = exac.load(carried[0]).saliency(episodes=1, horizon=16)
    assert got["maps"].shape[1:] == (16, 2) and len(got["lag"]["mass"]) == 16
    with pytest.raises(ValueError, match="not an export"):
        exac.load(carried[1]).saliency()
    with pytest.raises(ValueError, match="own mode"):
        exac.load(MODEL4, mode="uni").saliency()
    with pytest.raises(ValueError, match="method"):
        exac.load(MODEL4).saliency(method="smooth")


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    """A model1 with a Gaussian policy trained a little on Pendulum-v1 (docs/continuous.md), and its export."""
    return trained_and_exported(tmp_path_factory, "pendulum", "pendulum-model1.toml")


@pytest.mark.parametrize("which", ["checkpoint", "export"])
def test_a_continuous_agent_acts_as_exac_act(pendulum, which):
    ck, ts = pendulum
    path, flag = (ck, "--checkpoint") if which == "checkpoint" else (ts, "--model")
    agent = exac.load(path, seed=3)
    assert agent.continuous and agent.action_space.shape == (1,)
    assert list(agent.action_space.low) == [-2.0] and list(agent.action_space.high) == [2.0]
    obs = observations("Pendulum-v1", 4, 12)
    text = "\n".join(",".join(f"{v:.9g}" for v in o) for o in obs) + "\n"
    out = subprocess.run([EXAC, "act", flag, path, "--probs", "--json"], input=text, check=True,
                         capture_output=True, text=True).stdout.split("\n")
    for o, line in zip(obs, out):
        want = json.loads(line)
        mean, std = agent.distribution(o)
        assert mean.shape == (1,) and std.shape == (1,)
        np.testing.assert_allclose(mean, want["mean"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(std, want["std"], rtol=1e-6)
        assert agent.value(o) == pytest.approx(want["value"], rel=1e-5, abs=1e-5)
        action = agent.act(o)
        assert action.dtype == np.float64 and action.shape == (1,)
        np.testing.assert_allclose(action, want["action"], rtol=1e-5, atol=1e-6)
        assert -2.0 <= action[0] <= 2.0
    # Sampled: mean + std z, clipped; a batch gives [B, A].
    agent.reset()
    batch = np.stack(obs[:5])
    sampled = agent.act(batch, greedy=False)
    assert sampled.shape == (5, 1) and np.all(np.abs(sampled) <= 2.0)
    agent.reset()
    assert not np.allclose(sampled, agent.act(batch))
    with pytest.raises(ValueError, match="continuous actions: a Gaussian policy has no action probabilities"):
        agent.probabilities(obs[0])
    # Evaluation is exac evaluate's.
    cli = json.loads(subprocess.run([EXAC, "evaluate", flag, path, "--episodes", "3", "--json"], check=True,
                                    capture_output=True, text=True).stdout)
    np.testing.assert_allclose(agent.evaluate(episodes=3), cli["rewards"], rtol=1e-9)


def test_a_continuous_agents_saliency_is_that_of_its_mean(pendulum):
    ck, _ = pendulum
    s = exac.load(ck).saliency(episodes=2)
    assert s["policy_target"] == "the policy's mean torque"
    assert s["actions"].shape == (400, 1) and np.all(np.abs(s["actions"]) <= 2.0)
    cli = json.loads(subprocess.run([EXAC, "saliency", "--checkpoint", ck, "--episodes", "2", "--json"], check=True,
                                    capture_output=True, text=True).stdout)
    np.testing.assert_allclose(s["importance"], cli["importance"], rtol=1e-6)
    assert cli["policy_target"] == s["policy_target"]


def test_a_discrete_agent_has_no_gaussian():
    agent = exac.load(BASELINE)
    assert not agent.continuous
    with pytest.raises(ValueError, match="takes discrete actions"):
        agent.distribution([0.0, 0.0, 0.0, 0.0])
