"""Exports load in PyTorch (Debian's python3-torch) and give exac's outputs.

usage: /usr/bin/python3 export_test.py FIXTURES_DIR SOURCE_DIR
FIXTURES_DIR holds one folder per model and mode (written by deploy_test):
model.pt and expected.json with the inputs and exac's native outputs.
"""
import json
import pathlib
import sys

import torch

fixtures, source = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
failures = []


def close(name, got, want, tol=1e-6):
    want = torch.tensor(want, dtype=torch.float32).reshape(got.shape)
    diff = (got.float() - want).abs().max().item() if got.numel() else 0.0
    if diff > tol:
        failures.append(f"{name}: max difference {diff:g} > {tol:g}")


every = sorted(p for p in fixtures.iterdir() if (p / "expected.json").exists())
cases = [p for p in every if not p.name.startswith("continuous_")]
continuous = [p for p in every if p.name.startswith("continuous_")]
if len(cases) < 14 or len(continuous) < 5:
    sys.exit(f"expected 14 discrete and 5 continuous fixtures in {fixtures}, found {len(cases)} and "
             f"{len(continuous)}")

# Continuous actions (docs/continuous.md): the mean, log_std and the mean clipped to the bounds.
for case in continuous:
    e = json.loads((case / "expected.json").read_text())
    m = torch.jit.load(str(case / "model.pt"))
    window = torch.tensor(e["window"], dtype=torch.float32).reshape(e["window_shape"])
    mask = torch.tensor(e["mask"], dtype=torch.float32).reshape(e["window_shape"][:2])
    with torch.no_grad():
        mean, value = m(window, mask)
        mean2, log_std = m.distribution(window, mask)
        action = m.act(window, mask)
    close(f"{case.name} mean", mean, e["mean"], tol=1e-5)
    close(f"{case.name} log_std", log_std[0], e["log_std"])
    close(f"{case.name} action", action, e["action"], tol=1e-5)
    if not m.continuous or action.dtype != torch.float64 or not torch.equal(mean, mean2):
        failures.append(f"{case.name}: continuous {m.continuous}, act dtype {action.dtype}")
    if not (action <= m.action_high).all() or not (action >= m.action_low).all():
        failures.append(f"{case.name}: act leaves the bounds {m.action_low} {m.action_high}")
    # exac act on the same export, one observation per line, a reset between
    # rows (each row its own episode here): the actions PyTorch gives.
    if len(sys.argv) > 3 and e["window_shape"][1] == 4:
        import subprocess
        lines = []
        for row in range(window.shape[0]):
            if row:
                lines.append("reset")
            lines += [",".join(f"{v:.9g}" for v in window[row, k].tolist()) for k in range(window.shape[1])]
        acted = subprocess.run([sys.argv[3], "act", "--model", str(case / "model.pt")], input="\n".join(lines) + "\n",
                               check=True, capture_output=True, text=True).stdout.split("\n")
        ends = [i for i, l in enumerate(lines) if l != "reset" and (i + 1 == len(lines) or lines[i + 1] == "reset")]
        got = [[float(v) for v in acted[i].split(",")] for i in ends]
        close(f"{case.name} exac act", torch.tensor(got, dtype=torch.float64), action.flatten().tolist(), tol=1e-5)

for case in cases:
    e = json.loads((case / "expected.json").read_text())
    m = torch.jit.load(str(case / "model.pt"))
    for attr in ("model_kind", "mode", "window_length", "observation_names", "exac_version", "env_name",
                 "value_scale"):
        if not hasattr(m, attr):
            failures.append(f"{case.name}: no attribute {attr}")
    if m.model_kind != e["kind"] or m.mode != e["mode"]:
        failures.append(f"{case.name}: metadata {m.model_kind}/{m.mode}")
    window = torch.tensor(e["window"], dtype=torch.float32).reshape(e["window_shape"])
    mask = torch.tensor(e["mask"], dtype=torch.float32).reshape(e["window_shape"][:2])
    with torch.no_grad():
        logits, value = m(window, mask)
        actions = m.act(window, mask)
    close(f"{case.name} logits", logits, e["logits"])
    close(f"{case.name} value", value, e["value"])
    if not torch.equal(actions, logits.argmax(-1)):
        failures.append(f"{case.name}: act is not the argmax")
    if e["kind"] not in ("baseline", "framestack"):
        temporal, feature = m.attention(window, mask)
        close(f"{case.name} temporal attention", temporal, e["temporal"])
        close(f"{case.name} feature attention", feature, e["feature"])
    close(f"{case.name} saliency", m.saliency(window, mask), e["saliency"], tol=1e-5)
    # Any batch size (nothing is frozen by tracing).
    with torch.no_grad():
        one, _ = m(window[:1], mask[:1])
    close(f"{case.name} batch of one", one, e["logits"][:2], tol=1e-5)

# The shipped exports load and act.
for name in ("model4-challenging", "baseline-challenging"):
    path = source / "weights" / f"{name}.torchscript.pt"
    m = torch.jit.load(str(path))
    t = m.window_length
    window = torch.zeros(1, t, 4)
    window[0, -1] = torch.tensor([0.01, 0.0, 0.02, 0.0])
    mask = torch.zeros(1, t)
    mask[0, -1] = 1
    with torch.no_grad():
        logits, value = m(window, mask)
    if logits.shape != (1, 2) or not torch.isfinite(value).all():
        failures.append(f"weights/{path.name}: bad outputs {logits} {value}")
    if m.env_name != "ChallengingCartPole-v1":
        failures.append(f"weights/{path.name}: env {m.env_name}")
    # value * value_scale is in reward units: model4 trained with reward scaling, the baseline without.
    if not (m.value_scale > 1 if name.startswith("model4") else m.value_scale == 1.0):
        failures.append(f"weights/{path.name}: value_scale {m.value_scale}")

# An export made on Acrobot (3 actions, 6 observations, window 8) gives, in
# PyTorch with a window kept as exac keeps it, the actions `exac act` prints.
if len(sys.argv) > 3:
    import subprocess
    exac = sys.argv[3]
    path = source / "weights" / "acrobot-model4.torchscript.pt"
    m = torch.jit.load(str(path))
    actions = ",".join(str(k % 3) for k in range(60))
    roll = subprocess.run([exac, "rollout", "--env", "Acrobot-v1", "--seed", "11", "--actions", actions],
                          check=True, capture_output=True, text=True).stdout.split()[1:]
    lines = [",".join(r.split(",")[1:7]) for r in roll]
    acted = subprocess.run([exac, "act", "--model", str(path)], input="\n".join(lines) + "\n", check=True,
                           capture_output=True, text=True).stdout.split()
    t, f = m.window_length, m.observation_size
    window, mask, mine = torch.zeros(1, t, f), torch.zeros(1, t), []
    for line in lines:
        window = torch.roll(window, -1, dims=1)
        mask = torch.roll(mask, -1, dims=1)
        window[0, -1] = torch.tensor([float(v) for v in line.split(",")])
        mask[0, -1] = 1
        with torch.no_grad():
            mine.append(str(int(m.act(window, mask)[0])))
    if m.env_name != "Acrobot-v1" or m.num_actions != 3 or f != 6 or list(m.observation_names)[4] != "theta1_dot":
        failures.append(f"weights/{path.name}: metadata {m.env_name} {m.num_actions} {list(m.observation_names)}")
    if acted != mine or len(mine) != len(lines):
        failures.append(f"weights/{path.name}: exac act {acted} against PyTorch {mine}")
    elif len(set(mine)) < 2:
        failures.append(f"weights/{path.name}: one action only ({mine[0]}): the check proves little")

for f in failures:
    print("FAIL:", f)
print(f"export_test.py: {len(cases)} exports checked, {len(failures)} failures")
sys.exit(1 if failures else 0)
