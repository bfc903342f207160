// Acting latency at B = 1: a TorchScript export (exac export) against the
// native model it came from, for every model. Run: tools/bench.sh
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <torch/torch.h>

#include <sstream>

#include "envs/registry.hpp"
#include "src/deploy/torchscript.hpp"

namespace exac::deploy {
namespace {

struct Kind {
  const char* kind;
  const char* mode;
};
const Kind kKinds[] = {{"baseline", ""}, {"model1", ""}, {"model3", ""}, {"model4", "bi"}, {"model4", "uni"}};

std::shared_ptr<models::ActorCriticImpl> model(const Kind& k) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  at::set_num_threads(1);
  torch::manual_seed(0);
  models::ModelSpec spec;
  spec.kind = models::parse_model_kind(k.kind);
  spec.window = 8;
  spec.hidden = 64;
  auto m = models::make_model(spec);
  if (*k.mode) m->set_mode(models::parse_path_mode(k.mode));
  m->eval();
  return m;
}

// arg: index into kKinds. The native model gets a normalised window, the
// export the raw one it normalises itself, as in exac evaluate / exac act.
void native(benchmark::State& state) {
  const Kind& k = kKinds[state.range(0)];
  auto m = model(k);
  const int64_t t = m->window_length();
  const torch::Tensor w = torch::randn({1, t, 4}), mask = torch::ones({1, t});
  torch::NoGradGuard no_grad;
  for (auto _ : state) benchmark::DoNotOptimize(m->forward(w, mask).logits.argmax(-1).item<int64_t>());
  state.SetLabel(std::string(k.kind) + " " + k.mode);
}
BENCHMARK(native)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void exported(benchmark::State& state) {
  const Kind& k = kKinds[state.range(0)];
  auto m = model(k);
  envs::RunningNormalizer norm(4);
  norm.set_statistics({0, 0, 0, 0}, {1, 1, 1, 1}, 1);
  const auto env = envs::resolve_env("ChallengingCartPole-v1", {});
  std::stringstream bytes;
  build_module(*m, &norm, env, m->mode()).save(bytes);
  torch::jit::Module ts = torch::jit::load(bytes);
  const int64_t t = m->window_length();
  const torch::Tensor w = torch::randn({1, t, 4}), mask = torch::ones({1, t});
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const auto out = ts.forward({w, mask}).toTuple();
    benchmark::DoNotOptimize(out->elements()[0].toTensor().argmax(-1).item<int64_t>());
  }
  state.SetLabel(std::string(k.kind) + " " + k.mode);
}
BENCHMARK(exported)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace exac::deploy
