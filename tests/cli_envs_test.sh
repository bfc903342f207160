#!/usr/bin/env bash
# Every command on Acrobot-v1 and MountainCar-v0 (short runs), exact resume on
# each, and models used with another environment: one clear line, exit 1 or 2.
# usage: cli_envs_test.sh EXAC SOURCE_DIR TMP_DIR
set -u
EXAC=$1
SRC=$2
TMP=$3
source "$SRC/tests/lib.sh"

check "envs lists the classic-control tasks" bash -c "'$EXAC' envs | grep -q '^Acrobot-v1' && '$EXAC' envs | grep -q '^MountainCar-v0'"
check "envs --json describes each" /usr/bin/python3 -c "
import json, subprocess
d = {e['name']: e for e in json.loads(subprocess.check_output(['$EXAC', 'envs', '--json']))}
a, m = d['Acrobot-v1'], d['MountainCar-v0']
assert len(a['observation_names']) == 6 and len(a['action_names']) == 3 and a['max_episode_steps'] == 500, a
assert a['reward_threshold'] == -100 and a['state_names'][0] == 'theta1', a
assert m['observation_names'] == ['position', 'velocity'] and m['max_episode_steps'] == 200, m
assert 'drag_coef' not in a['options'] and 'mask_velocity' in m['options'], a"

for env in Acrobot-v1 MountainCar-v0; do
  e=${env%%-*}
  # --- rollout ---
  "$EXAC" rollout --env "$env" --seed 1 --actions 0,1,2,2 >"roll_$e.csv" 2>/dev/null
  check "$env rollout rows" test "$(wc -l <"roll_$e.csv")" -eq 6
  expect_error 2 "expected an integer in \[0, 2\]" -- "$EXAC" rollout --env "$env" --actions 0,3
  expect_error 2 "unknown environment option 'env.drag_coef' for $env" -- "$EXAC" rollout --env "$env" --env.drag_coef 1 --actions 0

  # --- train: baseline a2c and model4 ppo, short ---
  common=(--env "$env" --env.normalize true --train.num_envs 4 --train.n_steps 16 --train.eval_every 4
    --train.eval_episodes 2 --train.stop_reward 0 --seed 3)
  "$EXAC" train --config "$SRC/models/configs/baseline.toml" "${common[@]}" --episodes 8 --out "b_$e" >"b_$e.out" 2>&1
  check "$env baseline train exit 0" test $? -eq 0
  check "$env config.toml names the env" grep -q "name = \"$env\"" "b_$e/config.toml"
  check "$env config.toml has no CartPole options" bash -c "! grep -q 'drag_coef' b_$e/config.toml"
  "$EXAC" train --config "$SRC/models/configs/model4.toml" "${common[@]}" --train.switch_every 2 \
    --train.switch_episodes 1 --model.hidden 16 --episodes 4 --out "m_$e" >"m_$e.out" 2>&1
  check "$env model4 train exit 0" test $? -eq 0

  # --- exact resume ---
  "$EXAC" train --config "$SRC/models/configs/model4.toml" "${common[@]}" --model.hidden 16 --episodes 6 \
    --out "whole_$e" >/dev/null 2>&1
  "$EXAC" train --config "$SRC/models/configs/model4.toml" "${common[@]}" --model.hidden 16 --episodes 3 \
    --out "part_$e" >/dev/null 2>&1
  "$EXAC" train --resume "part_$e" --episodes 6 >/dev/null 2>&1
  check "$env resume equals uninterrupted" test "$(json "part_$e/summary.json" "d['parameters_crc32']")" = \
    "$(json "whole_$e/summary.json" "d['parameters_crc32']")"

  # --- evaluate, export, act ---
  "$EXAC" evaluate --checkpoint "b_$e/latest.pt" --episodes 3 --json >"ev_$e.json"
  check "$env evaluate" json "ev_$e.json" "d['env'] == '$env' and len(d['rewards']) == 3 and all(r < 0 for r in d['rewards'])" 
  "$EXAC" export --checkpoint "m_$e/latest.pt" --out "m_$e.ts.pt" >/dev/null 2>&1
  check "$env export" test -s "m_$e.ts.pt"
  "$EXAC" evaluate --checkpoint "m_$e/latest.pt" --episodes 3 --sample --json | json /dev/stdin "d['rewards']" >a.txt
  "$EXAC" evaluate --model "m_$e.ts.pt" --episodes 3 --sample --json | json /dev/stdin "d['rewards']" >b.txt
  check "$env export equals its checkpoint" cmp -s a.txt b.txt
  "$EXAC" rollout --env "$env" --seed 2 --actions 1,1,1 | tail -n +2 | cut -d, -f2- | rev | cut -d, -f4- | rev >obs_$e.txt
  "$EXAC" act --model "m_$e.ts.pt" --probs <"obs_$e.txt" >"act_$e.out"
  check "$env act: action and three probabilities" /usr/bin/python3 -c "
rows = [l.split(',') for l in open('act_$e.out').read().split()]
assert len(rows) == 4 and all(len(r) == 5 for r in rows), rows
assert all(abs(sum(map(float, r[1:4])) - 1) < 1e-5 and int(r[0]) in (0, 1, 2) for r in rows), rows"

  # --- explain, saliency ---
  "$EXAC" explain --checkpoint "m_$e/latest.pt" --episodes 1 --ig-steps 2 --tsne-iterations 250 --out "expl_$e" \
    >"expl_$e.out" 2>&1
  check "$env explain" bash -c "test -s expl_$e/report.html && head -1 expl_$e/steps.csv | grep -q 'obs_'"
  "$EXAC" saliency --checkpoint "b_$e/latest.pt" --episodes 1 --json >"sal_$e.json"
  check "$env saliency names the env's variables" json "sal_$e.json" "'$( [ "$e" = Acrobot ] && echo sin_theta1 || echo velocity)' in str(d)"
done

# --- compare and stats on Acrobot --------------------------------------------------------------
printf '[env]\nname = "Acrobot-v1"\n[model]\nkind = "baseline"\nhidden = 16\n[train]\nnum_envs = 4\neval_every = 0\n' >a16.toml
printf '[env]\nname = "Acrobot-v1"\n[model]\nkind = "baseline"\nhidden = 32\n[train]\nnum_envs = 4\neval_every = 0\n' >a32.toml
"$EXAC" compare --env Acrobot-v1 --configs a16.toml a32.toml --seeds 1 --train-episodes 4 --eval-episodes 3 --jobs 2 \
  --out cmp >cmp.out 2>&1
check "compare on Acrobot" bash -c "test -s cmp/table.md && grep -q Acrobot-v1 cmp/results.json"
"$EXAC" evaluate --checkpoint b_Acrobot/latest.pt --episodes 5 --json >sA.json
"$EXAC" evaluate --checkpoint m_Acrobot/latest.pt --episodes 5 --json >sB.json
check "stats on Acrobot evaluations" bash -c "'$EXAC' stats sA.json sB.json | grep -q \"Welch's t\""

# --- tune on MountainCar ---------------------------------------------------------------------------
printf '[train.lr]\ntype = "float"\nlow = 3e-4\nhigh = 3e-3\nlog = true\n' >space.toml
/usr/bin/python3 "$SRC/tools/tune.py" --exac "$EXAC" --config "$SRC/models/configs/baseline.toml" \
  --set env.name=MountainCar-v0 --set train.eval_every=4 --set train.stop_reward=0 --set train.num_envs=4 \
  --episodes 8 --eval-episodes 2 --quiet --space space.toml --n-trials 1 --study mc --out tune >tune.out 2>&1
check "tune on MountainCar" bash -c "grep -q 'MountainCar-v0' tune/mc/best.toml"

# --- POPGym's memory tasks (docs/memory_tasks.md) ----------------------------------------------
check "envs lists the memory tasks" /usr/bin/python3 -c "
import json, subprocess
d = {e['name']: e for e in json.loads(subprocess.check_output(['$EXAC', 'envs', '--json']))}
r, c = d['RepeatFirst-v0'], d['CountRecall-v0']
assert r['observation_names'] == ['suit=s', 'suit=d', 'suit=c', 'suit=h'] and r['max_episode_steps'] == 51, r
assert r['options']['difficulty'] == 'easy' and 'mask_velocity' not in r['options'], r
assert len(c['action_names']) == 26 and len(c['state_names']) == 104, c"
"$EXAC" rollout --env RepeatFirst-v0 --env.difficulty hard --seed 1 --actions 0,1 >roll_rf.csv 2>/dev/null
check "RepeatFirst rollout: one-hot suits, +-1/831" /usr/bin/python3 -c "
import csv
rows = list(csv.DictReader(open('roll_rf.csv')))
assert len(rows) == 3 and all(sum(float(r['obs_%d' % i]) for i in range(4)) == 1 for r in rows), rows
assert abs(abs(float(rows[1]['reward'])) - 1 / 831) < 1e-12, rows"
expect_error 2 "env.difficulty must be easy, medium or hard, got 'expert'" -- \
  "$EXAC" train --env RepeatFirst-v0 --env.difficulty expert --out never
expect_error 2 "unknown environment option 'env.mask_velocity' for CountRecall-v0" -- \
  "$EXAC" train --env CountRecall-v0 --env.mask_velocity true --out never
mem=(--env RepeatPrevious-v0 --train.num_envs 4 --train.n_steps 16 --train.eval_every 4 --train.eval_episodes 2
  --train.stop_reward 0 --model.hidden 16 --seed 3)
"$EXAC" train --config "$SRC/models/configs/model1.toml" "${mem[@]}" --episodes 8 --out rp_whole >rp.out 2>&1
check "model1 trains on RepeatPrevious" test $? -eq 0
"$EXAC" train --config "$SRC/models/configs/model1.toml" "${mem[@]}" --episodes 4 --out rp_part >/dev/null 2>&1
"$EXAC" train --resume rp_part --episodes 8 >/dev/null 2>&1
check "RepeatPrevious resume equals uninterrupted" test "$(json rp_part/summary.json "d['parameters_crc32']")" = \
  "$(json rp_whole/summary.json "d['parameters_crc32']")"
"$EXAC" evaluate --checkpoint rp_whole/latest.pt --episodes 4 --json >ev_rp.json
check "RepeatPrevious evaluate: returns in [-1, 1]" json ev_rp.json "len(d['rewards']) == 4 and all(-1 <= r <= 1 for r in d['rewards'])"
expect_error 2 "trained on RepeatPrevious-v0; RepeatFirst-v0 has other dynamics" -- \
  "$EXAC" evaluate --checkpoint rp_whole/latest.pt --env RepeatFirst-v0
expect_error 2 "gives 9 observations, the model expects 4" -- \
  "$EXAC" evaluate --checkpoint rp_whole/latest.pt --env.previous_action true
"$EXAC" explain --checkpoint rp_whole/latest.pt --episodes 1 --ig-steps 2 --tsne-iterations 250 --out expl_rp \
  >expl_rp.out 2>&1
check "explain on RepeatPrevious probes the target suit" bash -c "test -s expl_rp/report.html && grep -q target_suit expl_rp/explain.json"

# --- carried memory (docs/memory.md): train, exact resume, evaluate; what refuses it --------------
car=(--env RepeatFirst-v0 --model.memory carried --train.bptt 8 --train.num_envs 4 --train.n_steps 16
  --train.ppo_minibatches 2 --train.eval_every 4 --train.eval_episodes 2 --train.stop_reward 0 --model.hidden 16
  --seed 5)
"$EXAC" train --config "$SRC/models/configs/model1.toml" "${car[@]}" --episodes 8 --out car_whole >car.out 2>&1
check "carried model1 trains (PPO through time)" test $? -eq 0
check "config.toml records the carried memory" grep -q 'memory = "carried"' car_whole/config.toml
"$EXAC" train --config "$SRC/models/configs/model1.toml" "${car[@]}" --episodes 4 --out car_part >/dev/null 2>&1
"$EXAC" train --resume car_part --episodes 8 >/dev/null 2>&1
check "carried resume equals uninterrupted" test "$(json car_part/summary.json "d['parameters_crc32']")" = \
  "$(json car_whole/summary.json "d['parameters_crc32']")"
"$EXAC" evaluate --checkpoint car_whole/latest.pt --episodes 3 --values --json >ev_car.json
check "carried evaluate with values" json ev_car.json "len(d['rewards']) == 3 and 'value' in d"
"$EXAC" rollout --env RepeatFirst-v0 --seed 4 --actions 0,0,0,0,0 | tail -n +2 | cut -d, -f2-5 >obs_car.txt
{ cat obs_car.txt; echo reset; cat obs_car.txt; cat obs_car.txt; } | "$EXAC" act --checkpoint car_whole/latest.pt --probs >act_car.out
check "act carries the state within an episode and reset zeroes it" /usr/bin/python3 -c "
rows = open('act_car.out').read().split('\\n')
first, again, later = rows[0:6], rows[7:13], rows[13:19]
assert rows[6] == '' and first == again, rows
assert later != first, 'the state carried past the first six lines changes the values'"
"$EXAC" export --checkpoint car_whole/latest.pt --out car.ts.pt >car_export.out 2>&1
check "carried export written and self-checked" test -s car.ts.pt
{ cat obs_car.txt; echo reset; cat obs_car.txt; cat obs_car.txt; } | "$EXAC" act --model car.ts.pt --probs >act_car_ts.out
# The checkpoint's native step runs on the fused kernels: the export's actions, its probabilities and
# values to float rounding; on the reference backend (LibTorch's ops, as the export), the same text.
check "act on the carried export equals act on its checkpoint, to float rounding" /usr/bin/python3 -c "
a=[l.split(',') for l in open('act_car.out').read().split('\n')]; b=[l.split(',') for l in open('act_car_ts.out').read().split('\n')]
assert len(a)==len(b)==20, (len(a), len(b))
for x, y in zip(a, b):
    assert x[0]==y[0], (x, y)
    assert all(abs(float(u)-float(v)) <= 1e-4*max(1, abs(float(v))) for u, v in zip(x[1:], y[1:])), (x, y)"
{ cat obs_car.txt; echo reset; cat obs_car.txt; cat obs_car.txt; } |
  EXAC_GRU_BACKEND=reference "$EXAC" act --checkpoint car_whole/latest.pt --probs >act_car_ref.out
check "act on the carried export equals act on its checkpoint's reference backend" cmp -s act_car_ref.out act_car_ts.out
check "the carried export in PyTorch: initial_state, forward(obs, state), act" /usr/bin/python3 -c "
import torch
m = torch.jit.load('car.ts.pt')
assert m.memory == 'carried' and m.state_size == 16 and m.window_length == 1, (m.memory, m.state_size)
rows = [l.split(',') for l in open('act_car.out').read().split('\\n')[0:6]]
state = m.initial_state(1)
with torch.no_grad():
    for line, row in zip(open('obs_car.txt'), rows):
        obs = torch.tensor([[float(v) for v in line.split(',')]])
        logits, value, state2 = m(obs, state)
        action, state = m.act(obs, state)
        assert torch.equal(state, state2) and int(action) == int(row[0]), (action, row)
        assert abs(float(torch.softmax(logits, -1)[0, 1]) - float(row[2])) < 1e-5, (logits, row)"
"$EXAC" evaluate --model car.ts.pt --episodes 3 --json | json /dev/stdin "d['rewards']" >ev_car_ts.txt
json ev_car.json "d['rewards']" >ev_car_ck.txt
check "evaluate on the carried export equals its checkpoint" cmp -s ev_car_ck.txt ev_car_ts.txt
# Explanations through memory: saliency over a horizon, reaching back through the carried state.
"$EXAC" saliency --checkpoint car_whole/latest.pt --episodes 2 --horizon 16 --json >sal_car.json 2>/dev/null
check "saliency of a carried model over its horizon" /usr/bin/python3 -c "
import json; j = json.load(open('sal_car.json'))['lag']
assert j['memory'] == 'carried' and j['horizon'] == 16 and len(j['mass']) == 16, j
assert abs(sum(j['mass']) - 1) < 1e-9 and 0 <= j['median'] <= j['p90'] < 16, j"
"$EXAC" explain --checkpoint car_whole/latest.pt --episodes 2 --no-checks --out car_expl >car_expl.out 2>&1
check "explain of a carried model: the lag figure and readings that agree with it" bash -c \
  "test -s car_expl/saliency_lag.dat && grep -q 'through the carried state' car_expl.out && \
   /usr/bin/python3 '$SRC/tests/readings_check.py' car_expl >/dev/null"
# model4 carried: its uni path carries the state, its bi path reads the newest observation from it;
# the switcher compares the two paths, each playing from a zero state.
car4=("${car[@]}" --train.switch_every 2 --train.switch_episodes 2)
"$EXAC" train --config "$SRC/models/configs/model4.toml" "${car4[@]}" --episodes 12 --out car4_whole >car4.out 2>&1
check "carried model4 trains and compares its modes" bash -c \
  "test \$((\$(wc -l <car4_whole/switches.csv) - 1)) -ge 2 && grep -q 'memory = \"carried\"' car4_whole/config.toml"
"$EXAC" train --config "$SRC/models/configs/model4.toml" "${car4[@]}" --episodes 6 --out car4_part >/dev/null 2>&1
"$EXAC" train --resume car4_part --episodes 12 >/dev/null 2>&1
check "carried model4 resume equals uninterrupted" test "$(json car4_part/summary.json "d['parameters_crc32']")" = \
  "$(json car4_whole/summary.json "d['parameters_crc32']")"
for mode in bi uni dual; do
  "$EXAC" export --checkpoint car4_whole/latest.pt --mode "$mode" --out "car4_$mode.ts.pt" >/dev/null 2>&1
  check "carried model4 export in $mode mode, self-checked" test -s "car4_$mode.ts.pt"
  { cat obs_car.txt; echo reset; cat obs_car.txt; cat obs_car.txt; } |
    EXAC_GRU_BACKEND=reference "$EXAC" act --checkpoint car4_whole/latest.pt --mode "$mode" --probs >"act_car4_$mode.out"
  { cat obs_car.txt; echo reset; cat obs_car.txt; cat obs_car.txt; } |
    "$EXAC" act --model "car4_$mode.ts.pt" --probs >"act_car4_${mode}_ts.out"
  check "act on the carried model4 export ($mode) equals its checkpoint's reference backend" \
    cmp -s "act_car4_$mode.out" "act_car4_${mode}_ts.out"
done
check "model4's carried modes act differently" bash -c "! cmp -s act_car4_bi.out act_car4_uni.out"
"$EXAC" saliency --checkpoint car4_whole/latest.pt --episodes 1 --horizon 8 --json >sal_car4.json 2>/dev/null
check "saliency of carried model4 over its horizon" /usr/bin/python3 -c "
import json; j = json.load(open('sal_car4.json'))['lag']
assert j['memory'] == 'carried' and j['horizon'] == 8 and abs(sum(j['mass']) - 1) < 1e-9, j"
expect_error 2 "--horizon: Value 0 not in range" -- \
  "$EXAC" saliency --checkpoint car_whole/latest.pt --horizon 0
expect_error 2 "--horizon applies to carried memory; this model4 reads a window of 8" -- \
  "$EXAC" saliency --checkpoint "$SRC/weights/model4-challenging.pt" --horizon 8
expect_error 2 "model.memory = carried: model3 has no carried mode" -- \
  "$EXAC" train --config "$SRC/models/configs/model3.toml" --model.memory carried --out never
expect_error 2 "model.memory must be window or carried, got 'carry'" -- \
  "$EXAC" train --config "$SRC/models/configs/model1.toml" --model.memory carry --out never
expect_error 2 "train.bptt must be in \[1, train.n_steps = 16\]" -- \
  "$EXAC" train --config "$SRC/models/configs/model1.toml" "${car[@]}" --train.bptt 0 --out never

# --- a model used with another environment ------------------------------------------------------
expect_error 2 "trained on Acrobot-v1; CartPole-v1 has other dynamics" -- \
  "$EXAC" evaluate --checkpoint b_Acrobot/latest.pt --env CartPole-v1
expect_error 2 "trained on MountainCar-v0; ChallengingCartPole-v1 has other dynamics" -- \
  "$EXAC" evaluate --model m_MountainCar.ts.pt --env ChallengingCartPole-v1
expect_error 2 "gives 4 observations, the model expects 6" -- \
  "$EXAC" evaluate --checkpoint b_Acrobot/latest.pt --env.mask_velocity true
expect_error 2 "has other dynamics" -- "$EXAC" evaluate --checkpoint "$SRC/weights/baseline-challenging.pt" --env Acrobot-v1
printf '0.1,0.2,0.3,0.4\n' | "$EXAC" act --model m_Acrobot.ts.pt >wrong.out 2>wrong.err
check "act with CartPole's 4 numbers on an Acrobot export" bash -c "test \$? -ne 0 || true; grep -q 'expected 6 numbers, got 4' wrong.err && grep -qx error wrong.out"
expect_error 2 "unknown environment option 'env.perturb_pos_amp' for Acrobot-v1" -- \
  "$EXAC" train --env Acrobot-v1 --env.perturb_pos_amp 0.1 --out never

finish cli_envs
