#include "envs/card_games.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace exac::envs {
namespace {

constexpr int64_t kDeck = 52;  // cards in one deck: 13 ranks by 4 suits
// POPGym's order (popgym/core/deck.py): card i of a deck has suit i % 4,
// colour i % 2 and rank i / 4, so spades and clubs are black.
const std::vector<std::string> kSuits = {"s", "d", "c", "h"};
const std::vector<std::string> kColors = {"b", "r"};
const std::vector<std::string> kRanks = {"a", "2", "3", "4", "5", "6", "7", "8", "9", "10", "j", "q", "k"};

int category_of(const std::vector<std::string>& categories, int64_t i) {
  if (categories.size() == kRanks.size()) return static_cast<int>((i % kDeck) / 4);
  return static_cast<int>(i % static_cast<int64_t>(categories.size()));
}

void one_hot(float* out, int size, int index) {
  std::fill(out, out + size, 0.0f);
  out[index] = 1.0f;
}

std::vector<std::string> prefixed(const std::string& prefix, const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back(prefix + n);
  return out;
}

Difficulty difficulty_of(const EnvSettings& settings) {
  return parse_difficulty(settings.text("difficulty"));
}

template <typename T>
T by_difficulty(Difficulty d, T easy, T medium, T hard) {
  return d == Difficulty::kEasy ? easy : d == Difficulty::kMedium ? medium : hard;
}

struct RecallDeck {
  int decks;
  const std::vector<std::string>* categories;
};

RecallDeck recall_deck(Difficulty d) {
  return by_difficulty(d, RecallDeck{1, &kColors}, RecallDeck{2, &kSuits}, RecallDeck{4, &kRanks});
}

}  // namespace

Difficulty parse_difficulty(const std::string& text) {
  if (text == "easy") return Difficulty::kEasy;
  if (text == "medium") return Difficulty::kMedium;
  if (text == "hard") return Difficulty::kHard;
  throw std::invalid_argument("difficulty must be easy, medium or hard, got '" + text + "'");
}

OptionSpec difficulty_option(const std::string& help) {
  return {"difficulty", OptionType::kString, "POPGym's variant, easy | medium | hard: " + help, "easy"};
}

CardGame::CardGame(const char* name, std::vector<std::string> categories, int64_t cards, int rows,
                   int64_t length, uint64_t seed)
    : name_(name),
      categories_(std::move(categories)),
      cards_(cards),
      rows_(rows),
      length_(length),
      rng_(seed) {
  deck_.resize(static_cast<size_t>(rows_ * cards_));
}

std::vector<std::string> CardGame::state_names() const {
  std::vector<std::string> out;
  for (int row = 0; row < rows_; ++row)
    for (int64_t i = 0; i < cards_; ++i)
      out.push_back((rows_ == 1 ? "card_" : row == 0 ? "value_" : "query_") + std::to_string(i));
  return out;
}

void CardGame::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void CardGame::reset(float* observation) {
  for (int row = 0; row < rows_; ++row) {
    int* d = deck_.data() + row * cards_;
    for (int64_t i = 0; i < cards_; ++i) d[i] = category_of(categories_, i);
    for (int64_t i = cards_ - 1; i > 0; --i)  // Fisher-Yates
      std::swap(d[i], d[rng_.below(static_cast<uint64_t>(i + 1))]);
  }
  begin_episode(observation);
}

void CardGame::check_deck(const std::vector<double>& physical) const {
  check_initial_state(physical, deck_.size());
  for (double v : physical)
    if (v != std::floor(v) || v < 0 || v >= num_categories())
      throw std::invalid_argument(std::string(name_) + ": a card must be a category index in [0, " +
                                  std::to_string(num_categories() - 1) + "], got " + std::to_string(v));
}

void CardGame::load_deck(const std::vector<double>& physical) {
  check_deck(physical);
  std::transform(physical.begin(), physical.end(), deck_.begin(),
                 [](double v) { return static_cast<int>(v); });
}

void CardGame::reset_to(const std::vector<double>& physical, float* observation) {
  load_deck(physical);
  begin_episode(observation);
}

void CardGame::begin_episode(float* observation) {
  start_episode(book_);
  observe(observation);
}

StepResult CardGame::step(int action, float* observation) {
  check_step(name_, book_, action, num_actions());
  StepResult r;
  r.reward = reward(action);
  ++book_.steps;
  r.terminated = book_.steps >= length_;
  book_.needs_reset = r.terminated;
  observe(observation);
  return r;
}

std::vector<double> CardGame::physical_state() const { return {deck_.begin(), deck_.end()}; }

EnvState CardGame::state() const {
  EnvState st = book_;
  st.physical = physical_state();
  st.extra.clear();
  st.rng = rng_.state();
  return st;
}

void CardGame::set_state(const EnvState& state) {
  if (!state.extra.empty())
    throw std::invalid_argument(std::string(name_) + ": saved state must have no extra values, got " +
                                std::to_string(state.extra.size()));
  if (state.steps < 0 || state.steps > length_)
    throw std::invalid_argument(std::string(name_) + ": saved step count " + std::to_string(state.steps) +
                                " is outside [0, " + std::to_string(length_) + "]");
  load_deck(state.physical);
  book_ = state;
  book_.physical.clear();
  rng_.set_state(state.rng);
}

// RepeatFirst: popgym/envs/repeat_first.py.

std::vector<OptionSpec> RepeatFirst::options() { return {difficulty_option("1, 8 or 16 decks")}; }

RepeatFirst::RepeatFirst(const EnvSettings& settings, uint64_t seed)
    : RepeatFirst(difficulty_of(settings), seed) {}

RepeatFirst::RepeatFirst(Difficulty difficulty, uint64_t seed)
    : CardGame("RepeatFirst", kSuits, kDeck * by_difficulty(difficulty, 1, 8, 16), 1,
               kDeck * by_difficulty(difficulty, 1, 8, 16) - 1, seed) {}

std::vector<std::string> RepeatFirst::observation_names() const { return prefixed("suit=", kSuits); }
std::vector<std::string> RepeatFirst::action_names() const { return prefixed("suit_", kSuits); }

std::vector<GroundTruthVariable> RepeatFirst::ground_truth_variables() const {
  return {{"first_suit", false}, {"suit", true}};
}
std::vector<double> RepeatFirst::ground_truth() const {
  return {double(card(0, 0)), double(card(0, steps()))};
}

double RepeatFirst::reward(int action) const {
  const double scale = 1.0 / static_cast<double>(cards() - 1);
  return action == card(0, 0) ? scale : -scale;
}

void RepeatFirst::observe(float* observation) const { one_hot(observation, 4, card(0, steps())); }

// RepeatPrevious: popgym/envs/repeat_previous.py. At a step with h cards
// dealt (h = steps() + 1) POPGym rewards naming hand[-k], card h - k.

std::vector<OptionSpec> RepeatPrevious::options() {
  return {difficulty_option("1 deck and k = 4, 2 and 32, or 3 and 64")};
}

RepeatPrevious::RepeatPrevious(const EnvSettings& settings, uint64_t seed)
    : RepeatPrevious(difficulty_of(settings), seed) {}

RepeatPrevious::RepeatPrevious(Difficulty difficulty, uint64_t seed)
    : CardGame("RepeatPrevious", kSuits, kDeck * by_difficulty(difficulty, 1, 2, 3), 1,
               kDeck * by_difficulty(difficulty, 1, 2, 3) - 1, seed),
      k_(by_difficulty<int64_t>(difficulty, 4, 32, 64)) {}

std::vector<std::string> RepeatPrevious::observation_names() const { return prefixed("suit=", kSuits); }
std::vector<std::string> RepeatPrevious::action_names() const { return prefixed("suit_", kSuits); }

std::vector<GroundTruthVariable> RepeatPrevious::ground_truth_variables() const {
  return {{"target_suit", k_ == 1}, {"suit", true}};
}
std::vector<double> RepeatPrevious::ground_truth() const {
  const int64_t target = std::max<int64_t>(0, steps() + 1 - k_);  // before k cards: the first
  return {double(card(0, target)), double(card(0, steps()))};
}

double RepeatPrevious::reward(int action) const {
  const int64_t dealt = steps() + 1;
  if (dealt < k_) return 0.0;
  const double scale = 1.0 / static_cast<double>(cards() - k_);
  return action == card(0, dealt - k_) ? scale : -scale;
}

void RepeatPrevious::observe(float* observation) const { one_hot(observation, 4, card(0, steps())); }

// CountRecall: popgym/envs/count_recall.py. Row 0 is the value deck, row 1
// the query deck; POPGym's action space, Discrete(cards / categories), cannot
// name the largest counts, which a perfect agent therefore loses.

std::vector<OptionSpec> CountRecall::options() {
  return {difficulty_option("count colours of 1 deck, suits of 2 or ranks of 4")};
}

CountRecall::CountRecall(const EnvSettings& settings, uint64_t seed)
    : CountRecall(difficulty_of(settings), seed) {}

CountRecall::CountRecall(Difficulty difficulty, uint64_t seed)
    : CardGame("CountRecall", *recall_deck(difficulty).categories, kDeck * recall_deck(difficulty).decks, 2,
               kDeck * recall_deck(difficulty).decks - 1, seed) {}

std::vector<std::string> CountRecall::observation_names() const {
  auto out = prefixed("dealt=", categories());
  for (auto& q : prefixed("query=", categories())) out.push_back(q);
  return out;
}

std::vector<std::string> CountRecall::action_names() const {
  std::vector<std::string> out;
  for (int64_t c = 0; c < cards() / num_categories(); ++c) out.push_back("count_" + std::to_string(c));
  return out;
}

std::vector<GroundTruthVariable> CountRecall::ground_truth_variables() const {
  return {{"asked_count", false}, {"dealt", true}, {"query", true}};
}
std::vector<double> CountRecall::ground_truth() const {
  return {double(asked_count()), double(card(0, steps())), double(card(1, steps()))};
}

int64_t CountRecall::asked_count() const {
  const int query = card(1, steps());
  int64_t count = 0;
  for (int64_t i = 0; i <= steps(); ++i) count += card(0, i) == query;
  return count;
}

double CountRecall::reward(int action) const {
  const double scale = 1.0 / static_cast<double>(cards() - 1);
  return action == asked_count() ? scale : -scale;
}

void CountRecall::observe(float* observation) const {
  one_hot(observation, num_categories(), card(0, steps()));
  one_hot(observation + num_categories(), num_categories(), card(1, steps()));
}

// Autoencode: popgym/envs/autoencode.py. Watching: steps 0 .. cards - 2 deal
// the rest of the deck; the step that deals the last card switches to
// playing, whose observation is POPGym's constant (play, card 0's suit).

std::vector<OptionSpec> Autoencode::options() { return {difficulty_option("1, 2 or 3 decks")}; }

Autoencode::Autoencode(const EnvSettings& settings, uint64_t seed)
    : Autoencode(difficulty_of(settings), seed) {}

Autoencode::Autoencode(Difficulty difficulty, uint64_t seed)
    : CardGame("Autoencode", kSuits, kDeck * by_difficulty(difficulty, 1, 2, 3), 1,
               2 * kDeck * by_difficulty(difficulty, 1, 2, 3) - 1, seed) {}

std::vector<std::string> Autoencode::observation_names() const {
  auto out = std::vector<std::string>{"mode=play", "mode=watch"};
  for (auto& s : prefixed("suit=", kSuits)) out.push_back(s);
  return out;
}
std::vector<std::string> Autoencode::action_names() const { return prefixed("suit_", kSuits); }

std::vector<GroundTruthVariable> Autoencode::ground_truth_variables() const {
  return {{"target_suit", false}, {"playing", true}};
}
std::vector<double> Autoencode::ground_truth() const { return {double(target()), playing() ? 1.0 : 0.0}; }

int Autoencode::target() const {
  const int64_t t = steps();
  return playing() ? card(0, std::max<int64_t>(0, 2 * (cards() - 1) - t)) : card(0, t);
}

double Autoencode::reward(int action) const {
  if (!playing()) return 0.0;
  const double scale = 1.0 / static_cast<double>(cards());
  return action == target() ? scale : -scale;
}

void Autoencode::observe(float* observation) const {
  const int64_t t = steps();
  one_hot(observation, 2, playing() ? 0 : 1);
  one_hot(observation + 2, 4, t < cards() ? card(0, t) : 0);
}

}  // namespace exac::envs
