#!/usr/bin/env bash
# tools/tune.py with the real Optuna (python3-optuna) on SQLite: a tiny search,
# two processes on one study, a pruned trial, failed trials, bad input.
# usage: tune_test.sh EXAC SOURCE_DIR TMP_DIR
set -u
EXAC=$1
SRC=$2
TMP=$3
source "$SRC/tests/lib.sh"
tune() { /usr/bin/python3 "$SRC/tools/tune.py" --exac "$EXAC" --config "$SRC/models/configs/baseline.toml" \
  --set env.name=CartPole-v1 --set train.eval_every=40 --set train.stop_reward=0 --episodes 80 \
  --eval-episodes 5 --quiet "$@"; }
# states DB STUDY: "complete=N pruned=N fail=N" of a study
states() { /usr/bin/python3 -c "
import optuna, collections
s = optuna.load_study(study_name='$2', storage='sqlite:///$1')
c = collections.Counter(t.state.name.lower() for t in s.trials)
print(' '.join(f'{k}={c[k]}' for k in ('complete', 'pruned', 'fail')))"; }

printf '[train.lr]\ntype = "float"\nlow = 3e-4\nhigh = 3e-3\nlog = true\n[model.hidden]\ntype = "int"\nlow = 16\nhigh = 64\n' >space.toml

# --- a tiny search; the best config round-trips into exac train ---------------------------------
tune --space space.toml --n-trials 3 --study tiny --out out >tiny.out 2>tiny.err
check "tiny search exit 0" test $? -eq 0
check "tiny: 3 complete" test "$(states out/tiny.db tiny)" = "complete=3 pruned=0 fail=0"
check "tiny: summary table" bash -c "grep -q '^| trial | state | reward | model.hidden | train.lr |' tiny.out && test \$(grep -c '| complete |' out/tiny/trials.md) -eq 3"
check "tiny: best config written" bash -c "grep -q '^# Found by tools/tune.py' out/tiny/best.toml && grep -q '^episodes = 10000' out/tiny/best.toml"
"$EXAC" train --config out/tiny/best.toml --episodes 10 --out roundtrip >rt.out 2>&1
check "best config trains" test $? -eq 0
best_lr=$(/usr/bin/python3 -c "
import optuna; print(repr(optuna.load_study(study_name='tiny', storage='sqlite:///out/tiny.db').best_params['train.lr']))")
check "best config holds the best parameters" /usr/bin/python3 -c "
import tomllib; c = tomllib.load(open('roundtrip/config.toml', 'rb'))
assert abs(c['train']['lr'] - $best_lr) < 1e-12 * $best_lr, (c['train']['lr'], $best_lr)"
# Resuming a study adds trials to it.
tune --space space.toml --n-trials 1 --study tiny --out out >/dev/null 2>&1
check "a study resumes" test "$(states out/tiny.db tiny)" = "complete=4 pruned=0 fail=0"

# --- several training seeds per trial: the score is the mean of their evaluations -----------------
tune --space space.toml --n-trials 1 --train-seeds 2 --train-seed 3 --study seeds --out out >seeds.out 2>seeds.err
check "--train-seeds exit 0" test $? -eq 0
check "--train-seeds: one run per seed, seeded 4096 apart" /usr/bin/python3 -c "
import tomllib
seeds = [tomllib.load(open(f'out/seeds/{d}/config.toml', 'rb'))['train']['seed'] for d in ('trial_0000', 'trial_0000-seed1')]
assert seeds == [3, 4099], seeds"
for d in trial_0000 trial_0000-seed1; do
  "$EXAC" evaluate --checkpoint "out/seeds/$d/best.pt" --episodes 5 --json >"seeds_$d.json" 2>/dev/null
done
check "--train-seeds: the trial scores the mean of both runs' evaluations" /usr/bin/python3 -c "
import json, optuna
t = optuna.load_study(study_name='seeds', storage='sqlite:///out/seeds.db').trials[0]
runs = [json.load(open(f'seeds_{d}.json'))['mean_reward'] for d in ('trial_0000', 'trial_0000-seed1')]
assert t.user_attrs['seed_scores'] == runs and abs(t.value - sum(runs) / 2) < 1e-9, (t.value, t.user_attrs, runs)"
check "--train-seeds: the best config's header names both runs' scores" /usr/bin/python3 -c "
import json, re
runs = [json.load(open(f'seeds_{d}.json'))['mean_reward'] for d in ('trial_0000', 'trial_0000-seed1')]
head = open('out/seeds/best.toml').read().splitlines()[1]
want = '# mean greedy reward %.2f over 5 unseen episodes of each of 2 training runs (%.2f, %.2f).' % (
    sum(runs) / 2, *runs)
assert head == want, (head, want)"

# --- --objective auc: the score is the runs' mean training return, episodes weighted by length ------
tune --space space.toml --n-trials 1 --train-seeds 2 --objective auc --study auc --out out >auc.out 2>auc.err
check "--objective auc exit 0" test $? -eq 0
cat >auc_check.py <<'PY'
import csv, json, subprocess, sys
import optuna
def auc(d):
    rows = list(csv.DictReader(open(f"out/auc/{d}/metrics.csv")))
    return sum(float(r["reward"]) * float(r["length"]) for r in rows) / sum(float(r["length"]) for r in rows)
runs = [auc(d) for d in ("trial_0000", "trial_0000-seed1")]
greedy = [json.loads(subprocess.run([sys.argv[2], "evaluate", "--checkpoint", f"out/auc/{d}/best.pt", "--episodes", "5",
                                     "--json"], capture_output=True, text=True).stdout)["mean_reward"]
          for d in ("trial_0000", "trial_0000-seed1")]
t = optuna.load_study(study_name="auc", storage="sqlite:///out/auc.db").trials[0]
if sys.argv[1] == "score":
    assert all(abs(a - b) < 1e-9 for a, b in zip(t.user_attrs["seed_scores"], runs)), (t.user_attrs, runs)
    assert abs(t.value - sum(runs) / 2) < 1e-9 and abs(t.user_attrs["greedy"] - sum(greedy) / 2) < 1e-9, (t.value, runs)
    assert t.value != t.user_attrs["greedy"], "the training return and the greedy mean coincide: nothing tested"
else:
    head = open("out/auc/best.toml").read().splitlines()[1]
    want = ("# mean training return %.2f (each training episode weighted by its length) of each of 2 training runs "
            "(%.2f, %.2f); greedy reward %.2f over 5 unseen episodes." % (sum(runs) / 2, *runs, sum(greedy) / 2))
    assert head == want, (head, want)
PY
check "--objective auc: the mean of the runs' length-weighted training returns, the greedy mean beside it" \
  /usr/bin/python3 auc_check.py score "$EXAC"
check "--objective auc: the best config's header names both" /usr/bin/python3 auc_check.py header "$EXAC"
check "--objective auc: the table has both columns" \
  grep -q '^| trial | state | training return | greedy reward | model.hidden |' auc.out
expect_error 2 "study 'auc' scores its trials by --objective auc, not final" -- \
  tune --space space.toml --study auc --out out
expect_error 2 "study 'tiny' scores its trials by --objective final, not auc" -- \
  tune --space space.toml --study tiny --objective auc --out out

# --- a continuous-action task: the Gaussian's log_std_init is a parameter like any other ---------
printf '[model.log_std_init]\ntype = "float"\nlow = -1.0\nhigh = 0.5\n' >space_continuous.toml
/usr/bin/python3 "$SRC/tools/tune.py" --exac "$EXAC" --config "$SRC/models/configs/pendulum-baseline.toml" \
  --space space_continuous.toml --set train.max_env_steps=4096 --set train.eval_every=0 --eval-episodes 3 \
  --n-trials 2 --study pendulum --out out --quiet >pendulum.out 2>pendulum.err
check "continuous search exit 0" test $? -eq 0
check "continuous: 2 complete with rewards of Pendulum's range" bash -c "
test \"\$(grep -c '| complete | -' pendulum.out)\" -eq 2 && grep -q '^log_std_init = ' out/pendulum/best.toml"

# --- two processes on one SQLite study complete distinct trials -----------------------------------
tune --space space.toml --n-trials 2 --study shared --out out --seed 1 >p1.out 2>p1.err &
p1=$!
tune --space space.toml --n-trials 2 --study shared --out out --seed 2 >p2.out 2>p2.err &
p2=$!
wait $p1; r1=$?
wait $p2; r2=$?
check "both processes exit 0" test "$r1$r2" = 00
check "two processes: 4 complete" test "$(states out/shared.db shared)" = "complete=4 pruned=0 fail=0"
check "two processes: distinct trial numbers and run folders" /usr/bin/python3 -c "
import optuna; s = optuna.load_study(study_name='shared', storage='sqlite:///out/shared.db')
assert sorted(t.number for t in s.trials) == [0, 1, 2, 3]
assert len({t.user_attrs['run_dir'] for t in s.trials}) == 4"

# --- a trial far below the median is pruned (and its exac stopped) ---------------------------------
# Trial 1 caps episodes at 10 steps, so it is below trial 0 at every evaluation and can never
# reach the stop reward: only the pruner can stop it before its 200000 episodes (2 M steps).
printf '{"env.max_episode_steps": {"type": "categorical", "choices": [500, 10]}}\n' >space_prune.json
printf '[{"env.max_episode_steps": 500}, {"env.max_episode_steps": 10}]\n' >enqueue.json
tune --space space_prune.json --enqueue enqueue.json --n-trials 2 --study prune --out out \
  --pruner-startup-trials 1 --episodes 200000 --set train.stop_reward=100 >prune.out 2>prune.err
check "prune exit 0" test $? -eq 0
check "one trial pruned" test "$(states out/prune.db prune)" = "complete=1 pruned=1 fail=0"
check "the pruned trial's exac stopped early" /usr/bin/python3 -c "
import json; s = json.load(open('out/prune/trial_0001/summary.json'))
assert s['status'] == 'interrupted' and s['episodes'] < 200000, s"

# --- crashed trials are marked failed and the search goes on -----------------------------------------
printf '{"model.window": {"type": "int", "low": 0, "high": 0}}\n' >space_crash.json
tune --space space_crash.json --n-trials 2 --study crash --out out >crash.out 2>crash.err
check "no completed trial: exit 1" test $? -eq 1
check "both crashed trials failed" test "$(states out/crash.db crash)" = "complete=0 pruned=0 fail=2"
check "a failed trial's reason, one line each" test "$(grep -c '^tune.py: trial [01] failed: exac train exited with 2: exac: model.window must be in' crash.err)" -eq 2

# --- bad input: one line, exit 2 -------------------------------------------------------------------
printf '{"model.hiden": {"type": "int", "low": 1, "high": 2}}\n' >typo.json
expect_error 2 "unknown parameter 'model.hiden'" -- tune --space typo.json --out bad
printf '{"train.lr": {"type": "float", "low": 2, "high": 1}}\n' >inverted.json
expect_error 2 "low' <= 'high'" -- tune --space inverted.json --out bad
printf '[train.lr\n' >broken.toml
expect_error 2 "not valid TOML" -- tune --space broken.toml --out bad
expect_error 2 "cannot open storage" -- tune --storage "nosuchdb://x/y" --out bad
expect_error 2 "cannot open storage" -- tune --storage "sqlite:///$TMP/space.toml/x.db" --out bad
expect_error 2 "exac is not built" -- /usr/bin/python3 "$SRC/tools/tune.py" --exac ./no-exac --out bad
expect_error 2 "--jobs must be" -- tune --jobs 0 --out bad
expect_error 2 "--train-seeds must be >= 1, got 0" -- tune --train-seeds 0 --out bad

finish tune
