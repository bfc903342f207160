#!/usr/bin/env bash
# libFuzzer on exac's parsers of user input (clang-14, ASan + UBSan), into
# build-fuzz/. Each harness runs SECONDS on its corpus tests/fuzz/corpus/NAME;
# new inputs are merged back minimised, crashers land in tests/fuzz/crashes/NAME/
# (keep them: the ctest fuzz_replay_NAME replays corpus and crashers with GCC).
# usage: tools/fuzz.sh [SECONDS=600] [NAME...]
#   (NAME: config checkpoint regimes rewards act_line rollout_input export)
# `export` links exac's GCC-built libraries and LibTorch from build/ (run
# tools/setup.sh first); only its harness is instrumented (see fuzz_export.cpp).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(config checkpoint regimes rewards act_line rollout_input export)
command -v clang++-14 >/dev/null || { echo "fuzz: clang++-14 is needed (apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 1; }
mkdir -p build-fuzz
# -DNDEBUG as exac's own builds: toml++ 3.3's debug assertions fire on invalid table headers ("[#", "[\0")
# that its release parser reports as parse errors (the two kept crashers in tests/fuzz/crashes/config).
flags=(-std=c++17 -O1 -g -DNDEBUG -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -I.
  -I/usr/include/eigen3 -DEIGEN_MAX_ALIGN_BYTES=64)  # as cmake/Dependencies.cmake
envs=(envs/env.cpp envs/cartpole.cpp envs/acrobot.cpp envs/mountain_car.cpp envs/registry.cpp envs/vector_env.cpp)
io=(src/io/config.cpp src/io/suggest.cpp src/io/files.cpp src/io/toml_text.cpp src/io/printable.cpp "${envs[@]}")
declare -A sources=(
  [config]="tests/fuzz/fuzz_config.cpp ${io[*]}"
  [checkpoint]="tests/fuzz/fuzz_checkpoint.cpp ${io[*]}"
  [regimes]="tests/fuzz/fuzz_regimes.cpp ${envs[*]}"
  [rewards]="tests/fuzz/fuzz_rewards.cpp tools/stats_output.cpp src/stats/stats.cpp ${io[*]} -lfmt"
  [act_line]="tests/fuzz/fuzz_act_line.cpp src/deploy/act_input.cpp src/io/printable.cpp -lfmt"
  [rollout_input]="tests/fuzz/fuzz_rollout_input.cpp tools/rollout_input.cpp ${io[*]} -lfmt"
  [export]="tests/fuzz/fuzz_export.cpp src/deploy/export_check.cpp src/io/files.cpp -Wl,--start-group build/libexac_deploy.a build/libexac_core.a
    build/libexac_models.a build/libexac_io.a build/libexac_envs.a build/libexac_stats.a -Wl,--end-group -ltomlplusplus
    -Wl,--no-as-needed /usr/lib/x86_64-linux-gnu/libtorch.so.1.13.0 /usr/lib/x86_64-linux-gnu/libtorch_cpu.so.1.13.0
    -Wl,--as-needed /usr/lib/x86_64-linux-gnu/libc10.so -lprotobuf -lglog -lgflags -lfmt -lpthread"
)
for n in "${names[@]}"; do
  [ -n "${sources[$n]:-}" ] || { echo "fuzz: no harness '$n'" >&2; exit 2; }
  if [ "$n" = export ]; then  # uninstrumented libraries: the fuzzer alone, no ASan/UBSan runtime checks
    [ -f build/libexac_deploy.a ] || { echo "fuzz: export needs build/ (bash tools/setup.sh)" >&2; exit 1; }
    # shellcheck disable=SC2086
    clang++-14 -std=c++17 -O1 -g -DNDEBUG -fsanitize=fuzzer -I. ${sources[$n]} -o build-fuzz/fuzz_$n
    continue
  fi
  # shellcheck disable=SC2086
  clang++-14 "${flags[@]}" ${sources[$n]} -o build-fuzz/fuzz_$n
done
for n in "${names[@]}"; do
  corpus=tests/fuzz/corpus/$n crashes=tests/fuzz/crashes/$n
  mkdir -p "$corpus" "$crashes" build-fuzz/new_$n
  echo "fuzz: $n for ${seconds}s"
  build-fuzz/fuzz_$n build-fuzz/new_$n "$corpus" -max_total_time="$seconds" -artifact_prefix="$crashes/" \
    -print_final_stats=1 -max_len="$([ "$n" = export ] && echo 262144 || echo 4096)" 2>build-fuzz/$n.log || echo "fuzz: $n stopped (see build-fuzz/$n.log)"
  grep -E "stat::number_of_executed_units|stat::new_units_added|SUMMARY" build-fuzz/$n.log || true
  rm -rf build-fuzz/min_$n && mkdir -p build-fuzz/min_$n
  build-fuzz/fuzz_$n -merge=1 build-fuzz/min_$n "$corpus" build-fuzz/new_$n >/dev/null 2>&1
  rm -rf "$corpus" && mv build-fuzz/min_$n "$corpus" && rm -rf build-fuzz/new_$n
  echo "fuzz: $n corpus $(ls "$corpus" | wc -l) files, crashers $(ls "$crashes" | wc -l)"
done
