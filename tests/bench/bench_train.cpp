// Baseline training throughput in env steps/s (items/s). Run: tools/bench.sh
#include <benchmark/benchmark.h>
#include <malloc.h>

#include "src/rl/trainer.hpp"

namespace exac::rl {
namespace {

void train(benchmark::State& state, const char* algorithm) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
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
BENCHMARK_CAPTURE(train, a2c, "a2c")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(train, episodic, "episodic")->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace exac::rl
