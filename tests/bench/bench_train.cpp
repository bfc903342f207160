// Training throughput in env steps/s (items/s): the baseline, and model1
// with window and carried memory side by side. Run: tools/bench.sh
#include <benchmark/benchmark.h>
#include <malloc.h>

#include "src/rl/trainer.hpp"

namespace exac::rl {
namespace {

// The allocator as exac's main() sets it (docs/platform.md, "Allocator").
void allocator_as_exac() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

void train(benchmark::State& state, const char* algorithm) {
  allocator_as_exac();
  int64_t steps = 0;
  for (auto _ : state) {
    io::Config c;  // the defaults of models/configs/baseline.toml
    c.env.name = "ChallengingCartPole-v1";
    c.train.algorithm = algorithm;
    c.train.episodes = 300;
    c.train.eval_every = 0;
    c.train.threads = state.range(0);
    Trainer t(c);
    t.run();
    steps += t.progress().env_steps;
  }
  state.SetItemsProcessed(steps);
}
// model1 as models/configs/model1.toml trains it (PPO, 16 envs x 128 steps,
// 2 update threads) on CartPole-v1 with velocities masked, for Arg updates
// (the time includes building the trainer, which 16 updates amortise);
// carried memory backpropagates through the whole segment (docs/memory.md).
void train_model1(benchmark::State& state, const char* memory) {
  allocator_as_exac();
  int64_t steps = 0;
  for (auto _ : state) {
    io::Config c;
    c.env.name = "CartPole-v1";
    c.env.overrides = {{"mask_velocity", "true"}};
    c.model.kind = "model1";
    c.model.memory = memory;
    c.train.algorithm = "ppo";
    c.train.num_envs = 16;
    c.train.n_steps = 128;
    c.train.bptt = 128;
    c.train.update_threads = 2;
    c.train.max_env_steps = state.range(0) * 16 * 128;
    c.train.eval_every = 0;
    Trainer t(c);
    t.run();
    steps += t.progress().env_steps;
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK_CAPTURE(train_model1, window, "window")
    ->Arg(4)
    ->Arg(16)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(train_model1, carried, "carried")
    ->Arg(4)
    ->Arg(16)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_CAPTURE(train, a2c, "a2c")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(train, episodic, "episodic")->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace exac::rl
