#!/usr/bin/env bash
# Bad input across every command, from one table: each case asserts the exit
# code (2 usage, 1 runtime), one stderr line holding every key word, nothing
# on stdout beyond help-free silence, and that nothing in the working
# directory was written, removed or changed (names, sizes and checksums).
# usage: bad_input_test.sh EXAC SOURCE_DIR TMP_DIR
set -u
EXAC=$1
SRC=$2
TMP=$3
source "$SRC/tests/lib.sh"

# --- fixtures -------------------------------------------------------------------------------------
CFG="$SRC/models/configs/baseline.toml"
"$EXAC" train --config "$CFG" --env CartPole-v1 --episodes 6 --train.num_envs 2 --train.eval_every 3 \
  --train.eval_episodes 1 --train.stop_reward 0 --out run >/dev/null 2>&1 || { echo "fixture run failed"; exit 1; }
"$EXAC" export --checkpoint run/latest.pt --out run.ts.pt >/dev/null 2>&1 || { echo "fixture export failed"; exit 1; }
"$EXAC" evaluate --checkpoint run/latest.pt --episodes 3 --json >ev.json
"$EXAC" train --config "$CFG" --env Pendulum-v1 --episodes 2 --train.num_envs 2 --train.eval_every 0 \
  --out pendulum >/dev/null 2>&1 || { echo "fixture run on Pendulum-v1 failed"; exit 1; }
printf '[model]\nkind = "baseline"\n' >ok.toml
printf '[model\nkind = "baseline"\n' >syntax.toml
printf '[model]\nkind = "baseline" # \xff\n' >badutf8.toml
printf '[model]\nk\xc3\xa9y = "baseline"\n' >nonasciikey.toml
printf '[model]\nkinds = "baseline"\n' >badkey.toml
printf '[network]\nkind = "baseline"\n' >badsection.toml
printf '{"rewards": []}\n' >empty.json
printf '{"rewards": [1, 2, 1e999]}\n' >overflow.json
printf '{"rewards": [1, "x"]}\n' >strings.json
: >zero.pt
: >emptyfile
head -c 300 run/latest.pt >truncated.pt
cp run/latest.pt flipped.pt
printf '\x7f' | dd of=flipped.pt bs=1 seek=3000 conv=notrunc status=none
mkdir -p somedir notes
echo "my notes" >notes/keep.txt
cp run.ts.pt existing.ts.pt

# Every file but the command's own stdout and stderr, and .exac.lock, whose
# content is by design the pid of the last process that took the lock.
snapshot() {
  find . -path ./err.txt -prune -o -path ./out.txt -prune -o -name .exac.lock -prune -o -type f -print0 | sort -z |
    xargs -0 md5sum
}

# --- the table: CODE | key words (;-separated, case-insensitive) | arguments ------------------------
cases=$(cat <<'TABLE'
2 | no command given;train | 
2 | unknown command 'trian';did you mean 'train' | trian --episodes 5
2 | unknown option '--bogus' | --bogus
2 | unknown command 'evalute';evaluate | evalute --checkpoint run/latest.pt
2 | --config;does not exist;missing.toml | train --config missing.toml --out never
2 | syntax.toml;line 1 | train --config syntax.toml --out never
2 | badutf8.toml;line 2;byte 0xFF is not valid UTF-8 | train --config badutf8.toml --out never
2 | nonasciikey.toml;line 2;outside a comment or string | train --config nonasciikey.toml --out never
2 | unknown config key 'model.kinds';did you mean | train --config badkey.toml --out never
2 | badsection.toml;unknown section | train --config badsection.toml --out never
2 | --config was given 2 times | train --config ok.toml --config ok.toml --out never
2 | train.lr | train --train.lr abc --out never
2 | train.lr | train --train.lr -1 --out never
2 | train.gamma | train --train.gamma 1.5 --out never
2 | train.num_envs must be in | train --train.num_envs 0 --out never
2 | unknown model 'cnn';known | train --model.kind cnn --out never
2 | train.algorithm | train --train.algorithm sarsa --out never
2 | model.window | train --model.kind model1 --model.window 0 --out never
2 | train.device | train --train.device tpu --out never
2 | train.snapshot_every_steps must be >= 0, got -1 | train --train.snapshot_every_steps -1 --out never
2 | unknown environment 'Pong';known | train --env Pong --out never
2 | noise_std must be | train --env.noise_std -1 --out never
2 | env.noise_std;expected a number | train --env.noise_std abc --out never
2 | env.drag_coef;for Acrobot-v1 | train --env Acrobot-v1 --env.drag_coef 1 --out never
2 | regime 'x';EPISODE:PARAM=VALUE | train --env.regimes x --out never
2 | regime;gravity | train --env.regimes 3:gravity=1 --out never
2 | regime '99999999999999999999:length=1';episode must be an integer in [0, 9223372036854775807] | train --env.regimes 99999999999999999999:length=1 --out never
2 | regime '0:length=0.6';length is already set at episode 0 (to 0.5) | train --env.regimes 0:length=0.5;0:length=0.6 --out never
2 | regime '3:force_mag=0';value must be a non-zero number (negative reverses the push) | train --env.regimes 3:force_mag=0 --out never
2 | regime '3:length=-1';value must be a positive number | train --env.regimes 3:length=-1 --out never
2 | regime_clock must be 'episodes' or 'steps', got 'step' | train --env.regime_clock step --out never
2 | regime '0:length=0.6';length is already set at step 0 (to 0.5); one value per step | train --env.regime_clock steps --env.regimes 0:length=0.5;0:length=0.6 --out never
2 | model.hidden must be at most 4096, got 100000000;GiB | train --model.hidden 100000000 --out never
2 | unknown option '--env.bogus' for exac train;environment options:;--env.noise_std | train --env.bogus 1 --out never
2 | unknown option '--episodez' for exac train;did you mean '--episodes' | train --episodez 5 --out never
2 | config file;/dev/zero;not a regular file (a character device) | train --config /dev/zero --out never
2 | max_episode_steps must be > 0 | train --env MountainCar-v0 --env.max_episode_steps 0 --out never
2 | train.seed must be in | train --seed -1 --out never
2 | train.episodes | train --episodes 0 --out never
2 | run;already | train --config ok.toml --out run
2 | only --episodes | train --resume run --train.lr 0.1
2 | --episodes 2 is below;episodes | train --resume run --episodes 2
2 | --out;--resume | train --resume run --out elsewhere
2 | ok.toml;exists and is not a directory | train --config ok.toml --out ok.toml
2 | notes;not empty;keep.txt | train --config ok.toml --out notes
2 | --resume;does not exist;missing_run | train --resume missing_run
2 | --checkpoint | evaluate --episodes 3
1 | cannot read;missing.pt | evaluate --checkpoint missing.pt
1 | somedir;directory | evaluate --checkpoint somedir
1 | zero.pt;empty | evaluate --checkpoint zero.pt
1 | truncated.pt | evaluate --checkpoint truncated.pt
1 | checksum | evaluate --checkpoint flipped.pt
1 | not an exac checkpoint | evaluate --checkpoint ok.toml
2 | episodes must be > 0 | evaluate --checkpoint run/latest.pt --episodes 0
2 | --episodes must be at most 10000000, got 2000000000 | evaluate --checkpoint run/latest.pt --episodes 2000000000
2 | --episodes must be at most 100000 with --values | evaluate --checkpoint run/latest.pt --episodes 200000 --values
1 | /dev/zero;not a regular file | evaluate --checkpoint /dev/zero
1 | /dev/urandom;not a regular file | evaluate --model /dev/urandom
1 | /dev/zero;not a regular file | act --model /dev/zero
1 | /dev/zero;not a regular file | export --checkpoint /dev/zero --out never.pt
2 | trained on CartPole-v1;other dynamics | evaluate --checkpoint run/latest.pt --env Acrobot-v1
2 | gives 2 observations;expects 4 | evaluate --checkpoint run/latest.pt --env.mask_velocity true
2 | excludes | evaluate --model run.ts.pt --checkpoint run/latest.pt
2 | --values needs --checkpoint | evaluate --model run.ts.pt --values
1 | not a valid TorchScript export;no zip directory | evaluate --model ok.toml
2 | --seed | evaluate --checkpoint run/latest.pt --seed 99999999999999999999
2 | action 2 is '5';[0, 1] | rollout --env CartPole-v1 --actions 0,5
2 | action 1 is '1.5' | rollout --env CartPole-v1 --actions 1.5
2 | --actions;cannot read file '/nonexistent/file': no such file | rollout --env CartPole-v1 --actions /nonexistent/file
2 | action 1 is 'acts.txt';no file of that name exists either | rollout --env CartPole-v1 --actions acts.txt
2 | expected 4 values;CartPole-v1 | rollout --env CartPole-v1 --init 0,0 --actions 1
2 | value 3 is 'nan';finite | rollout --env CartPole-v1 --init 0,0,nan,0 --actions 1
2 | expected 4 values;theta1 | rollout --env Acrobot-v1 --init 0,0,0 --actions 1
2 | expected 2 values;position,velocity | rollout --env MountainCar-v0 --init 0 --actions 1
2 | value 2 is 'nan', expected a finite number | rollout --env Pendulum-v1 --actions 0.5,nan
2 | value 1 is 'inf', expected a finite number | rollout --env MountainCarContinuous-v0 --actions inf
2 | model.log_std_init: expected a number;nan | train --env Pendulum-v1 --model.log_std_init nan --out never
2 | model.log_std_init;[-20, 20];1e+300 | train --env Pendulum-v1 --model.log_std_init 1e300 --out never
2 | model.critic_trains_memory: expected true or false, got 'maybe' | train --model.kind model1 --model.memory carried --model.critic_trains_memory maybe --out never
2 | trained on CartPole-v1;Pendulum-v1 has other dynamics | evaluate --checkpoint run/latest.pt --env Pendulum-v1
2 | trained on Pendulum-v1;CartPole-v1 has other dynamics | evaluate --checkpoint pendulum/latest.pt --env CartPole-v1
2 | --action-value must be in [0, 0] for Pendulum-v1;got 1 | explain --checkpoint pendulum/latest.pt --out never --action-value 1
2 | --action-value applies to continuous actions;CartPole-v1 | saliency --checkpoint run/latest.pt --action-value 0
2 | --format | rollout --env CartPole-v1 --actions 1 --format json
2 | --actions | rollout --env CartPole-v1
2 | unknown option '--bogus' for exac envs | envs --bogus
2 | two evaluation files;none | stats
2 | two evaluation files;one | stats ev.json
1 | cannot read;missing.json | stats ev.json missing.json
1 | empty.json;is empty | stats ev.json empty.json
1 | overflow.json | stats ev.json overflow.json
1 | strings.json | stats ev.json strings.json
1 | not JSON | stats ev.json ok.toml
1 | /dev/zero;not a regular file | stats ev.json /dev/zero
2 | --configs | compare --configs missing.toml ok.toml --out cmp_never
2 | --seeds | compare --configs ok.toml ok.toml --seeds 0 --out cmp_never
2 | --first-seed must be >= 0, got -1 | compare --configs ok.toml ok.toml --first-seed -1 --out cmp_never
2 | --seed-spacing must be in [1, 2147483647], got 0 | compare --configs ok.toml ok.toml --seed-spacing 0 --out cmp_never
2 | gives training seeds past train.seed's maximum 2147483647 | compare --configs ok.toml ok.toml --first-seed 524288 --out cmp_never
2 | --set expects KEY=VALUE | compare --configs ok.toml ok.toml --set env.mask_velocity --out cmp_never
2 | --train-steps must be > 0, got -5 | compare --configs ok.toml ok.toml --train-steps -5 --out cmp_never
2 | --train-steps must be > 0, got 0 | compare --configs ok.toml ok.toml --train-steps 0 --out cmp_never
2 | emptyfile;exists and is not a directory | compare --configs ok.toml ok.toml --out emptyfile
2 | ev.json;exists and is not a directory | compare --configs ok.toml ok.toml --out ev.json
2 | --launcher must be local or slurm, got 'pbs' | compare --configs ok.toml ok.toml --launcher pbs --out cmp_never
2 | --slurm-args requires --launcher | compare --configs ok.toml ok.toml --slurm-args=-p --out cmp_never
2 | --slurm-args has an unterminated ' quote | compare --configs ok.toml ok.toml --launcher slurm --slurm-args=--comment='x --out cmp_never
2 | --slurm-poll must be in [0.1, 3600] | compare --configs ok.toml ok.toml --launcher slurm --slurm-poll 0 --out cmp_never
2 | --slurm-retries must be >= 0 | compare --configs ok.toml ok.toml --launcher slurm --slurm-retries -1 --out cmp_never
2 | is an exac checkpoint;latest.pt | export --checkpoint run/latest.pt --out run/latest.pt
2 | exists;--force | export --checkpoint run/latest.pt --out existing.ts.pt
2 | directory | export --checkpoint run/latest.pt --out .
2 | only model4 has modes | export --checkpoint run/latest.pt --out never.pt --mode bi
1 | cannot read;missing.pt | export --checkpoint missing.pt --out never.pt
1 | is an exac checkpoint | act --model run/latest.pt
1 | missing.ts.pt | act --model missing.ts.pt
2 | --model | act
2 | --out;required | explain --checkpoint run/latest.pt
2 | --tsne-method | explain --checkpoint run/latest.pt --tsne-method umap --out expl_never
1 | cannot read;missing.pt | explain --checkpoint missing.pt --out expl_never
2 | episodes | explain --checkpoint run/latest.pt --episodes 0 --out expl_never
2 | notes;not empty | explain --checkpoint run/latest.pt --out notes
1 | cannot write --out '/proc/version/x';Not a directory | explain --checkpoint run/latest.pt --out /proc/version/x
2 | --method | saliency --checkpoint run/latest.pt --method shap
2 | --target | saliency --checkpoint run/latest.pt --target q
2 | episodes must be in | saliency --checkpoint run/latest.pt --episodes 0
TABLE
)

n=0
while IFS='|' read -r code words args; do
  code=$(echo "$code" | xargs)
  [ -n "$code" ] || continue
  n=$((n + 1))
  words=$(echo "$words" | sed 's/^ *//; s/ *$//')
  read -r -a argv <<<"$args"
  before=$(snapshot)
  "$EXAC" "${argv[@]}" </dev/null >out.txt 2>err.txt
  rc=$?
  after=$(snapshot)
  lines=$(wc -l <err.txt)
  why=""
  [ "$rc" -eq "$code" ] || why="exit $rc, expected $code"
  [ "$lines" -eq 1 ] || why="$why; $lines stderr lines"
  IFS=';' read -r -a keys <<<"$words"
  for k in "${keys[@]}"; do grep -qiF -- "$k" err.txt || why="$why; no '$k'"; done
  [ "$before" = "$after" ] || why="$why; the directory changed: $(diff <(echo "$before") <(echo "$after") | head -3 | tr '\n' ' ')"
  if [ -n "$why" ]; then bad "case $n: exac $args: $why: $(head -c 300 err.txt)"; else ok; fi
done <<<"$cases"
check "at least 60 cases" test "$n" -ge 60
echo "bad_input: $n cases"
finish bad_input
