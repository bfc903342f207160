#!/usr/bin/env python3
"""Fixed-seed regression table: proves that a refactor changed nothing.

Each row is a short `exac train` run with a fixed seed (or an `exac evaluate`
of a shipped checkpoint). Its fingerprint is the CRC-32 of the final
parameters (`parameters_crc32` in summary.json), plus the episode and env-step
counts; for evaluations, the CRC-32 of the reward list. The expected values
live in tests/crc_table.tsv.

    /usr/bin/python3 tools/crc_table.py                 # compare (exit 1 on any difference)
    /usr/bin/python3 tools/crc_table.py --record        # rewrite tests/crc_table.tsv
    /usr/bin/python3 tools/crc_table.py --only model4   # rows whose name contains "model4"

Recurrent rows run twice: once with LibTorch's GRU (EXAC_GRU_BACKEND=reference,
formerly `torch`: these rows predate the fused kernels and must never change)
and once with exac's fused kernels (the `fused-` rows, formerly `onednn-`,
the default backend).

Fingerprints are bit-exact for one machine kind, LibTorch build and BLAS
kernel (the workplace pins OpenBLAS with OPENBLAS_CORETYPE=Haswell); on
another processor, record a table first, then refactor. The `fused-`
training rows also depend on how models/ was compiled (`exac --version`:
"model kernels: native" or "portable", cmake -DEXAC_NATIVE=OFF): a portable
build compares with the rows named `...@portable`.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLE = os.path.join(ROOT, "tests", "crc_table.tsv")

# name -> arguments. Training rows: every model and algorithm, model4's
# switching with two update threads, and AMP. Short, but long enough to
# cross periodic evaluations, mode comparisons and several updates. model4's
# rows keep the config they were recorded with (no reward scaling, model4's
# default since #13) so that they still prove the same thing.
TRAIN = {
    "baseline-episodic": "--config models/configs/baseline.toml --train.algorithm episodic --episodes 40 "
                         "--train.eval_every 20",
    "baseline-a2c": "--config models/configs/baseline.toml --episodes 150 --train.eval_every 50",
    "model1-ppo": "--config models/configs/model1.toml --episodes 150 --train.n_steps 32 --train.eval_every 50",
    "model3-ppo": "--config models/configs/model3.toml --episodes 150 --train.n_steps 32 --train.eval_every 50",
    "model4-ppo-switching": "--config models/configs/model4.toml --train.normalize_rewards false "
                            "--episodes 150 --train.n_steps 32 "
                            "--train.switch_every 20 --train.switch_episodes 3 --train.update_threads 2 "
                            "--train.eval_every 50",
    "model4-ppo-dual": "--config models/configs/model4.toml --train.normalize_rewards false "
                       "--episodes 100 --train.n_steps 32 --model.mode dual "
                       "--train.update_threads 1 --train.clip_value true",
    "model4-amp": "--config models/configs/model4.toml --train.normalize_rewards false "
                  "--episodes 100 --train.n_steps 32 --amp "
                  "--train.switch_every 20 --train.switch_episodes 3",
}
EVALUATE = {
    "eval-model4-shipped": "--checkpoint weights/model4-challenging.pt --episodes 30",
    "eval-baseline-shipped": "--checkpoint weights/baseline-challenging.pt --episodes 30",
    # Noisier observations than trained on, so that rewards differ per episode.
    "eval-model4-noisy": "--checkpoint weights/model4-challenging.pt --episodes 30 --env.noise_std 0.3",
    "eval-model4-noisy-sampled": "--checkpoint weights/model4-challenging.pt --episodes 20 --sample "
                                 "--env.noise_std 0.3",
    "eval-baseline-noisy-sampled": "--checkpoint weights/baseline-challenging.pt --episodes 20 --sample "
                                   "--env.noise_std 0.3",
}


RECURRENT = [n for n in [*TRAIN, *EVALUATE] if "baseline" not in n]
ROWS = [*TRAIN, *EVALUATE, *("fused-" + n for n in RECURRENT)]


def kernels(exac):
    """native | portable: how this exac's models/ was compiled (exac --version)."""
    v = subprocess.run([exac, "--version"], capture_output=True, text=True).stdout
    return "portable" if "model kernels: portable" in v else "native"


def key(row, flavour):
    """The table's name for a row: fused training rows of a portable build carry @portable."""
    trained = row.startswith("fused-") and row[len("fused-"):] in TRAIN
    return row + "@portable" if flavour == "portable" and trained else row


def run(cmd, backend):
    env = dict(os.environ, EXAC_GRU_BACKEND=backend)
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"crc_table: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr.strip()}")
    return p.stdout


def fingerprint(exac, row, tmp):
    backend, name = ("fused", row[len("fused-"):]) if row.startswith("fused-") else ("reference", row)
    if name in TRAIN:
        out = os.path.join(tmp, row)
        run([exac, "train", *TRAIN[name].split(), "--train.checkpoint_every_s", "1000000", "--out", out], backend)
        s = json.load(open(os.path.join(out, "summary.json")))
        return f"{s['parameters_crc32']} episodes={s['episodes']} env_steps={s['env_steps']}"
    j = json.loads(run([exac, "evaluate", *EVALUATE[name].split(), "--json"], backend))
    rewards = ",".join(repr(float(r)) for r in j["rewards"])
    return f"{zlib.crc32(rewards.encode()):08x} mean={j['mean_reward']:.6f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--record", action="store_true", help="rewrite tests/crc_table.tsv")
    ap.add_argument("--exac", default=os.path.join(ROOT, "build", "exac"), help="the exac binary")
    ap.add_argument("--only", default="", help="only rows whose name contains this")
    a = ap.parse_args()
    if not os.access(a.exac, os.X_OK):
        sys.exit(f"crc_table: no exac binary at {a.exac} (build first: bash tools/setup.sh)")
    expected = {}
    if os.path.exists(TABLE):
        for line in open(TABLE):
            if line.strip() and not line.startswith("#"):
                k, v = line.rstrip("\n").split("\t", 1)
                expected[k] = v
    flavour = kernels(a.exac)
    names = [n for n in ROWS if a.only in n]
    got = {}
    tmp = tempfile.mkdtemp(prefix="exac_crc_")
    failed = 0
    try:
        for n in names:
            k = key(n, flavour)
            got[k] = fingerprint(a.exac, n, tmp)
            want = expected.get(k)
            ok = a.record or want == got[k]
            failed += not ok
            print(f"{'ok  ' if ok else 'DIFF'} {k:31} {got[k]}" + ("" if ok else f"   expected {want}"),
                  flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if a.record:
        expected.update(got)
        with open(TABLE + ".tmp", "w") as f:
            f.write("# Fixed-seed fingerprints (tools/crc_table.py); rewrite with --record only when a\n"
                    "# change of results is intended, and say why in the commit.\n")
            for n in ROWS:
                for k in dict.fromkeys([n, key(n, "portable")]):
                    if k in expected:
                        f.write(f"{k}\t{expected[k]}\n")
        os.replace(TABLE + ".tmp", TABLE)
        print(f"recorded {len(got)} rows in {os.path.relpath(TABLE, ROOT)}")
        return 0
    print(f"{len(names) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
