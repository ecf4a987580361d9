// Environment "frozenlake" (docs/environments-toytext.md): Gymnasium's FrozenLake-v1 (map 4x4) and
// FrozenLake8x8-v1 (map 8x8) with their default success_rate 1/3 and reward_schedule (1, 0, 0).
//
// State id row * side + col, as Gymnasium's observation (every cell is a state). Actions
// 0 = left, 1 = down, 2 = right, 3 = up (Gymnasium's ids); a move off the grid stays. Slippery
// (the default): the move taken is (a - 1) mod 4, a or (a + 1) mod 4 (the intended one or either
// perpendicular), 1/3 each, listed in that order as Gymnasium lists them. A step into the goal
// gives 1, any other step 0; holes and the goal end the episode (acting from one, which an
// episode never does, stays there with reward 0, terminated, as in Gymnasium's table). Episodes
// are truncated at the registered limit of Gymnasium's ids (100 for 4x4, 200 for 8x8) unless
// env.frozenlake.max_steps is > 0.
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {
namespace {

// Gymnasium's MAPS: S start, F frozen, H hole, G goal.
const std::vector<std::string> kMap4x4 = {"SFFF", "FHFH", "FFFH", "HFFG"};
const std::vector<std::string> kMap8x8 = {"SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
                                          "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"};
// (d_row, d_col) of actions left, down, right, up.
constexpr std::pair<int32_t, int32_t> kMoves[4] = {{0, -1}, {1, 0}, {0, 1}, {-1, 0}};

class FrozenLake final : public Environment, public FiniteModel {
 public:
  FrozenLake(const std::vector<std::string>& map, bool slippery, int32_t max_steps)
      : side_(static_cast<int32_t>(map.size())),
        slippery_(slippery),
        max_steps_(max_steps),
        xs_(side_ * side_, 2),
        ms_(4, 2) {
    for (const auto& row : map) cells_ += row;
    start_ = static_cast<int32_t>(cells_.find('S'));
    // The grid world's "unit" features at cell size 1: the cell centre over the side.
    for (int32_t s = 0; s < side_ * side_; ++s) {
      xs_(s, 0) = (s / side_ + 0.5) / side_;
      xs_(s, 1) = (s % side_ + 0.5) / side_;
    }
    // The grid world's "vector" features: the expected displacement of the move, walls ignored.
    // Slippery, the two perpendicular moves cancel: a third of the intended move.
    const double scale = slippery ? 1.0 / 3.0 : 1.0;
    for (int32_t a = 0; a < 4; ++a) {
      ms_(a, 0) = scale * kMoves[a].first;
      ms_(a, 1) = scale * kMoves[a].second;
    }
  }
  int32_t num_states() const override { return side_ * side_; }
  int32_t num_actions() const override { return 4; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& /*rng*/) override { return start_; }
  StepResult step(int32_t state, int32_t action, Rng& rng) override {
    check_id(state, num_states(), "frozenlake: state");
    check_id(action, 4, "frozenlake: action");
    if (is_terminal(state)) return {state, 0.0, true};
    if (!slippery_) return move(state, action);
    // k = 0, 1, 2: (a - 1) mod 4, a, (a + 1) mod 4, each 1/3.
    const auto k = static_cast<int32_t>(rng.bounded(3));
    return move(state, (action + 3 + k) % 4);
  }
  const FiniteModel* model() const override { return this; }
  // An episode that never reaches the goal (falls in a hole or is truncated) returns 0.
  std::optional<double> failure_return() const override { return 0.0; }
  std::vector<std::string> layout() const override {
    std::vector<std::string> rows;
    for (int32_t r = 0; r < side_; ++r)
      rows.push_back(cells_.substr(static_cast<size_t>(r * side_), static_cast<size_t>(side_)));
    return rows;
  }
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    check_id(state, num_states(), "frozenlake: state");
    return std::pair<int32_t, int32_t>{state / side_, state % side_};
  }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override {
    check_id(state, num_states(), "frozenlake: state");
    check_id(action, 4, "frozenlake: action");
    out.clear();
    if (is_terminal(state)) {
      out.push_back({1.0, state, 0.0, true});
      return;
    }
    if (!slippery_) {
      const StepResult r = move(state, action);
      out.push_back({1.0, r.next_state, r.reward, r.terminated, r.catastrophe});
      return;
    }
    for (int32_t k = 0; k < 3; ++k) {
      const StepResult r = move(state, (action + 3 + k) % 4);
      out.push_back({1.0 / 3.0, r.next_state, r.reward, r.terminated, r.catastrophe});
    }
  }
  std::vector<StartState> start_distribution() const override { return {{start_, 1.0}}; }
  bool is_terminal(int32_t state) const override {
    const char c = cells_[static_cast<size_t>(state)];
    return c == 'H' || c == 'G';
  }

 private:
  StepResult move(int32_t state, int32_t action) const {
    int32_t r = state / side_ + kMoves[action].first;
    int32_t c = state % side_ + kMoves[action].second;
    r = r < 0 ? 0 : (r >= side_ ? side_ - 1 : r);
    c = c < 0 ? 0 : (c >= side_ ? side_ - 1 : c);
    const int32_t next = r * side_ + c;
    const char cell = cells_[static_cast<size_t>(next)];
    // A step into a hole is a catastrophe.
    return {next, cell == 'G' ? 1.0 : 0.0, cell == 'G' || cell == 'H', cell == 'H'};
  }

  int32_t side_;
  bool slippery_;
  int32_t max_steps_;
  std::string cells_;  // row-major
  int32_t start_ = 0;
  Matrix xs_, ms_;
};

using VT = ValueType;

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "frozenlake",
    "Gymnasium's FrozenLake-v1 / FrozenLake8x8-v1: reach the goal over the ice, holes end it",
    "env.frozenlake.",
    {
        {"env.frozenlake.map",
         VT::String,
         std::string("4x4"),
         "Gymnasium's map: 4x4 or 8x8",
         std::nullopt,
         {"4x4", "8x8"}},
        {"env.frozenlake.slippery", VT::Bool, true,
         "the move is the intended one or either perpendicular one, 1/3 each"},
        {"env.frozenlake.max_steps", VT::Int, int64_t{0},
         "episode truncation; 0: the map's (100 for 4x4, 200 for 8x8)", Range::closed(0, 1000000)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      const bool big = cfg.checked_string("env.frozenlake.map") == "8x8";
      auto steps = static_cast<int32_t>(cfg.checked_int("env.frozenlake.max_steps"));
      if (steps == 0) steps = big ? 200 : 100;
      return std::make_unique<FrozenLake>(big ? kMap8x8 : kMap4x4,
                                          cfg.get_bool("env.frozenlake.slippery"), steps);
    }})

}  // namespace xsq
