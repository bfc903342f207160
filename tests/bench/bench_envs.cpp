// Environment step throughput. Run: tools/bench.sh
#include <benchmark/benchmark.h>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"

namespace exac::envs {
namespace {

// Alternating actions with a reset at each episode end (reset cost included,
// as in a rollout).
void step_single(benchmark::State& state, const char* name) {
  CartPole env(resolve_env(name, {}).options, 0);
  float obs[4];
  env.reset(0, obs);
  int a = 0;
  for (auto _ : state) {
    const auto r = env.step(a, obs);
    a ^= 1;
    if (r.terminated || r.truncated) env.reset(obs);
    benchmark::DoNotOptimize(obs);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(step_single, CartPole, "CartPole-v1");
BENCHMARK_CAPTURE(step_single, ChallengingCartPole, "ChallengingCartPole-v1");

void step_vector(benchmark::State& state, const char* name) {
  const int n = static_cast<int>(state.range(0));
  VectorEnv venv(resolve_env(name, {}), n, 0);
  venv.reset();
  std::vector<int> actions(n);
  for (int i = 0; i < n; ++i) actions[i] = i % 2;
  for (auto _ : state) {
    venv.step(actions.data());
    for (int& a : actions) a ^= 1;
    benchmark::DoNotOptimize(venv.observations());
  }
  state.SetItemsProcessed(state.iterations() * n);  // env steps
}
BENCHMARK_CAPTURE(step_vector, CartPole, "CartPole-v1")->Arg(64);
BENCHMARK_CAPTURE(step_vector, ChallengingCartPole, "ChallengingCartPole-v1")->Arg(64);

}  // namespace
}  // namespace exac::envs
