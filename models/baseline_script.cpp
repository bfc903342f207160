// BaselineImpl's TorchScript source (ActorCriticImpl::script_source): the
// MLPs of models/baseline.cpp as LibTorch's standard ops, in the same order
// (tests/deploy_test.cpp ties the two together).
#include <fmt/format.h>

#include "models/baseline.hpp"

namespace exac::models {

std::string BaselineImpl::script_source(PathMode /*mode*/) const {
  const ModelSpec& spec = spec_;
  const std::string act = spec.activation == "relu" ? "torch.relu" : "torch.tanh";
  auto mlp = [&](const std::string& name, const std::string& var) {
    std::string s = fmt::format("    {} = s\n", var);
    for (int64_t i = 0; i < spec.layers; ++i)
      s += fmt::format("    {0} = {1}(torch.linear({0}, self.{2}_{3}_weight, self.{2}_{3}_bias))\n", var, act,
                       name, 2 * i);
    s += fmt::format("    {0} = torch.linear({0}, self.{1}_{2}_weight, self.{1}_{2}_bias)\n", var, name,
                     2 * spec.layers);
    return s;
  };
  return std::string(
             "def policy(self, x: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:\n") +
         (spec.kind == ModelKind::kFramestack
              ? "    s = (x * mask.unsqueeze(2)).reshape([x.size(0), x.size(1) * x.size(2)])\n"
              : "    s = x.select(1, x.size(1) - 1)\n") +
         mlp("actor", "a") + mlp("critic", "v") +
         "    none = torch.empty([0], dtype=x.dtype, device=x.device)\n"
         "    return a, v.squeeze(-1), none, none\n";
}

}  // namespace exac::models
