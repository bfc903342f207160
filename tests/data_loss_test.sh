#!/usr/bin/env bash
# Nothing a user saved is lost: output flags never overwrite checkpoints, run
# files or other files without --force; resume never shrinks a run; explain
# replaces only its own earlier output; one exac train per run directory.
# usage: data_loss_test.sh EXAC SOURCE_DIR TMP_DIR
set -u
EXAC=$1
SRC=$2
TMP=$3
source "$SRC/tests/lib.sh"
CFG="$SRC/models/configs/baseline.toml"
quick=(--config "$CFG" --env CartPole-v1 --train.num_envs 4 --train.eval_every 10 --train.eval_episodes 2
  --train.stop_reward 0)
"$EXAC" train "${quick[@]}" --episodes 30 --out run >/dev/null 2>&1
check "trained" test -s run/latest.pt
sum() { md5sum "$@" | awk '{print $1}' | paste -sd,; }
before=$(sum run/latest.pt run/best.pt run/summary.json run/config.toml run/metrics.csv)

# --- export never overwrites a checkpoint or a run's files ------------------------
expect_error 2 "is an exac checkpoint" -- "$EXAC" export --checkpoint run/best.pt --out run/latest.pt
expect_error 2 "is an exac checkpoint" -- "$EXAC" export --checkpoint run/best.pt --out run/latest.pt --force
expect_error 2 "belongs to a run directory" -- "$EXAC" export --checkpoint run/best.pt --out run/metrics.csv --force
expect_error 2 "belongs to a run directory" -- "$EXAC" export --checkpoint run/best.pt --out run/config.toml --force
expect_error 2 "is a directory" -- "$EXAC" export --checkpoint run/best.pt --out .
echo "mine" >notes.txt
expect_error 2 "pass --force" -- "$EXAC" export --checkpoint run/best.pt --out notes.txt
check "a refused export leaves the file" grep -qx mine notes.txt
check "export --force replaces a plain file" "$EXAC" export --checkpoint run/best.pt --out notes.txt --force
check "a run's files are unchanged" test "$(sum run/latest.pt run/best.pt run/summary.json run/config.toml run/metrics.csv)" = "$before"
check "resume still works" "$EXAC" train --resume run --episodes 40
before=$(sum run/latest.pt run/summary.json run/config.toml)

# --- inputs that are not checkpoints ---------------------------------------------
expect_error 1 "is a directory" -- "$EXAC" evaluate --checkpoint run --episodes 2
expect_error 1 "TorchScript export" -- "$EXAC" evaluate --checkpoint notes.txt --episodes 2
expect_error 2 "is an exac checkpoint" -- "$EXAC" train "${quick[@]}" --episodes 5 --report run/latest.pt --out run_r

# --- resume never shrinks a run; extending it updates config.toml ---------------------
done_episodes=$(json run/summary.json "d['episodes']")
expect_error 2 "below the $done_episodes episodes" -- "$EXAC" train --resume run --episodes 10
check "a refused resume changes nothing" test "$(sum run/latest.pt run/summary.json run/config.toml)" = "$before"
"$EXAC" train --resume run --episodes 60 >/dev/null 2>&1
check "an extended run's config.toml says the new target" grep -qx "episodes = 60" run/config.toml
check "an extended run's summary says it" test "$(json run/summary.json "d['target_episodes']")" -eq 60

# --- one exac train per run directory ----------------------------------------------------
"$EXAC" train "${quick[@]}" --episodes 1000000 --out busy >busy.out 2>&1 &
pid=$!
for _ in $(seq 100); do [ -s busy/config.toml ] && break; sleep 0.1; done
expect_error 1 "in use by another exac process (pid $pid)" -- "$EXAC" train --resume busy --episodes 2000000
expect_error 1 "in use by another exac process" -- "$EXAC" train "${quick[@]}" --episodes 5 --out busy
kill -TERM $pid
wait $pid
check "the first run was not disturbed" grep -q "interrupted" busy/summary.json
busy_done=$(json busy/summary.json "d['episodes']")
check "after it, the directory resumes" "$EXAC" train --resume busy --episodes $((busy_done + 5))

# --- explain replaces only its own earlier output, whole --------------------------------
ex=(--checkpoint run/latest.pt --episodes 2)
mkdir -p mine && echo keep >mine/thesis.tex
expect_error 2 "holds no earlier exac explain output" -- "$EXAC" explain "${ex[@]}" --out mine
check "a refused explain leaves the folder" test "$(ls mine)" = "thesis.tex"
"$EXAC" explain "${ex[@]}" --out why >/dev/null 2>&1
check "explain wrote a report" test -s why/report.html
echo stale >why/hidden_stale.dat
"$EXAC" explain "${ex[@]}" --out why/ >/dev/null 2>&1
check "a second explain replaces the first whole" bash -c "[ -s why/report.html ] && [ ! -e why/hidden_stale.dat ]"
check "no staging folders are left" bash -c "! ls | grep -q partial"
expect_error 2 "exists and is not a directory" -- "$EXAC" explain "${ex[@]}" --out notes.txt

# --- compare resumes its own output, never writes into another folder ------------------
expect_error 2 "holds no earlier exac compare" -- "$EXAC" compare --configs "$CFG" "$SRC/models/configs/model1.toml" \
  --seeds 1 --train-episodes 5 --eval-episodes 2 --out mine
check "a refused compare leaves the folder" test "$(ls mine)" = "thesis.tex"

finish data_loss
