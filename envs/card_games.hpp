#pragma once
// POPGym's card games, tasks that only an agent with memory can score on
// (Morad et al., ICLR 2023, "POPGym: Benchmarking Partially Observable
// Reinforcement Learning"; github proroklab/popgym, popgym/envs/
// repeat_first.py, repeat_previous.py, count_recall.py, autoencode.py).
// Observations are POPGym's flattened encodings (one-hot cards), the returns
// lie in [-1, 1], and each game's length is fixed by its deck. Rules, lengths,
// chance levels and where exac departs from POPGym: docs/memory_tasks.md.
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {

// POPGym's Easy, Medium and Hard variant of each task (--env.difficulty).
enum class Difficulty { kEasy, kMedium, kHard };
// easy, medium or hard; std::invalid_argument naming the option otherwise.
Difficulty parse_difficulty(const std::string& text);
OptionSpec difficulty_option(const std::string& help);

// What the games share: the shuffled deck (or decks) in deal order is the
// physical state, and the observation, the reward and the ground truth are
// functions of the deck and the steps taken, so a saved state is the deck
// and the bookkeeping. Every game ends (terminated) after time_limit() steps.
class CardGame : public Env {
 public:
  // One name per card of each deck, in deal order ("card_0", ...; CountRecall
  // "value_0", ..., "query_0", ...); the value is the card's category index.
  std::vector<std::string> state_names() const override;
  void reset(uint64_t seed, float* observation) override;
  // Shuffles every deck.
  void reset(float* observation) override;
  // physical: each deck's categories in deal order (any sequence of valid
  // categories, not only a permutation of full decks).
  void reset_to(const std::vector<double>& physical, float* observation) override;
  StepResult step(int action, float* observation) override;
  int64_t time_limit() const override { return length_; }
  std::vector<double> physical_state() const override;
  EnvState state() const override;
  void set_state(const EnvState& state) override;

 protected:
  // `categories` names a card's categories (suits, colours or ranks); `rows`
  // decks of `cards` cards each are shuffled independently per episode.
  CardGame(const char* name, std::vector<std::string> categories, int64_t cards, int rows, int64_t length,
           uint64_t seed);
  // The reward of `action` at the step about to be taken.
  virtual double reward(int action) const = 0;
  virtual void observe(float* observation) const = 0;

  int64_t steps() const { return book_.steps; }
  int64_t cards() const { return cards_; }
  int card(int row, int64_t i) const { return deck_[static_cast<size_t>(row * cards_ + i)]; }
  int num_categories() const { return static_cast<int>(categories_.size()); }
  const std::vector<std::string>& categories() const { return categories_; }

 private:
  void check_deck(const std::vector<double>& physical) const;
  void load_deck(const std::vector<double>& physical);  // checked, into deck_
  void begin_episode(float* observation);

  const char* name_;
  std::vector<std::string> categories_;
  int64_t cards_;
  int rows_;
  int64_t length_;
  std::vector<int> deck_;  // rows_ decks of cards_ categories each, in deal order
  EnvState book_;
  Rng rng_;
};

// The agent must name the suit of the first card at every step.
// Easy, Medium, Hard: 1, 8, 16 decks; 51, 415, 831 steps of +-1/(cards - 1).
class RepeatFirst final : public CardGame {
 public:
  static constexpr const char* kFamily = "RepeatFirst";
  static std::vector<OptionSpec> options();
  RepeatFirst(const EnvSettings& settings, uint64_t seed);
  explicit RepeatFirst(Difficulty difficulty = Difficulty::kEasy, uint64_t seed = 0);

  int observation_size() const override { return 4; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override;
  // first_suit (unobserved after the first step), suit (the card shown).
  std::vector<GroundTruthVariable> ground_truth_variables() const override;
  std::vector<double> ground_truth() const override;

 private:
  double reward(int action) const override;
  void observe(float* observation) const override;
};

// The agent must name the suit of the card shown k - 1 steps before the
// newest one (k = 1: the newest). Easy (1 deck, k = 4), Medium (2, 32),
// Hard (3, 64); cards - 1 steps, the last cards - k rewarded +-1/(cards - k).
class RepeatPrevious final : public CardGame {
 public:
  static constexpr const char* kFamily = "RepeatPrevious";
  static std::vector<OptionSpec> options();
  RepeatPrevious(const EnvSettings& settings, uint64_t seed);
  explicit RepeatPrevious(Difficulty difficulty = Difficulty::kEasy, uint64_t seed = 0);

  int observation_size() const override { return 4; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override;
  // target_suit (what the next action must name; unobserved unless k = 1), suit.
  std::vector<GroundTruthVariable> ground_truth_variables() const override;
  std::vector<double> ground_truth() const override;
  int64_t k() const { return k_; }

 private:
  double reward(int action) const override;
  void observe(float* observation) const override;
  int64_t k_;
};

// Each step deals a card and a query card from a second deck; the agent must
// say how many cards of the query's category it has been dealt so far.
// Easy: colours of 1 deck; Medium: suits of 2; Hard: ranks of 4. Actions are
// the counts 0 .. cards / categories - 1 (POPGym's), cards - 1 steps of
// +-1/(cards - 1).
class CountRecall final : public CardGame {
 public:
  static constexpr const char* kFamily = "CountRecall";
  static std::vector<OptionSpec> options();
  CountRecall(const EnvSettings& settings, uint64_t seed);
  explicit CountRecall(Difficulty difficulty = Difficulty::kEasy, uint64_t seed = 0);

  int observation_size() const override { return 2 * num_categories(); }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override;
  // asked_count (the answer the next step wants, unobserved), dealt, query.
  std::vector<GroundTruthVariable> ground_truth_variables() const override;
  std::vector<double> ground_truth() const override;
  // How many dealt cards share the newest query's category: the right answer now.
  int64_t asked_count() const;

 private:
  double reward(int action) const override;
  void observe(float* observation) const override;
};

// The agent watches a deck dealt card by card, then names the suits in the
// reverse order. Easy, Medium, Hard: 1, 2, 3 decks; 2 cards - 1 steps, the
// last `cards` rewarded +-1/cards. The observation flags which phase it is.
class Autoencode final : public CardGame {
 public:
  static constexpr const char* kFamily = "Autoencode";
  static std::vector<OptionSpec> options();
  Autoencode(const EnvSettings& settings, uint64_t seed);
  explicit Autoencode(Difficulty difficulty = Difficulty::kEasy, uint64_t seed = 0);

  int observation_size() const override { return 6; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override;
  // target_suit (playing: what the next action must name; watching: the card
  // just dealt), playing (observed).
  std::vector<GroundTruthVariable> ground_truth_variables() const override;
  std::vector<double> ground_truth() const override;
  bool playing() const { return steps() >= cards() - 1; }

 private:
  double reward(int action) const override;
  void observe(float* observation) const override;
  int target() const;
};

}  // namespace exac::envs
