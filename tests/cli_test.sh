#!/usr/bin/env bash
# CLI tests: run the real exac binary as a user would.
# usage: cli_test.sh EXAC SOURCE_DIR TMP_DIR
set -u
EXAC=$1
SRC=$2
TMP=$3
source "$SRC/tests/lib.sh"

# --- version and help ---------------------------------------------------------
check "--version" bash -c "'$EXAC' --version | grep -q '^exac [0-9]'"
check "--version names the GRU backends and the model kernels" bash -c \
  "'$EXAC' --version | grep -Eq '\(GRU backends: reference(, fused; model kernels: (native|portable); inference GRU: (avx512|avx2|sse2)|; model kernels: (native|portable))\)\$'"
for sub in train evaluate rollout envs; do
  check "$sub --help" bash -c "'$EXAC' $sub --help | grep -q -- '--'"
done
check "train --help lists config keys with defaults" bash -c \
  "'$EXAC' train --help | grep -- '--train.lr' | grep -q '0.001'"
check "train --help lists env options" bash -c "'$EXAC' train --help | grep -q -- '--env.noise_std'"
check "evaluate --help shows defaults" bash -c "'$EXAC' evaluate --help | grep -- '--episodes' | grep -q 100"

# --- envs -------------------------------------------------------------------------
check "envs lists both" bash -c "'$EXAC' envs | grep -q '^CartPole-v1' && '$EXAC' envs | grep -q '^ChallengingCartPole-v1'"
check "envs --json" bash -c "'$EXAC' envs --json | /usr/bin/python3 -c 'import json,sys; d=json.load(sys.stdin); assert d[1][\"options\"][\"noise_std\"]==\"0.01\"'"

# --- rollout ------------------------------------------------------------------------
"$EXAC" rollout --env CartPole-v1 --init 0,0,0,0 --actions 1,1 >roll.csv 2>roll.err
check "rollout header" bash -c "head -1 roll.csv | grep -qx 'step,obs_0,obs_1,obs_2,obs_3,reward,terminated,truncated'"
check "rollout rows" test "$(wc -l <roll.csv)" -eq 4
# Hand-computed first step from rest with F = +10: x_dot = 0.195121951, theta_dot = -0.292682927,
# printed as float32 observations with 9 significant digits.
check "rollout physics" bash -c "sed -n 3p roll.csv | grep -qx '1,0,0.195121944,0,-0.292682916,1,0,0'"
yes 1 | head -400 >actions.txt
"$EXAC" rollout --env CartPole-v1 --seed 3 --actions actions.txt >roll2.csv 2>roll2.err
check "rollout stops at episode end" bash -c "tail -1 roll2.csv | grep -q ',1,1,0$' && [ \$(wc -l <roll2.csv) -lt 100 ]"
check "rollout reports unplayed actions" grep -q "not played" roll2.err
"$EXAC" rollout --env CartPole-v1 --seed 3 --actions "$(paste -sd, actions.txt)" >roll3.csv 2>/dev/null
check "rollout file and list agree" cmp -s roll2.csv roll3.csv
check "rollout seeds differ" bash -c "'$EXAC' rollout --env ChallengingCartPole-v1 --seed 1 --actions 0 | sed -n 2p >a; '$EXAC' rollout --env ChallengingCartPole-v1 --seed 2 --actions 0 | sed -n 2p >b; ! cmp -s a b"
check "rollout masked velocity" bash -c "'$EXAC' rollout --env CartPole-v1 --env.mask_velocity true --seed 0 --actions 1 | head -1 | grep -qx 'step,obs_0,obs_1,reward,terminated,truncated'"
expect_error 2 "action 2 is '2'" -- "$EXAC" rollout --env CartPole-v1 --seed 0 --actions 1,2
check "rollout takes actions past 9 (CountRecall: 26)" bash -c "'$EXAC' rollout --env CountRecall-v0 --seed 0 --actions 10,25 | wc -l | grep -qx 4"
expect_error 2 "action 2 is '26'" -- "$EXAC" rollout --env CountRecall-v0 --seed 0 --actions 25,26
expect_error 2 "action 1 is '-1'" -- "$EXAC" rollout --env CountRecall-v0 --seed 0 --actions -1
expect_error 2 "unknown environment 'Pong'" -- "$EXAC" rollout --env Pong --seed 0 --actions 1
expect_error 2 "expected 4 values" -- "$EXAC" rollout --env CartPole-v1 --init 0,0 --actions 1
expect_error 2 "noise_std must be" -- "$EXAC" rollout --env CartPole-v1 --env.noise_std -0.5 --seed 0 --actions 1
: >empty.txt
expect_error 2 "no actions" -- "$EXAC" rollout --env CartPole-v1 --seed 0 --actions empty.txt

# --- train ------------------------------------------------------------------------------
CFG="$SRC/models/configs/baseline.toml"
"$EXAC" train --config "$CFG" --episodes 30 --train.eval_every 10 --train.num_envs 4 --out run1 >train.out 2>train.err
check "train exit 0" test $? -eq 0
for f in config.toml metrics.csv updates.csv evals.csv latest.pt best.pt summary.json; do
  check "train wrote $f" test -s "run1/$f"
done
check "train printed paths" bash -c "grep -q 'checkpoint: run1/latest.pt' train.out && grep -q 'summary:' train.out"
check "metrics header" bash -c "head -1 run1/metrics.csv | grep -qx 'episode,env_steps,reward,length,wall_s'"
check "metrics rows = episodes" test "$(($(wc -l <run1/metrics.csv) - 1))" -eq "$(json run1/summary.json "d['episodes']")"
check "updates header" bash -c "head -1 run1/updates.csv | grep -qx 'update,env_steps,policy_loss,value_loss,entropy,grad_norm,explained_variance,approx_kl,clipfrac'"
check "no temporary files left" bash -c "! ls run1 | grep -q tmp"
check "resolved config is reusable" bash -c "'$EXAC' train --config run1/config.toml --train.episodes 5 --out run1b >/dev/null 2>&1"
"$EXAC" train --config "$CFG" --episodes 30 --train.eval_every 10 --train.eval_episodes 2 --train.num_envs 4 \
  --train.stop_reward 0 --report report.jsonl --out run_report >/dev/null 2>&1
check "--report writes one JSON line per evaluation" /usr/bin/python3 -c "
import json; rows=[json.loads(l) for l in open('report.jsonl')]
assert len(rows) == len(open('run_report/evals.csv').read().splitlines()) - 1 >= 3, len(rows)
assert all(set(r) == {'episode','env_steps','mean_reward','std_reward'} for r in rows)
assert [r['episode'] for r in rows] == sorted(r['episode'] for r in rows)"
expect_error 1 "cannot write report file" -- "$EXAC" train --episodes 5 --report /nonexistent/dir/r.jsonl --out run_report2
check "a bad --report leaves no run directory" test ! -e run_report2
check "plain progress lines when not a terminal" grep -Eq "episode [0-9]+/30 \| sampled reward \(mean of last [0-9]+\)" train.out
# Eight envs end their first episodes together: the line never shows a mean of no episode, nor 17/5.
"$EXAC" train --config "$CFG" --env CartPole-v1 --episodes 5 --train.num_envs 8 --train.eval_every 0 --out run_count \
  >count.out 2>&1
check "progress: no reward before an episode ends, no count past the target ($(grep episode count.out | head -3))" \
  bash -c "grep -q 'episode' count.out && ! grep -Eq 'episode 0/5|episode ([6-9]|[1-9][0-9]+)/5' count.out"
"$EXAC" train --config "$CFG" --env CartPole-v1 --train.max_env_steps 2000 --train.num_envs 8 --train.eval_every 0 \
  --out run_steps_budget >steps.out 2>&1
check "progress with an env-step budget counts env steps ($(sed -n 2p steps.out))" \
  bash -c "grep -q 'or 2000 env steps' steps.out && grep -Eq '^env steps [0-9]+/2000 \| episode [0-9]+ \|' steps.out"

# --- model4: switching files ----------------------------------------------------------------
"$EXAC" train --config "$SRC/models/configs/model4.toml" --episodes 30 --train.num_envs 4 --train.n_steps 32 \
  --train.switch_every 10 --train.switch_episodes 2 --train.eval_every 15 --train.eval_episodes 2 --out run4 >run4.out 2>&1
check "model4 train exit 0" test $? -eq 0
check "switches.csv header" bash -c "head -1 run4/switches.csv | grep -qx 'episode,current,other,current_mean,other_mean,switched'"
check "switches.csv rows" test "$(($(wc -l <run4/switches.csv) - 1))" -eq "$(json run4/summary.json "d['mode_comparisons']")"
check "metrics mode column" bash -c "head -1 run4/metrics.csv | grep -q ',mode$' && sed -n 2p run4/metrics.csv | grep -Eq ',(bi|uni)$'"
check "summary switching frequency" test -n "$(json run4/summary.json "d['switches_per_100_episodes']")"
check "model4 evaluate" bash -c "'$EXAC' evaluate --checkpoint run4/latest.pt --episodes 2 | grep -q 'over 2 episodes'"
expect_error 2 "cuda" -- "$EXAC" train --device cuda --episodes 1 --out bad11
expect_error 2 "model.window must be" -- "$EXAC" train --model.kind model1 --model.window 0 --out bad12

# --- evaluate -----------------------------------------------------------------------------
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 5 --json >eval.json
check "evaluate --json keys" /usr/bin/python3 -c "
import json; d=json.load(open('eval.json'))
assert set(['env','episodes','mean_reward','std_reward','min_reward','max_reward','rewards']) <= set(d)
assert d['episodes']==5 and len(d['rewards'])==5 and d['env']=='ChallengingCartPole-v1'"
check "evaluate is deterministic" bash -c "'$EXAC' evaluate --checkpoint run1/latest.pt --episodes 5 --json | cmp -s - eval.json"
check "evaluate on another env" bash -c "'$EXAC' evaluate --checkpoint run1/latest.pt --episodes 3 --env CartPole-v1 | grep -q '^CartPole-v1 over 3 episodes'"
expect_error 2 "gives 2 observations" -- "$EXAC" evaluate --checkpoint run1/latest.pt --env.mask_velocity true
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 5 --values --json >eval_values.json
check "evaluate --values fits the critic over every step" /usr/bin/python3 -c "
import json; d=json.load(open('eval_values.json')); v=d['value']; e=json.load(open('eval.json'))
assert d['rewards']==e['rewards'], 'values changed the episodes'
assert v['steps']==sum(d['rewards']) and v['gamma']==0.99 and v['value_scale']==1, v
assert set(['mean_value','mean_return','explained_variance','correlation','mean_abs_error']) <= set(v)
m=v['monte_carlo']
assert m['tolerance']==0.01 and m['horizon']==459, m
# every step of a terminated episode, the first 42 of one truncated at 500 (reward 1 per step)
assert m['steps']==sum(int(r) if r<500 else 42 for r in d['rewards']), (m, d['rewards'])
assert m['terminated_episodes']==sum(r<500 for r in d['rewards'])
assert set(['r_squared','rmse','constant_rmse','mean_abs_error','constant_mean_abs_error']) <= set(m)"
check "evaluate --values says it in text" bash -c "'$EXAC' evaluate --checkpoint run1/latest.pt --episodes 3 --values | grep -q '^critic over [0-9]* steps: '"
check "evaluate --values gives the Monte-Carlo fit in text" bash -c "'$EXAC' evaluate --checkpoint run1/latest.pt --episodes 3 --values | grep -q '^critic on Monte-Carlo returns'"
"$EXAC" evaluate --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 2 --values --env.max_episode_steps 100 --json >eval_mc_none.json
check "evaluate --values: no Monte-Carlo step counts when every episode is truncated early" /usr/bin/python3 -c "
import json; m=json.load(open('eval_mc_none.json'))['value']['monte_carlo']
assert m['steps']==0 and m['episodes']==0 and m['r_squared'] is None, m"
check "evaluate --values says so in text" bash -c "'$EXAC' evaluate --checkpoint '$SRC/weights/model4-challenging.pt' --episodes 2 --values --env.max_episode_steps 100 | grep -q 'no step counts (no episode terminated, and none was truncated 459 or more steps in'"

# --- shipped weights load and still solve the task ------------------------------------------------
for w in model4-challenging baseline-challenging; do
  "$EXAC" evaluate --checkpoint "$SRC/weights/$w.pt" --episodes 20 --json >"$w.json"
  check "weights/$w.pt solves ChallengingCartPole-v1" /usr/bin/python3 -c "
import json; d=json.load(open('$w.json')); assert d['env']=='ChallengingCartPole-v1' and d['mean_reward']>=475, d['mean_reward']"
done
# The shipped Gaussian policy (docs/continuous.md): its 1000-episode mean is -170.49 (weights/README.md).
"$EXAC" evaluate --checkpoint "$SRC/weights/pendulum-model1.pt" --episodes 50 --json >pendulum.json
check "weights/pendulum-model1.pt swings Pendulum-v1 up" /usr/bin/python3 -c "
import json; d=json.load(open('pendulum.json')); assert d['env']=='Pendulum-v1' and d['mean_reward']>=-250, d['mean_reward']"

# --- export, act, evaluate --model ---------------------------------------------------------------
check "export --help" bash -c "'$EXAC' export --help | grep -q -- '--mode'"
"$EXAC" export --checkpoint run1/latest.pt --out run1.ts.pt >export.out 2>&1
check "export writes a module" bash -c "test -s run1.ts.pt && grep -q 'matches the native model' export.out"
for a in "" "--sample --env.noise_std 0.2"; do
  "$EXAC" evaluate --checkpoint run1/latest.pt --episodes 8 $a --json | json /dev/stdin "d['rewards']" >ev_ck.txt
  "$EXAC" evaluate --model run1.ts.pt --episodes 8 $a --json | json /dev/stdin "d['rewards']" >ev_ts.txt
  check "evaluate --model equals the checkpoint ($a)" cmp -s ev_ck.txt ev_ts.txt
done
for w in model4-challenging baseline-challenging; do
  "$EXAC" evaluate --checkpoint "$SRC/weights/$w.pt" --episodes 5 --sample --json | json /dev/stdin "d['rewards']" >w_ck.txt
  "$EXAC" evaluate --model "$SRC/weights/$w.torchscript.pt" --episodes 5 --sample --json | json /dev/stdin "d['rewards']" >w_ts.txt
  check "weights/$w.torchscript.pt equals its checkpoint" cmp -s w_ck.txt w_ts.txt
done
# A continuous action follows the mean's float rounding (the export's standard ops against the
# fused kernels, docs/gru_kernels.md), so the rewards agree closely, not bit for bit.
"$EXAC" evaluate --checkpoint "$SRC/weights/pendulum-model1.pt" --episodes 5 --sample --json >p_ck.json
"$EXAC" evaluate --model "$SRC/weights/pendulum-model1.torchscript.pt" --episodes 5 --sample --json >p_ts.json
check "weights/pendulum-model1.torchscript.pt follows its checkpoint" /usr/bin/python3 -c "
import json, math; a, b = (json.load(open(f))['rewards'] for f in ('p_ck.json', 'p_ts.json'))
assert len(a) == len(b) == 5 and all(math.isclose(x, y, rel_tol=1e-5) for x, y in zip(a, b)), (a, b)"
printf '0.01,0.02,0.03,0.04\n[0.01, 0.1, -0.02, 0.3]\n\n0.0 0.0 0.05 0.0\n' >obs.txt
"$EXAC" act --model "$SRC/weights/model4-challenging.torchscript.pt" <obs.txt >act.out 2>act.err
rc=$?
check "act: one output line per input line, exit 0" bash -c "test $rc -eq 0 && test \$(wc -l <act.out) -eq 4 && test \$(grep -cx '[01]' act.out) -eq 3 && sed -n 3p act.out | grep -qx '' && test ! -s act.err"
"$EXAC" act --model "$SRC/weights/model4-challenging.torchscript.pt" --probs <obs.txt >probs.out
check "act --probs: action,p0,p1,value" /usr/bin/python3 -c "
rows=[l.split(',') for l in open('probs.out').read().split()]
assert len(rows)==3 and all(len(r)==4 for r in rows), rows
assert all(abs(float(r[1])+float(r[2])-1)<1e-5 and int(r[0])==(float(r[2])>float(r[1])) for r in rows), rows"
printf '0.01,0.02,0.03,0.04\n1,2,3\nabc,1,2,3\n0,0,0,0\n' | "$EXAC" act --model run1.ts.pt >act2.out 2>act2.err
rc=$?
check "act: bad lines are named and marked, the stream goes on aligned" bash -c "test $rc -eq 1 && test \$(wc -l <act2.out) -eq 4 && test \"\$(sed -n 2,3p act2.out | paste -sd,)\" = error,error && grep -q 'line 2: expected 4 numbers, got 3' act2.err && grep -q \"line 3: 'abc' is not a number\" act2.err"
printf '1,2,3\n' | "$EXAC" act --model run1.ts.pt --json >act3.out 2>/dev/null
check "act --json: a bad line is an error object" /usr/bin/python3 -c "import json; d=json.loads(open('act3.out').read()); assert d['line']==1 and 'expected 4 numbers' in d['error'], d"
# Invalid UTF-8 and random bytes: every line gets its answer (an error object) and the stream goes on.
printf '0.1,\xff,0.3,0.4\n0.01,0.02,0.03,0.04\n' | "$EXAC" act --model run1.ts.pt --json >act4.out 2>act4.err
check "act --json: a line of invalid UTF-8 is an error object and the next line is answered ($(head -c 200 act4.err))" \
  /usr/bin/python3 -c "
import json; d=[json.loads(l) for l in open('act4.out')]
assert len(d)==2 and d[0]['line']==1 and '\\\\xFF' in d[0]['error'] and d[1]['action'] in (0,1), d"
/usr/bin/python3 -c "import random,sys; sys.stdout.buffer.write(random.Random(7).randbytes(3000))" >random.bin  # fixed bytes
"$EXAC" act --checkpoint run1/latest.pt --json --probs <random.bin >act5.out 2>/dev/null
check "act --json on 3000 random bytes: one JSON object per input line" /usr/bin/python3 -c "
import json; d=[json.loads(l) for l in open('act5.out') if l.strip()]
raw=open('random.bin','rb').read(); n=raw.count(b'\\n')+(0 if raw.endswith(b'\\n') else 1)
blank=sum(1 for l in raw.split(b'\\n')[:n] if not l.strip(b' \\t\\r'))
assert len(d)==n-blank, (len(d), n, blank)"
printf '0.1\0000.2,0.3,0.4,0.5\n' | "$EXAC" act --model run1.ts.pt >act6.out 2>act6.err
check "act: a line with a NUL byte is refused, not cut at the NUL ($(cat act6.err))" \
  bash -c "test \"\$(cat act6.out)\" = error && grep -q 'NUL byte at column 4' act6.err"
expect_error 1 "is an exac checkpoint" -- "$EXAC" act --model run1/latest.pt
# The critic's value in reward units by default, as evaluate --values reports it; --trained-scale keeps the critic's own.
"$EXAC" act --checkpoint "$SRC/weights/model4-challenging.pt" --json --probs <obs.txt >units.out
"$EXAC" act --checkpoint "$SRC/weights/model4-challenging.pt" --json --probs --trained-scale <obs.txt >units_raw.out
"$EXAC" act --model "$SRC/weights/model4-challenging.torchscript.pt" --json --probs <obs.txt >units_ts.out 2>units_ts.err
"$EXAC" evaluate --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 2 --values --json >units_ev.json
check "act: values in reward units (value_scale of evaluate --values), --trained-scale, the export alike" /usr/bin/python3 -c "
import json
rows=lambda f: [json.loads(l) for l in open(f) if l.strip()]
a, raw, ts = rows('units.out'), rows('units_raw.out'), rows('units_ts.out')
scale=json.load(open('units_ev.json'))['value']['value_scale']; assert scale > 1, scale
assert len(a)==len(raw)==len(ts)==3
for x, y, z in zip(a, raw, ts):
    assert abs(x['value'] - y['value']*scale) <= 1e-4*abs(x['value']), (x, y, scale)
    assert abs(z['value'] - x['value']) <= 1e-3*abs(x['value']), (z, x)"
check "the shipped export records its value_scale (no note on stderr)" test ! -s units_ts.err
# Output that cannot be written is an error (it was exit 0 and an empty file).
for args in "rollout --env CartPole-v1 --actions 1,1" "evaluate --checkpoint run1/latest.pt --episodes 2 --json"; do
  # shellcheck disable=SC2086
  "$EXAC" $args >/dev/full 2>full.err
  rc=$?
  check "exac $args >/dev/full: exit 1, one line ($(cat full.err))" bash -c \
    "test $rc -eq 1 && test \$(wc -l <full.err) -eq 1 && grep -qx 'exac: cannot write standard output: No space left on device' full.err"
done
# The native path (exac's model, fused GRU kernels) against the portable export.
"$EXAC" act --checkpoint "$SRC/weights/model4-challenging.pt" --probs <obs.txt >native.out 2>native.err
rc=$?
check "act --checkpoint: the export's actions, probabilities and values to float rounding" /usr/bin/python3 -c "
import sys
a=[l.split(',') for l in open('native.out').read().split()]; b=[l.split(',') for l in open('probs.out').read().split()]
assert $rc==0 and len(a)==len(b)==3, (a, b)
for x, y in zip(a, b):
    assert x[0]==y[0], (x, y)
    assert all(abs(float(u)-float(v)) <= 1e-4*max(1, abs(float(v))) for u, v in zip(x[1:], y[1:])), (x, y)"
for backend in reference fused torch onednn; do  # the last two: the former names, still accepted
  EXAC_GRU_BACKEND=$backend "$EXAC" act --checkpoint "$SRC/weights/model4-challenging.pt" --mode uni <obs.txt >"act_$backend.out"
done
check "act --checkpoint --mode uni: the same actions with either GRU backend, by either name" bash -c \
  "cmp -s act_reference.out act_fused.out && cmp -s act_reference.out act_torch.out && cmp -s act_fused.out act_onednn.out"
# A checkpoint written before the backends were renamed (model.gru_backend = "onednn", exac 0.1.0) loads,
# reads as fused, and evaluates to the rewards it gave then.
"$EXAC" evaluate --checkpoint "$SRC/tests/fixtures/model1-onednn-0.1.0.pt" --episodes 20 --json >old_ck.json
check "an exac 0.1.0 checkpoint (gru_backend onednn) evaluates to its recorded rewards" /usr/bin/python3 -c "
import json; a=json.load(open('old_ck.json')); b=json.load(open('$SRC/tests/fixtures/model1-onednn-0.1.0.eval.json'))
assert a['rewards']==b['rewards'] and a['env']==b['env'], (a['rewards'], b['rewards'])"
expect_error 2 "needs --model FILE" -- "$EXAC" act
expect_error 2 "excludes" -- "$EXAC" act --model run1.ts.pt --checkpoint run1/latest.pt
expect_error 2 "--mode must be bi, uni or dual for model4, got 'tri'" -- "$EXAC" act --checkpoint "$SRC/weights/model4-challenging.pt" --mode tri
expect_error 2 "EXAC_GRU_BACKEND must be fused or reference (or their former names onednn and torch), got 'fast'" -- env EXAC_GRU_BACKEND=fast "$EXAC" envs
expect_error 2 "model.gru_backend must be fused or reference" -- "$EXAC" train --out gb --model.kind model1 --model.gru_backend cudnn
expect_error 1 "not a valid TorchScript export" -- "$EXAC" evaluate --model "$CFG"
expect_error 2 "is an exac checkpoint" -- "$EXAC" export --checkpoint run1/latest.pt --out run1/latest.pt
expect_error 2 "only model4 has modes" -- "$EXAC" export --checkpoint run1/latest.pt --out x.pt --mode bi
expect_error 2 "excludes" -- "$EXAC" evaluate --model run1.ts.pt --checkpoint run1/latest.pt

# --- explain, saliency ----------------------------------------------------------------------------
"$EXAC" explain --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 1 --ig-steps 4 --tsne-iterations 250 \
  --out expl >expl.out 2>expl.err
check "explain exit 0, report and readings" bash -c "test \$? -eq 0 && test -s expl/report.html && grep -q \"of the policy's saliency\" expl.out && grep -q '^report: expl/report.html' expl.out"
for f in steps.csv saliency.json saliency.csv saliency.md pca.json pca.csv pca.md hidden_pca.json hidden_pca.md \
  clusters.json clusters.csv clusters.md saliency_bars.png saliency_heatmap.png attention.png hidden_dynamics.png \
  hidden_pca.png pca_clusters.png tsne_clusters.png probes.json probes.md checks_randomisation.json \
  checks_deletion.csv checks_agreement.md checks.png checks_deletion.dat; do
  check "explain wrote $f" test -s "expl/$f"
done
check "explain: the checks section, state columns, checks in explain.json" bash -c "grep -q 'Can these explanations be trusted?' expl/report.html && head -1 expl/steps.csv | grep -q ',state_pole_angular_velocity,' && grep -q '\"checks\"' expl/explain.json && grep -q 'Model randomisation:' expl.out"
check "explain: values in reward units, as evaluate --values gives them" /usr/bin/python3 -c "
import csv, json; d=json.load(open('expl/explain.json')); assert d['value_scale'] > 1, d['value_scale']
v=[float(r['value']) for r in csv.DictReader(open('expl/steps.csv'))]; assert 50 < sum(v)/len(v) < 150, sum(v)/len(v)"
# The readings the user guide quotes are what its command (the README's) prints today.
(cd "$SRC" && "$EXAC" explain --checkpoint weights/model4-challenging.pt --out "$TMP/why") >why.out 2>why.err
check "the documented example readings are what exac explain prints ($(tail -1 why.err))" /usr/bin/python3 -c "
import glob, re
text=''.join(open(f).read() for f in ['$SRC/README.md'] + sorted(glob.glob('$SRC/docs/*.md')))
block=re.search(r'<!-- readings of: exac explain --checkpoint weights/model4-challenging.pt -->(.*?)<!-- end of readings -->', text, re.S)
quoted=[l.strip().lstrip('>').strip() for l in block.group(1).splitlines()]
quoted=[q for q in quoted if q]
out=open('why.out').read()
missing=[q for q in quoted if q not in out]
assert len(quoted)==2 and not missing, missing"
check "every reading of the README's explain run agrees with the numbers it cites" \
  /usr/bin/python3 "$SRC/tests/readings_check.py" "$TMP/why"
check "explain: plot keys below the bars, not on them" bash -c \
  "grep -q '^set key below' '$TMP/why/saliency_bars.gp' && test \"\$(grep -m1 -n '^set key' '$TMP/why/attention.gp' | cut -d: -f2)\" = 'set key below'"
"$EXAC" explain --checkpoint "$SRC/weights/baseline-challenging.pt" --episodes 1 --no-checks --out expl_nochecks >/dev/null 2>&1
check "readings of a baseline without checks agree with their tables" /usr/bin/python3 "$SRC/tests/readings_check.py" expl_nochecks
check "explain --no-checks" bash -c "test -s expl_nochecks/report.html && test ! -e expl_nochecks/checks_deletion.md && ! grep -q 'Can these explanations' expl_nochecks/report.html"
expect_error 2 "--check-samples must be in" -- "$EXAC" explain --checkpoint run1/latest.pt --check-samples 0 --out expl_bad
"$EXAC" train --config "$CFG" --episodes 10 --train.num_envs 4 --out run_expl >/dev/null 2>&1
PATH=/nonexistent "$EXAC" explain --checkpoint run_expl/latest.pt --episodes 1 --out expl_nognuplot >ng.out 2>ng.err
rc=$?
check "explain without gnuplot: data, scripts, a hint, exit 0" bash -c "test $rc -eq 0 && test -s expl_nognuplot/saliency_bars.gp && test -s expl_nognuplot/saliency_bars.dat && test ! -e expl_nognuplot/saliency_bars.png && test \$(grep -c 'gnuplot is not installed' ng.err) -eq 1 && test \$(grep -vc '^explain: \[' ng.err) -eq 1 && grep -q 'Not rendered' expl_nognuplot/report.html"
check "explain draws the run's learning curve" test -s expl_nognuplot/learning_curve.gp
check "explain: stage lines on stderr, readings and the report's path on stdout" \
  bash -c "grep -q '^explain: \[ *[0-9.]* s\] recording' expl.err && ! grep -q '^explain: \[' expl.out"
"$EXAC" explain --checkpoint run_expl/latest.pt --episodes 1 --clusters 5000 --out expl_bad >clus.out 2>clus.err
rc=$?
check "explain --clusters 5000 on few steps names --clusters ($(tail -1 clus.err))" bash -c \
  "test $rc -eq 2 && tail -1 clus.err | grep -Eq -- '--clusters 5000 needs at least 5000 recorded steps, [0-9]+ were recorded; lower --clusters' && test ! -e expl_bad"
# Slow stages show progress on stderr (EXAC_PROGRESS_SECONDS=0: every update, as a log would get them every 5 s).
EXAC_PROGRESS_SECONDS=0 "$EXAC" saliency --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 1 --ig-steps 2 \
  --method ig --checks --check-samples 16 >/dev/null 2>salp.err
check "saliency: progress of recording, saliency and checks on stderr ($(head -c 300 salp.err))" bash -c \
  "grep -q '^recording episodes: 100% (1/1 finished)' salp.err && grep -Eq '^saliency: [0-9]+/[0-9]+ \(100%\)' salp.err && grep -Eq '^sanity checks: ([0-9]+)/\\1 \\(100%\\)' salp.err && grep -q '^sanity checks: 1/3 ' salp.err"
expect_error 2 "EXAC_PROGRESS_SECONDS must be a number" -- env EXAC_PROGRESS_SECONDS=soon "$EXAC" evaluate --checkpoint run1/latest.pt
"$EXAC" saliency --checkpoint "$SRC/weights/baseline-challenging.pt" --episodes 2 --json >sal.json
check "saliency --json" /usr/bin/python3 -c "
import json; d=json.load(open('sal.json'))
assert d['variables']==['cart_position','cart_velocity','pole_angle','pole_angular_velocity'], d
assert abs(sum(d['importance'])-1)<1e-9 and d['method']=='grad' and d['target']=='policy', d"
"$EXAC" saliency --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 1 --ig-steps 4 --method ig --checks --check-samples 64 --json >salc.json
check "saliency --checks --json" /usr/bin/python3 -c "
import json; c=json.load(open('salc.json'))['checks']
assert c['samples']==64, c['samples']
st=c['randomisation']['stages']; assert len(st)==7 and st[0]['randomised']=='actor.out, critic.out', st[0]
assert st[-1]['integrated_gradients']['policy']['steps']>0 and st[-1]['gradient']['policy']['rho'] is None, st[-1]
d=c['deletion']['curves']; assert sorted(d)==['integrated_gradients','random'] and len(d['random']['flips'])==32, d.keys()
assert all(0<=v<=1 for v in d['integrated_gradients']['flips'])"
check "saliency --checks table" bash -c "'$EXAC' saliency --checkpoint '$SRC/weights/baseline-challenging.pt' --episodes 1 --checks | grep -q '^  deletion by gradient: .*area'"
check "saliency table" bash -c "'$EXAC' saliency --checkpoint '$SRC/weights/baseline-challenging.pt' --episodes 1 --method ig --target value | grep -q '^  pole_angle .*%'"
expect_error 2 "--method" -- "$EXAC" saliency --checkpoint run1/latest.pt --method shap
expect_error 2 "--target" -- "$EXAC" saliency --checkpoint run1/latest.pt --target q
expect_error 2 "episodes must be in" -- "$EXAC" saliency --checkpoint run1/latest.pt --episodes 0
expect_error 1 "cannot read" -- "$EXAC" explain --checkpoint missing.pt --out expl_bad
check "a failed explain leaves no folder" test ! -e expl_bad
expect_error 2 "--tsne-method" -- "$EXAC" explain --checkpoint run1/latest.pt --tsne-method umap --out expl_bad
expect_error 2 "required" -- "$EXAC" explain --checkpoint run1/latest.pt

# --- stats -----------------------------------------------------------------------------------------
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 30 --json >evA.json
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 30 --seed 5 --sample --json >evB.json
"$EXAC" stats evA.json evB.json --json >stats.json
check "stats --json keys" /usr/bin/python3 -c "
import json; d=json.load(open('stats.json'))
assert set(d) == {'a','b','mean_difference','relative_improvement_pct','variance_ratio','welch_t','mann_whitney_u',
                  'probability_of_improvement','permutation_test','resampling','mean_difference_welch_ci95'}, set(d)
assert set(d['a']) == {'n','mean','std','min','max','skewness','kurtosis','iqm','iqm_ci95'} and d['a']['n'] == 30
assert d['resampling'] == {'bootstrap': 10000, 'permutations': 10000, 'seed': 0}, d['resampling']
assert 0 <= d['probability_of_improvement'] <= 1 and 0 < d['permutation_test']['p_value'] <= 1
assert set(d['welch_t']) == {'statistic','p_value'} and 0 <= d['mann_whitney_u']['p_value'] <= 1
a=json.load(open('evA.json')); b=json.load(open('evB.json'))
assert abs(d['mean_difference'] - (a['mean_reward'] - b['mean_reward'])) < 1e-9"
check "stats table" bash -c "'$EXAC' stats evA.json evB.json | grep -q \"Welch's t\""
check "stats is the same for the same --seed" bash -c "cmp <('$EXAC' stats evA.json evB.json --seed 3) <('$EXAC' stats evA.json evB.json --seed 3)"
expect_error 2 "--permutations" -- "$EXAC" stats evA.json evB.json --permutations 0
# --paired: the same episodes (the same --seed), greedy against sampled.
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 30 --sample --json >evC.json
"$EXAC" stats evA.json evC.json --paired --json >paired.json
check "stats --paired" /usr/bin/python3 -c "
import json; from scipy import stats
d=json.load(open('paired.json')); a=json.load(open('evA.json'))['rewards']; c=json.load(open('evC.json'))['rewards']
assert set(d['paired']) == {'mean_difference','mean_difference_ci95','t_test','permutation_test'}, d['paired']
assert abs(d['paired']['mean_difference'] - sum(x - y for x, y in zip(a, c)) / 30) < 1e-9
r=stats.ttest_rel(a, c); p=d['paired']['t_test']['p_value']
assert (p is None and r.pvalue != r.pvalue) or abs(p - r.pvalue) < 1e-9, (p, r.pvalue)"
check "stats --paired table" bash -c "'$EXAC' stats evA.json evC.json --paired | grep -q 'paired t-test'"
expect_error 2 "same seed, got 1000000 (evA.json) and 5 (evB.json)" -- "$EXAC" stats evA.json evB.json --paired
"$EXAC" evaluate --checkpoint run1/latest.pt --episodes 20 --json >evD.json
expect_error 2 "as many episodes in A as in B, got 30 (evA.json) and 20 (evD.json)" -- "$EXAC" stats evA.json evD.json --paired
echo '{"rewards": []}' >norewards.json
expect_error 1 "is empty" -- "$EXAC" stats evA.json norewards.json
expect_error 1 "not JSON" -- "$EXAC" stats evA.json "$CFG"
expect_error 1 "cannot read" -- "$EXAC" stats evA.json missing.json

# --- compare ------------------------------------------------------------------------------------
printf '[model]\nkind = "baseline"\nhidden = 16\n[train]\nnum_envs = 4\neval_every = 0\n' >small.toml
printf '[model]\nkind = "baseline"\nhidden = 32\n[train]\nnum_envs = 4\neval_every = 0\n' >wide.toml
"$EXAC" compare --configs small.toml wide.toml --seeds 2 --train-episodes 12 --eval-episodes 10 --jobs 2 --out cmp >cmp.out 2>&1
check "compare exit 0" test $? -eq 0
for f in table.md table.csv results.json learning_curves.gp reward_distribution.gp curve_small.dat rewards_wide.dat; do
  check "compare wrote $f" test -s "cmp/$f"
done
check "compare results" /usr/bin/python3 -c "
import json; d=json.load(open('cmp/results.json'))
assert set(d['configs']) == {'small','wide'} and d['configs']['small']['n'] == 20
c=d['comparisons'][0]; assert c['a']=='small' and c['b']=='wide' and len(c['per_seed'])==2
assert c['mean_difference_ci95_over_seeds'] is None and c['mean_difference_ci95_note']=='needs at least 3 seeds, got 2', c
assert d['configs']['small']['mean_of_seed_means_ci95'] is None
assert all(len(s['training_rewards'])==12 for s in d['configs']['small']['per_seed'])
# Welch's t across seed means (one value per seed), as scipy computes it from the seeds' rewards.
from scipy import stats
m={k: [sum(s['rewards'])/len(s['rewards']) for s in d['configs'][k]['per_seed']] for k in ('small','wide')}
w=stats.ttest_ind(m['small'], m['wide'], equal_var=False); got=c['welch_t_over_seeds']
assert (got['p_value'] is None and w.pvalue != w.pvalue) or abs(got['p_value'] - w.pvalue) < 1e-9, (got, w)"
check "compare: n/a for an interval over 2 seeds, per-seed rows" bash -c "grep -q 'n/a (needs at least 3 seeds, got 2)' cmp/table.md && grep -q '^| wide | 4096 |' cmp/table.md"
# The configs' own environment is what runs and what the outputs name (it was ChallengingCartPole-v1 for any config).
printf '[env]\nname = "Acrobot-v1"\n[model]\nkind = "baseline"\nhidden = 16\n[train]\nnum_envs = 4\neval_every = 0\n' >acro_a.toml
printf '[env]\nname = "Acrobot-v1"\n[model]\nkind = "baseline"\nhidden = 32\n[train]\nnum_envs = 4\neval_every = 0\n' >acro_b.toml
"$EXAC" compare --configs acro_a.toml acro_b.toml --seeds 1 --first-seed 2 --train-episodes 4 --eval-episodes 2 --out cmp_acro >cmp_acro.out 2>&1
check "compare of two Acrobot configs runs Acrobot and says so ($(tail -c 300 cmp_acro.out))" /usr/bin/python3 -c "
import json; d=json.load(open('cmp_acro/results.json')); assert d['env']=='Acrobot-v1', d['env']
e=json.load(open('cmp_acro/runs/acro_a-seed8192/eval.json')); assert e['env']=='Acrobot-v1', e['env']
assert d['training_seeds']==[8192] and d['seed_spacing']==4096, d['training_seeds']
assert all(r < 0 for r in e['rewards']), e['rewards']
assert 'Acrobot-v1' in open('cmp_acro/table.md').read() and 'ChallengingCartPole' not in open('cmp_acro/table.md').read()"
if command -v gnuplot >/dev/null; then
  check "compare of Acrobot configs draws its curves" test -s cmp_acro/learning_curves.png
fi
"$EXAC" compare --configs small.toml --seeds 1 --train-episodes 4 --eval-episodes 2 --out cmp_one >cmp_one.out 2>&1
check "compare of one config: its statistics, no comparison ($(tail -c 300 cmp_one.out))" /usr/bin/python3 -c "
import json; d=json.load(open('cmp_one/results.json')); assert d['comparisons']==[] and list(d['configs'])==['small'], d
assert open('cmp_one/table.md').readline().strip()=='# small on ChallengingCartPole-v1'"
expect_error 2 "train on different environments (acro_a.toml: Acrobot-v1, small.toml: ChallengingCartPole-v1)" -- "$EXAC" compare --configs acro_a.toml small.toml --out cmp_bad
# An equal env-step budget, a regime shift, the frame-stacked MLP, 3 seeds.
printf '[env]\nregimes = "30:length=0.9"\n[model]\nkind = "baseline"\nhidden = 16\n[train]\nnum_envs = 2\neval_every = 0\n' >mlp1.toml
printf '[env]\nregimes = "30:length=0.9"\n[model]\nkind = "framestack"\nwindow = 4\nhidden = 16\n[train]\nnum_envs = 2\neval_every = 0\n' >stack4.toml
"$EXAC" compare --configs mlp1.toml stack4.toml --seeds 3 --train-steps 4000 --eval-episodes 5 --shift-window 5 --jobs 2 \
  --set env.noise_std=0.02 --out cmp_steps >cmp_steps.out 2>&1
check "compare --train-steps exit 0" test $? -eq 0
check "compare --train-steps: budgets, curves over env steps, shifts, intervals" /usr/bin/python3 -c "
import json, csv; d=json.load(open('cmp_steps/results.json'))
assert d['train_steps']==4000 and d['shift_window']==5
for name in ('mlp1', 'stack4'):
    c=d['configs'][name]; assert len(c['mean_of_seed_means_ci95'])==2, c['mean_of_seed_means_ci95']
    for s in c['per_seed']:
        assert s['env_steps']>=4000 and max(s['training_env_steps'])<=4000, s['env_steps']
        assert [r['regime'] for r in s['regime_shifts']]==[1], s['regime_shifts']
assert len(d['comparisons'][0]['mean_difference_ci95_over_seeds'])==2
assert d['training_seeds']==[0, 4096, 8192], d['training_seeds']
# The tests across seeds, as scipy computes them from the seeds' mean rewards (seed k of both configs pairs).
import numpy as np; from scipy import stats
m={k: np.array([s['mean'] for s in d['configs'][k]['per_seed']]) for k in ('mlp1','stack4')}
c=d['comparisons'][0]
def near(got, want): assert (got is None and want != want) or abs(got - want) < 1e-9, (got, want)
near(c['paired_t_over_seeds']['p_value'], stats.ttest_rel(m['mlp1'], m['stack4']).pvalue)
va, vb = m['mlp1'].var(ddof=1) / 3, m['stack4'].var(ddof=1) / 3
welch_ci = stats.t.interval(0.95, (va + vb) ** 2 / (va ** 2 / 2 + vb ** 2 / 2), m['mlp1'].mean() - m['stack4'].mean(),
                            np.sqrt(va + vb))
# Boost's t quantile at a fractional df agrees with SciPy's to about 1e-9 relative.
for got, want in zip(c['mean_difference_welch_ci95_over_seeds'], welch_ci): assert abs(got - want) < 1e-8 * abs(want), (got, want)
diff=lambda x, y, axis=-1: np.mean(x, axis=axis) - np.mean(y, axis=axis)
near(c['permutation_test_over_seeds']['p_value'], stats.permutation_test((m['mlp1'], m['stack4']), diff,
     permutation_type='independent', vectorized=True, n_resamples=200000).pvalue)
near(c['probability_of_improvement_over_seeds'], np.mean([(x > y) + 0.5 * (x == y) for x in m['mlp1'] for y in m['stack4']]))
lo, hi = c['probability_of_improvement_over_seeds_ci95']; assert 0 <= lo <= c['probability_of_improvement_over_seeds'] <= hi <= 1
for k in ('mlp1','stack4'):
    near(d['configs'][k]['iqm_of_seed_means'], stats.trim_mean(m[k], 0.25))
    lo, hi = d['configs'][k]['iqm_of_seed_means_ci95']; assert m[k].min() - 1e-9 <= lo <= hi <= m[k].max() + 1e-9
p=d['performance_profile']; assert len(p['taus'])==101 and p['taus'][0]==min(min(v) for v in m.values())
for k in ('mlp1','stack4'):
    share=p['configs'][k]['share_above']; assert share==[float(np.mean(m[k] > t)) for t in p['taus']]
    assert all(l <= s <= h for l, s, h in zip(p['configs'][k]['ci95_low'], share, p['configs'][k]['ci95_high']))
rows=list(csv.DictReader(open('cmp_steps/runs/stack4-seed0/metrics.csv')))
assert {r['regime'] for r in rows}=={'0','1'}, set(r['regime'] for r in rows)
assert json.load(open('cmp_steps/runs/stack4-seed0/summary.json'))['model']=='framestack'
assert 'noise_std = 0.02' in open('cmp_steps/runs/mlp1-seed8192/config.toml').read()"
check "compare --train-steps table and figure" bash -c "grep -q '## Regime shifts' cmp_steps/table.md && grep -q '^| stack4 | 4096 |' cmp_steps/table.md && test -s cmp_steps/profile_stack4.dat && grep -q 'paired t-test' cmp_steps/table.md && grep -q 'after 4000 training env steps' cmp_steps/table.md && grep -q \"set xlabel 'env steps'\" cmp_steps/learning_curves.gp && test \$(grep -vc '^#' cmp_steps/curve_mlp1.dat) -ge 90"
check "compare table layout" bash -c "grep -q '| mean reward |' cmp/table.md && grep -q 'Mann-Whitney U' cmp/table.md"
cp cmp/table.md cmp_first.md
"$EXAC" compare --configs small.toml wide.toml --seeds 2 --train-episodes 12 --eval-episodes 10 --jobs 2 --out cmp >cmp2.out 2>&1
check "compare resumes from finished runs" bash -c "grep -q '4 of 4 runs already done' cmp2.out && cmp -s cmp/table.md cmp_first.md"
# The seed layout of comparisons made before --seed-spacing: consecutive training seeds, with a warning.
"$EXAC" compare --configs small.toml wide.toml --seeds 2 --seed-spacing 1 --train-episodes 12 --eval-episodes 10 --jobs 2 \
  --out cmp >cmp3.out 2>cmp3.err
check "compare --seed-spacing 1: consecutive seeds, runs named by their training seed, a warning" bash -c \
  "grep -q 'runs share environment seeds' cmp3.err && test -s cmp/runs/small-seed1/eval.json && grep -q '2 of 4 runs already done' cmp3.out"
"$EXAC" compare --configs small.toml wide.toml --seeds 2 --train-episodes 12 --eval-episodes 10 --jobs 2 --out cmp >cmp4.out 2>cmp4.err
check "compare notes the finished runs of another seed layout" bash -c \
  "grep -q 'holds finished runs of training seeds 1 that this comparison does not use' cmp4.err && grep -q '4 of 4 runs already done' cmp4.out"
# Interrupted, then resumed by the same command.
long=(compare --configs small.toml wide.toml --seeds 1 --train-episodes 4000 --eval-episodes 5 --jobs 2 --out cmp_int)
"$EXAC" "${long[@]}" >int.out 2>int.err &
pid=$!
for _ in $(seq 1 300); do
  [ -f cmp_int/runs/small-seed0/metrics.csv ] && [ "$(wc -l <cmp_int/runs/small-seed0/metrics.csv)" -gt 50 ] && break
  sleep 0.1
done
kill -TERM $pid
wait $pid
check "compare SIGTERM exit 143" test $? -eq 143
check "compare SIGTERM message" grep -q "rerun the same command to resume" int.err
check "interrupted run kept its checkpoint" test -f cmp_int/runs/small-seed0/latest.pt
"$EXAC" "${long[@]}" >int2.out 2>&1
check "compare resumes after SIGTERM" bash -c "test -s cmp_int/table.md && grep -q '^resuming' cmp_int/runs/small-seed0.log"
# Stop signals reach no computing thread (docs/reliability.md, "Stop signals"): every thread of a
# training run but the one in sigwait blocks SIGINT and SIGTERM, and Ctrl-C still stops the run.
"$EXAC" train --config "$SRC/models/configs/model1.toml" --episodes 100000000 --train.stop_reward 0 \
  --train.eval_every 0 --out sig_run >sig.out 2>&1 &
pid=$!
for _ in $(seq 1 100); do [ -f sig_run/metrics.csv ] && break; sleep 0.1; done
check "every thread of exac train but its signal thread blocks SIGINT and SIGTERM" /usr/bin/python3 -c "
import glob
masks = [int(l.split()[1], 16) for f in glob.glob('/proc/$pid/task/*/status') for l in open(f) if l.startswith('SigBlk:')]
stop = (1 << 1) | (1 << 14)  # SIGINT (2) and SIGTERM (15)
open_to_them = [m for m in masks if m & stop != stop]  # the signal thread, whose sigwait unblocks them
assert len(masks) >= 3 and len(open_to_them) <= 1, [hex(m) for m in masks]"
kill -INT $pid
wait $pid
check "exac train stops on SIGINT with exit 130 and its checkpoint" bash -c \
  "test $? -eq 130 && test -f sig_run/latest.pt && grep -q 'interrupted by SIGINT' sig.out"
expect_error 2 "--seeds must be > 0" -- "$EXAC" compare --configs small.toml wide.toml --seeds 0 --out cmp_bad
expect_error 2 "--configs is required" -- "$EXAC" compare --out cmp_bad
printf '[train]\nlrr = 1\n' >typo.toml
expect_error 2 "unknown config key" -- "$EXAC" compare --configs small.toml typo.toml --out cmp_bad

# --- bad input ----------------------------------------------------------------------------
expect_error 2 "unknown environment" -- "$EXAC" train --env Nope-v0 --out bad1
expect_error 2 "unknown model" -- "$EXAC" train --model.kind transformer --episodes 1 --out bad2
expect_error 2 "train.episodes must be > 0" -- "$EXAC" train --episodes -5 --out bad3
expect_error 2 "noise_std" -- "$EXAC" train --env.noise_std -1 --out bad4
expect_error 2 "--bogus" -- "$EXAC" train --bogus 1 --out bad5
expect_error 2 "episodes" -- "$EXAC" train --episodes ten --out bad6
expect_error 2 "already holds a run" -- "$EXAC" train --episodes 5 --out run1
expect_error 2 "out" -- "$EXAC" train --episodes 5
printf '[train]\nlrr = 1\n' >typo.toml
expect_error 2 "unknown config key 'train.lrr'" -- "$EXAC" train --config typo.toml --out bad7
printf '[train\nlr = 1\n' >broken.toml
expect_error 2 "line 1" -- "$EXAC" train --config broken.toml --out bad8
expect_error 2 "config" -- "$EXAC" train --config missing.toml --out bad9
check "bad runs left no directories" bash -c "! ls -d bad* 2>/dev/null | grep -q ."
expect_error 2 "cuda" -- "$EXAC" train --train.device cuda --episodes 1 --out bad10
: >empty.pt
expect_error 1 "empty" -- "$EXAC" evaluate --checkpoint empty.pt
head -c 2000 run1/latest.pt >cut.pt
expect_error 1 "truncated" -- "$EXAC" evaluate --checkpoint cut.pt
cp run1/latest.pt flip.pt
printf '\x7f' | dd of=flip.pt bs=1 seek=3000 conv=notrunc status=none
expect_error 1 "checksum" -- "$EXAC" evaluate --checkpoint flip.pt
expect_error 1 "not an exac checkpoint" -- "$EXAC" evaluate --checkpoint "$CFG"
expect_error 2 "checkpoint" -- "$EXAC" evaluate --episodes 3
expect_error 2 "episodes must be > 0" -- "$EXAC" evaluate --checkpoint run1/latest.pt --episodes 0

# --- resume: stopped and resumed equals uninterrupted ------------------------------------------
common=(--config "$CFG" --train.num_envs 4 --train.eval_every 10 --train.stop_reward 0 --seed 7)
"$EXAC" train "${common[@]}" --episodes 40 --out whole >/dev/null 2>&1
"$EXAC" train "${common[@]}" --episodes 20 --out part >/dev/null 2>&1
"$EXAC" train --resume part --episodes 40 >resume.out 2>&1
check "resume exit 0" test $? -eq 0
check "resume equals uninterrupted" test "$(json part/summary.json "d['parameters_crc32']")" = "$(json whole/summary.json "d['parameters_crc32']")"
check "resumed metrics equal" bash -c "diff <(cut -d, -f1-4 part/metrics.csv) <(cut -d, -f1-4 whole/metrics.csv) >/dev/null"
expect_error 2 "only --episodes" -- "$EXAC" train --resume part --train.lr 0.1
# A run with a regime schedule from before metrics.csv had a regime column
# (simulated: the column cut off) keeps one header for every row when resumed.
"$EXAC" train "${common[@]}" --env.regimes "10:length=0.8" --episodes 20 --out oldreg >/dev/null 2>&1
cut -d, -f1-5 oldreg/metrics.csv >oldreg/m.csv && mv oldreg/m.csv oldreg/metrics.csv
"$EXAC" train --resume oldreg --episodes 40 >/dev/null 2>&1
check "a resumed run keeps the columns of its metrics.csv" /usr/bin/python3 -c "
import csv; rows=list(csv.reader(open('oldreg/metrics.csv')))
assert rows[0][-1]=='wall_s' and len(rows) > 30 and all(len(r)==len(rows[0]) for r in rows), rows[0]"
"$EXAC" train "${common[@]}" --env.regimes "10:length=0.8" --episodes 12 --out newreg >/dev/null 2>&1
check "a fresh run with regimes has the regime column" bash -c "head -1 newreg/metrics.csv | grep -q ',regime\$'"

# --- snapshots: the checkpoint of the first update at or after each multiple, kept through a resume -
# Updates of 4 envs x 16 steps = 64 env steps; snapshots every 100 land at 128, 256, 320, 448, ...
"$EXAC" train "${common[@]}" --train.snapshot_every_steps 100 --episodes 40 --out snapwhole >/dev/null 2>&1
"$EXAC" train "${common[@]}" --train.snapshot_every_steps 100 --episodes 20 --out snappart >/dev/null 2>&1
"$EXAC" train --resume snappart --episodes 40 >/dev/null 2>&1
check "snapshots at the first update at or after each multiple" /usr/bin/python3 -c "
import json, os
steps = json.load(open('snapwhole/summary.json'))['env_steps']
want = sorted({-(-m * 100 // 64) * 64 for m in range(1, steps // 100 + 1)})
got = sorted(int(f[6:-3]) for f in os.listdir('snapwhole/snapshots'))
assert len(want) > 3 and got == want, (got, want)"
check "a resumed run keeps the same snapshots" bash -c "diff <(ls snapwhole/snapshots) <(ls snappart/snapshots) >/dev/null"
third=$(ls snapwhole/snapshots | sort -t- -k2 -n | sed -n 3p)  # steps-N.pt
# The same run stopped at N env steps: its latest.pt plays as the snapshot does.
"$EXAC" train "${common[@]}" --episodes 40 --train.max_env_steps "$(echo "$third" | tr -dc 0-9)" --out snapstop \
  >/dev/null 2>&1
for f in snapwhole/snapshots/$third snappart/snapshots/$third snapstop/latest.pt snapwhole/latest.pt; do
  "$EXAC" evaluate --checkpoint "$f" --episodes 5 --json 2>/dev/null | /usr/bin/python3 -c \
    'import json, sys; print(json.load(sys.stdin)["rewards"])'
done >snap_rewards.txt
check "a snapshot plays as the run stopped at its env steps" bash -c \
  "test \$(sort -u <(sed -n 1,3p snap_rewards.txt) | wc -l) -eq 1 && ! grep -q '^\$' snap_rewards.txt"
check "a snapshot is not the final model" bash -c "test \"\$(sed -n 1p snap_rewards.txt)\" != \"\$(sed -n 4p snap_rewards.txt)\""
check "a snapshot exports" "$EXAC" export --checkpoint "snapwhole/snapshots/$third" --out snap.ts.pt

# --- SIGTERM writes a checkpoint and exits; the run resumes -------------------------------------
"$EXAC" train "${common[@]}" --episodes 100000000 --train.eval_every 0 --out sig >sig.out 2>sig.err &
pid=$!
for _ in $(seq 1 300); do
  [ -f sig/metrics.csv ] && [ "$(wc -l <sig/metrics.csv)" -gt 200 ] && break
  sleep 0.1
done
kill -TERM $pid
wait $pid
rc=$?
check "SIGTERM exit code 143" test "$rc" -eq 143
check "SIGTERM message" grep -q "interrupted by SIGTERM" sig.err
check "SIGTERM summary" test "$(json sig/summary.json "d['status']")" = interrupted
n=$(json sig/summary.json "d['episodes']")
check "SIGTERM metrics consistent" test "$(($(wc -l <sig/metrics.csv) - 1))" -eq "$n"
"$EXAC" train --resume sig --episodes $((n + 20)) >/dev/null 2>&1
check "resume after SIGTERM" test "$(json sig/summary.json "d['status']")" = finished

# --- errors name the real problem ------------------------------------------------------------
expect_error 2 "unknown command 'trian'; did you mean 'train'" -- "$EXAC" trian --episodes 5
expect_error 2 "unknown option '--bogus'" -- "$EXAC" --bogus
expect_error 2 "train.num_envs must be in" -- "$EXAC" train --config "$CFG" --train.num_envs 0 --out never
expect_error 2 "--config was given 2 times" -- "$EXAC" train --config "$CFG" --config "$CFG" --out never
printf '[train]\nlrr = 0.1\n' >typo.toml
expect_error 2 "unknown config key 'train.lrr'; did you mean 'train.lr'" -- "$EXAC" train --config typo.toml --out never
# A byte-order mark and UTF-8 in comments and strings are accepted; invalid UTF-8 is named (bad_input_test.sh).
printf '\xef\xbb\xbf# r\xc3\xa9glages\n[model]\nkind = "baseline"  # \xd8\xa8\n[train]\nlr = 0.01\n' >utf8.toml
"$EXAC" train --config utf8.toml --episodes 3 --train.num_envs 2 --out utf8run >/dev/null 2>utf8.err
check "a config with a BOM and UTF-8 comments trains ($(head -c 200 utf8.err))" test -f utf8run/latest.pt
expect_error 2 "train.seed must be in" -- "$EXAC" train --config "$CFG" --seed -5 --out never
expect_error 2 "--seed must be an integer in \[0," -- "$EXAC" evaluate --checkpoint run1/latest.pt --seed -5
expect_error 2 "--seed must be an integer in \[0," -- "$EXAC" evaluate --checkpoint run1/latest.pt --seed 99999999999999999999999
expect_error 2 "--seed must be an integer in \[0," -- "$EXAC" saliency --checkpoint run1/latest.pt --seed -1
check "no run directory was made by a refused command" test ! -e never
"$EXAC" train --config "$CFG" --model.window 4 --episodes 3 --train.num_envs 2 --out warned >/dev/null 2>warn.err
check "an option the model ignores is warned about" grep -q "warning: --model.window has no effect: the baseline reads only the newest observation" warn.err
printf '{"rewards": [1e999, 2]}' >overflow.json
expect_error 1 "overflow.json' holds a number too large" -- "$EXAC" stats overflow.json overflow.json

finish cli
