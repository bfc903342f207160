#include <stdexcept>

#include "models/actor_critic.hpp"
#include "models/baseline.hpp"

namespace exac::models {

std::vector<std::string> model_kinds() { return {"baseline"}; }

std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec) {
  if (spec.kind == "baseline") return std::make_shared<BaselineImpl>(spec);
  std::string known;
  for (const auto& k : model_kinds()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown model '" + spec.kind + "' (known: " + known + ")");
}

}  // namespace exac::models
