// Environment step throughput, every registered environment through the one
// interface (a virtual call per step, as the trainer pays it). Run: tools/bench.sh
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"

namespace exac::envs {
namespace {

// Cycling actions with a reset at each episode end (reset cost included, as
// in a rollout).
void step_single(benchmark::State& state, const char* name) {
  const auto env = make_env(resolve_env(name, {}), 0);
  std::vector<float> obs(env->observation_size());
  env->reset(0, obs.data());
  const int n = env->num_actions();
  int a = 0;
  for (auto _ : state) {
    const auto r = env->step(a, obs.data());
    a = (a + 1) % n;
    if (r.terminated || r.truncated) env->reset(obs.data());
    benchmark::DoNotOptimize(obs.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(step_single, CartPole, "CartPole-v1");
BENCHMARK_CAPTURE(step_single, ChallengingCartPole, "ChallengingCartPole-v1");
BENCHMARK_CAPTURE(step_single, Acrobot, "Acrobot-v1");
BENCHMARK_CAPTURE(step_single, MountainCar, "MountainCar-v0");

void step_vector(benchmark::State& state, const char* name) {
  const int n = static_cast<int>(state.range(0));
  VectorEnv venv(resolve_env(name, {}), n, 0);
  venv.reset();
  const int k = venv.num_actions();
  std::vector<int> actions(n);
  for (int i = 0; i < n; ++i) actions[i] = i % k;
  for (auto _ : state) {
    venv.step(actions.data());
    for (int& a : actions) a = (a + 1) % k;
    benchmark::DoNotOptimize(venv.observations());
  }
  state.SetItemsProcessed(state.iterations() * n);  // env steps
}
BENCHMARK_CAPTURE(step_vector, CartPole, "CartPole-v1")->Arg(64);
BENCHMARK_CAPTURE(step_vector, ChallengingCartPole, "ChallengingCartPole-v1")->Arg(64);
BENCHMARK_CAPTURE(step_vector, Acrobot, "Acrobot-v1")->Arg(64);
BENCHMARK_CAPTURE(step_vector, MountainCar, "MountainCar-v0")->Arg(64);

}  // namespace
}  // namespace exac::envs
