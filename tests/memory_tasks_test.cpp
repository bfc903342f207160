// POPGym's memory tasks (envs/card_games.hpp, envs/position_only_cartpole.hpp)
// and the previous-action option: lengths, encodings, a scripted agent with
// perfect memory, the chance level of a uniformly random one, the loophole.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <vector>

#include "envs/card_games.hpp"
#include "envs/cartpole.hpp"
#include "envs/registry.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {
namespace {

std::unique_ptr<Env> make(const std::string& name, const std::string& difficulty, uint64_t seed = 0,
                          std::map<std::string, std::string> more = {}) {
  more["difficulty"] = difficulty;
  return make_env(resolve_env(name, more), seed);
}

// The index of the one 1 in observation[from, from + size).
int hot(const std::vector<float>& observation, int from, int size) {
  int index = -1, ones = 0;
  for (int i = 0; i < size; ++i) {
    if (observation[from + i] == 1.0f) {
      index = i;
      ++ones;
    } else {
      EXPECT_EQ(observation[from + i], 0.0f);
    }
  }
  EXPECT_EQ(ones, 1);
  return index;
}

// A policy sees the observation (and may keep what it saw in its own memory).
using Policy = std::function<int(const std::vector<float>& observation, int64_t step)>;
using PolicyFactory = std::function<Policy()>;

struct Episode {
  double ret = 0;
  int64_t length = 0;
};

Episode play(Env& env, const Policy& policy, uint64_t seed) {
  std::vector<float> obs(env.observation_size());
  env.reset(seed, obs.data());
  Episode e;
  for (;;) {
    const StepResult r = env.step(policy(obs, e.length), obs.data());
    e.ret += r.reward;
    ++e.length;
    EXPECT_FALSE(r.truncated);
    if (r.terminated) return e;
  }
}

// A scripted agent that remembers every card: RepeatFirst keeps the first.
Policy remember_first() {
  auto first = std::make_shared<int>(-1);
  return [first](const std::vector<float>& o, int64_t step) {
    if (step == 0) *first = hot(o, 0, 4);
    return *first;
  };
}

Policy remember_previous(int64_t k) {
  auto seen = std::make_shared<std::vector<int>>();
  return [seen, k](const std::vector<float>& o, int64_t) {
    seen->push_back(hot(o, 0, 4));
    const auto dealt = static_cast<int64_t>(seen->size());
    return dealt >= k ? (*seen)[static_cast<size_t>(dealt - k)] : 0;
  };
}

Policy remember_counts(int categories, int64_t* unanswerable, int actions) {
  auto counts = std::make_shared<std::vector<int>>(categories, 0);
  return [counts, categories, unanswerable, actions](const std::vector<float>& o, int64_t) {
    ++(*counts)[static_cast<size_t>(hot(o, 0, categories))];
    const int answer = (*counts)[static_cast<size_t>(hot(o, categories, categories))];
    if (answer >= actions) ++*unanswerable;
    return std::min(answer, actions - 1);
  };
}

Policy remember_in_reverse() {
  auto stack = std::make_shared<std::vector<int>>();
  auto watching = std::make_shared<bool>(true);
  return [stack, watching](const std::vector<float>& o, int64_t) {
    const bool watch = hot(o, 0, 2) == 1;
    const int suit = hot(o, 2, 4);
    if (*watching) stack->push_back(suit);  // the observation that switches to playing shows the last card
    *watching = watch;
    if (watch) return 0;
    const int answer = stack->back();
    stack->pop_back();
    return answer;
  };
}

struct Lengths {
  int64_t easy, medium, hard;
};

TEST(MemoryTasks, EpisodeLengthsAreTheDecksAndPerfectMemoryScoresOne) {
  const std::map<std::string, Lengths> lengths = {{"RepeatFirst-v0", {51, 415, 831}},
                                                  {"RepeatPrevious-v0", {51, 103, 155}},
                                                  {"Autoencode-v0", {103, 207, 311}}};
  for (const auto& [name, l] : lengths)
    for (const auto& [difficulty, length] :
         std::map<std::string, int64_t>{{"easy", l.easy}, {"medium", l.medium}, {"hard", l.hard}}) {
      SCOPED_TRACE(name + " " + difficulty);
      const auto env = make(name, difficulty, 7);
      EXPECT_EQ(env->time_limit(), length);
      const int64_t k = name == "RepeatPrevious-v0" ? dynamic_cast<RepeatPrevious&>(*env).k() : 0;
      for (uint64_t seed : {1, 2, 3}) {
        const Policy policy = name == "RepeatFirst-v0"      ? remember_first()
                              : name == "RepeatPrevious-v0" ? remember_previous(k)
                                                            : remember_in_reverse();
        const Episode e = play(*env, policy, seed);
        EXPECT_EQ(e.length, length);
        EXPECT_NEAR(e.ret, 1.0, 1e-9);
      }
    }
}

// CountRecall asks for counts up to cards / categories, but its actions
// (POPGym's Discrete(cards / categories)) stop one short: a perfect agent
// loses exactly the steps whose count is that largest one.
TEST(MemoryTasks, CountRecallPerfectMemoryLosesOnlyTheUnnameableCounts) {
  struct Variant {
    const char* difficulty;
    int categories;
    int64_t cards;
  };
  for (const Variant v : {Variant{"easy", 2, 52}, Variant{"medium", 4, 104}, Variant{"hard", 13, 208}}) {
    SCOPED_TRACE(v.difficulty);
    const auto env = make("CountRecall-v0", v.difficulty, 7);
    ASSERT_EQ(env->observation_size(), 2 * v.categories);
    ASSERT_EQ(env->num_actions(), v.cards / v.categories);
    EXPECT_EQ(env->time_limit(), v.cards - 1);
    double mean = 0;
    for (uint64_t seed = 0; seed < 20; ++seed) {
      int64_t unanswerable = 0;
      const Episode e = play(*env, remember_counts(v.categories, &unanswerable, env->num_actions()), seed);
      EXPECT_EQ(e.length, v.cards - 1);
      EXPECT_NEAR(e.ret, 1.0 - 2.0 * static_cast<double>(unanswerable) / static_cast<double>(v.cards - 1),
                  1e-9);
      mean += e.ret / 20;
    }
    EXPECT_GT(mean, 0.85);  // 2000 episodes: 0.962, 0.945, 0.892 (Easy, Medium, Hard)
  }
}

// A uniformly random agent: every rewarded step is right with probability
// 1/actions, so the expected return is 2/actions - 1 (-0.5 with four suits;
// CountRecall -12/13 at Easy and Medium, -7/8 at Hard). 2000 episodes put the
// mean within 0.01 of it (a standard error of about 0.003).
TEST(MemoryTasks, UniformlyRandomAgentScoresTheChanceLevel) {
  struct Case {
    const char* name;
    const char* difficulty;
    double chance;
  };
  for (const Case c : {Case{"RepeatFirst-v0", "easy", -0.5}, Case{"RepeatPrevious-v0", "easy", -0.5},
                       Case{"Autoencode-v0", "easy", -0.5}, Case{"CountRecall-v0", "easy", 2.0 / 26 - 1},
                       Case{"CountRecall-v0", "hard", 2.0 / 16 - 1}}) {
    SCOPED_TRACE(std::string(c.name) + " " + c.difficulty);
    const auto env = make(c.name, c.difficulty, 11);
    Rng rng(3);
    const int actions = env->num_actions();
    const Policy random = [&](const std::vector<float>&, int64_t) {
      return static_cast<int>(rng.below(actions));
    };
    double mean = 0;
    constexpr int kEpisodes = 2000;
    for (int i = 0; i < kEpisodes; ++i) mean += play(*env, random, 1000 + i).ret / kEpisodes;
    EXPECT_NEAR(mean, c.chance, 0.01);
  }
}

TEST(MemoryTasks, DecksAreShuffledFullDecksAndSeeded) {
  const auto a = make("RepeatFirst-v0", "medium", 0), b = make("RepeatFirst-v0", "medium", 0);
  std::vector<float> oa(4), ob(4);
  a->reset(5, oa.data());
  b->reset(5, ob.data());
  EXPECT_EQ(a->physical_state(), b->physical_state());
  const auto deck = a->physical_state();
  ASSERT_EQ(deck.size(), 416u);
  for (int suit = 0; suit < 4; ++suit) EXPECT_EQ(std::count(deck.begin(), deck.end(), suit), 104);
  EXPECT_EQ(hot(oa, 0, 4), static_cast<int>(deck[0]));
  b->reset(6, ob.data());
  EXPECT_NE(a->physical_state(), b->physical_state());
  // CountRecall's query deck is shuffled apart from the value deck.
  const auto cr = make("CountRecall-v0", "easy", 0);
  std::vector<float> oc(4);
  cr->reset(1, oc.data());
  const auto both = cr->physical_state();
  ASSERT_EQ(both.size(), 104u);
  EXPECT_NE(std::vector<double>(both.begin(), both.begin() + 52),
            std::vector<double>(both.begin() + 52, both.end()));
  EXPECT_EQ(std::count(both.begin(), both.begin() + 52, 1), 26);  // red
}

// reset_to deals a given deck; the rewards follow POPGym's rules card by card.
TEST(MemoryTasks, RewardsFollowTheRulesOnAGivenDeck) {
  std::vector<double> deck(52);
  for (int i = 0; i < 52; ++i) deck[i] = (i * 7) % 4;  // 0 3 2 1 0 3 ...
  const auto rp = make("RepeatPrevious-v0", "easy");
  std::vector<float> obs(4);
  rp->reset_to(deck, obs.data());
  // Steps 1-3 (fewer than k = 4 cards dealt) earn nothing; step 4 asks for card 0.
  for (int t = 0; t < 3; ++t) EXPECT_EQ(rp->step(0, obs.data()).reward, 0.0);
  EXPECT_DOUBLE_EQ(rp->step(0, obs.data()).reward, 1.0 / 48);
  EXPECT_DOUBLE_EQ(rp->step(0, obs.data()).reward, -1.0 / 48);  // card 1 is a 3
  EXPECT_EQ(rp->ground_truth()[0], deck[2]);
  const auto rf = make("RepeatFirst-v0", "easy");
  rf->reset_to(deck, obs.data());
  EXPECT_DOUBLE_EQ(rf->step(0, obs.data()).reward, 1.0 / 51);
  EXPECT_DOUBLE_EQ(rf->step(1, obs.data()).reward, -1.0 / 51);
  EXPECT_EQ(rf->ground_truth(), (std::vector<double>{0, deck[2]}));
  // Autoencode: the step that deals the last card flags playing and shows it;
  // then the observation is POPGym's constant (play, spades).
  const auto ae = make("Autoencode-v0", "easy");
  std::vector<float> oa(6);
  ae->reset_to(deck, oa.data());
  for (int t = 0; t < 50; ++t) EXPECT_EQ(ae->step(0, oa.data()).reward, 0.0);
  EXPECT_EQ(hot(oa, 0, 2), 1);
  EXPECT_EQ(ae->step(0, oa.data()).reward, 0.0);
  EXPECT_EQ(hot(oa, 0, 2), 0);
  EXPECT_EQ(hot(oa, 2, 4), static_cast<int>(deck[51]));
  EXPECT_EQ(ae->ground_truth(), (std::vector<double>{deck[51], 1}));
  EXPECT_DOUBLE_EQ(ae->step(static_cast<int>(deck[51]), oa.data()).reward, 1.0 / 52);
  EXPECT_EQ(hot(oa, 2, 4), 0);
  // A deck of unknown categories or the wrong size is refused.
  EXPECT_THROW(rf->reset_to(std::vector<double>(52, 4), obs.data()), std::invalid_argument);
  EXPECT_THROW(rf->reset_to(std::vector<double>(51, 0), obs.data()), std::invalid_argument);
  EXPECT_THROW(rf->reset_to(std::vector<double>(52, 0.5), obs.data()), std::invalid_argument);
}

TEST(MemoryTasks, DifficultyIsCheckedAndNamed) {
  try {
    resolve_env("RepeatFirst-v0", {{"difficulty", "expert"}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "env.difficulty must be easy, medium or hard, got 'expert'");
  }
  // The physics options belong to the physics tasks.
  EXPECT_THROW(resolve_env("CountRecall-v0", {{"mask_velocity", "true"}}), std::invalid_argument);
}

// Gymnasium's CartPole seen as position and angle, rewarded 1/length; the
// noisy variant's observations are clipped to twice the thresholds.
TEST(MemoryTasks, PositionOnlyCartPoleIsMaskedCartPoleWithPopgymsReward) {
  for (const auto& [difficulty, length] :
       std::map<std::string, int64_t>{{"easy", 200}, {"medium", 400}, {"hard", 600}}) {
    const auto pos = make("PositionOnlyCartPole-v0", difficulty, 3);
    EXPECT_EQ(pos->time_limit(), length);
    CartPoleOptions o;
    o.mask_velocity = true;
    o.max_episode_steps = length;
    CartPole reference(o, 3);
    std::vector<float> a(2), b(2);
    pos->reset(9, a.data());
    reference.reset(9, b.data());
    for (int t = 0;; ++t) {
      ASSERT_EQ(a, b);
      const int action = (t / 3) % 2;
      const StepResult ra = pos->step(action, a.data()), rb = reference.step(action, b.data());
      EXPECT_DOUBLE_EQ(ra.reward, 1.0 / static_cast<double>(length));
      ASSERT_EQ(ra.terminated, rb.terminated);
      ASSERT_EQ(ra.truncated, rb.truncated);
      if (ra.terminated || ra.truncated) break;
    }
  }
  const auto noisy = make("NoisyPositionOnlyCartPole-v0", "hard", 3);
  EXPECT_EQ(noisy->time_limit(), 200);
  std::vector<float> obs(2);
  double sum2 = 0;
  int n = 0;
  for (int episode = 0; episode < 50; ++episode) {
    noisy->reset(obs.data());
    for (int t = 0; t < 200; ++t) {
      EXPECT_LE(std::abs(obs[1]), static_cast<float>(2 * kThetaThreshold));
      const auto truth = noisy->physical_state();
      sum2 += std::pow(obs[0] - truth[0], 2);
      ++n;
      if (noisy->step(t % 2, obs.data()).terminated) break;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.3, 0.02);  // Hard: sigma 0.3 (the position is never clipped here)
}

// POPGym's PreviousAction and Antialias: the one-hot of the action just taken
// (0 after a reset) and a first-step flag. On RepeatFirst a memoryless policy
// then scores 1 by repeating itself: the loophole the memory studies avoid.
TEST(MemoryTasks, PreviousActionOptionAndTheRepeatFirstLoophole) {
  const auto env = make("RepeatFirst-v0", "medium", 0, {{"previous_action", "true"}});
  ASSERT_EQ(env->observation_size(), 4 + 4 + 1);
  EXPECT_EQ(env->observation_names()[4], "previous_action=suit_s");
  EXPECT_EQ(env->observation_names()[8], "first_step");
  // Memoryless: the shown card on the first step, the previous action after.
  const Policy memoryless = [](const std::vector<float>& o, int64_t) {
    return o[8] == 1.0f ? hot(o, 0, 4) : hot(o, 4, 4);
  };
  for (uint64_t seed : {1, 2}) EXPECT_NEAR(play(*env, memoryless, seed).ret, 1.0, 1e-9);
  // Without the option the same reading of the current card is at chance.
  const auto plain = make("RepeatFirst-v0", "medium", 0);
  const Policy current = [](const std::vector<float>& o, int64_t) { return hot(o, 0, 4); };
  double mean = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) mean += play(*plain, current, seed).ret / 200;
  EXPECT_NEAR(mean, -0.5, 0.05);
  // Every environment takes the option.
  const auto cp = make_env(resolve_env("CartPole-v1", {{"previous_action", "true"}}), 0);
  std::vector<float> obs(cp->observation_size());
  ASSERT_EQ(obs.size(), 4u + 2 + 1);
  cp->reset(obs.data());
  EXPECT_EQ(std::vector<float>(obs.begin() + 4, obs.end()), (std::vector<float>{1, 0, 1}));
  cp->step(1, obs.data());
  EXPECT_EQ(std::vector<float>(obs.begin() + 4, obs.end()), (std::vector<float>{0, 1, 0}));
}

}  // namespace
}  // namespace exac::envs
