#pragma once
// POPGym's PreviousAction and Antialias wrappers as one option of every
// environment (--env.previous_action; github proroklab/popgym,
// popgym/wrappers/previous_action.py and antialias.py): the observation gains
// the one-hot of the action just taken (action 0 after a reset, POPGym's null
// action) and a flag that is 1 only on the first observation of an episode.
// On RepeatFirst this lets a memoryless agent score by repeating itself,
// which is why the memory studies leave it off (docs/memory_tasks.md).
#include <memory>

#include "envs/env.hpp"

namespace exac::envs {

// `inner` with the previous action and the first-step flag appended.
std::unique_ptr<Env> with_previous_action(std::unique_ptr<Env> inner);

}  // namespace exac::envs
