// Environment "cliffwalking" (docs/environments-toytext.md): Gymnasium's CliffWalking-v1 (Sutton
// and Barto's example 6.6; slippery: CliffWalkingSlippery-v1), plus a step limit.
//
// 4 x 12 cells; state id row * 12 + col, as Gymnasium's observation (all 48 cells are states, the
// cliff cells (3, 1..10) are never entered). Start (3, 0) = 36, goal (3, 11) = 47. Actions
// 0 = up, 1 = right, 2 = down, 3 = left; a move off the grid stays. Every step gives -1 except a
// step into the cliff, which gives -100 and returns the agent to the start (the episode goes on).
// A step into the goal ends the episode. Slippery (env.cliffwalking.slippery, Gymnasium's
// is_slippery): the move taken is (a - 1) mod 4, a or (a + 1) mod 4, 1/3 each, listed in that
// order as Gymnasium lists them. Gymnasium has no step limit; ours is env.cliffwalking.max_steps
// (200, the grid world's; 0: none).
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {
namespace {

constexpr int32_t kRows = 4;
constexpr int32_t kCols = 12;
constexpr int32_t kStart = 3 * kCols + 0;
constexpr int32_t kGoal = 3 * kCols + 11;
// (d_row, d_col) of actions up, right, down, left.
constexpr std::pair<int32_t, int32_t> kMoves[4] = {{-1, 0}, {0, 1}, {1, 0}, {0, -1}};

bool is_cliff(int32_t r, int32_t c) {
  return r == kRows - 1 && c >= 1 && c <= kCols - 2;
}

class CliffWalking final : public Environment, public FiniteModel {
 public:
  CliffWalking(bool slippery, int32_t max_steps)
      : slippery_(slippery), max_steps_(max_steps), xs_(kRows * kCols, 2), ms_(4, 2) {
    // The grid world's "unit" features at cell size 1: the cell centre over the larger side.
    const double side = kCols;
    for (int32_t s = 0; s < kRows * kCols; ++s) {
      const int32_t row = s / kCols, col = s % kCols;
      xs_(s, 0) = (row + 0.5) / side;
      xs_(s, 1) = (col + 0.5) / side;
    }
    // The expected displacement: slippery, the two perpendicular moves cancel (a third of the
    // intended move).
    const double scale = slippery ? 1.0 / 3.0 : 1.0;
    for (int32_t a = 0; a < 4; ++a) {
      ms_(a, 0) = scale * kMoves[a].first;
      ms_(a, 1) = scale * kMoves[a].second;
    }
  }
  int32_t num_states() const override { return kRows * kCols; }
  int32_t num_actions() const override { return 4; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& /*rng*/) override { return kStart; }
  StepResult step(int32_t state, int32_t action, Rng& rng) override {
    check_id(state, kRows * kCols, "cliffwalking: state");
    check_id(action, 4, "cliffwalking: action");
    if (!slippery_) return move(state, action);
    // k = 0, 1, 2: (a - 1) mod 4, a, (a + 1) mod 4, each 1/3.
    const auto k = static_cast<int32_t>(rng.bounded(3));
    return move(state, (action + 3 + k) % 4);
  }
  const FiniteModel* model() const override { return this; }
  // An episode that never reaches the goal: truncated after max_steps steps of -1 (the cliff's
  // -100 is a penalty an agent learns to avoid, not the cost of failing). None without a step
  // limit (max_steps 0: no episode is truncated, so no run counts as failed).
  std::optional<double> failure_return() const override {
    if (max_steps_ <= 0) return std::nullopt;
    return -1.0 * max_steps_;
  }
  std::vector<std::string> layout() const override {
    std::vector<std::string> rows(kRows, std::string(kCols, '.'));
    for (int32_t c = 1; c <= kCols - 2; ++c) rows[kRows - 1][static_cast<size_t>(c)] = 'C';
    rows[kRows - 1][0] = 'S';
    rows[kRows - 1][kCols - 1] = 'G';
    return rows;
  }
  std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const override {
    check_id(state, kRows * kCols, "cliffwalking: state");
    return std::pair<int32_t, int32_t>{state / kCols, state % kCols};
  }
  void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const override {
    check_id(state, kRows * kCols, "cliffwalking: state");
    check_id(action, 4, "cliffwalking: action");
    out.clear();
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
  std::vector<StartState> start_distribution() const override { return {{kStart, 1.0}}; }
  bool is_terminal(int32_t state) const override { return state == kGoal; }

 private:
  // Deterministic; computed from any cell (the goal and the cliff cells included), as Gymnasium's
  // transition table is.
  static StepResult move(int32_t state, int32_t action) {
    int32_t r = state / kCols + kMoves[action].first;
    int32_t c = state % kCols + kMoves[action].second;
    r = r < 0 ? 0 : (r >= kRows ? kRows - 1 : r);
    c = c < 0 ? 0 : (c >= kCols ? kCols - 1 : c);
    if (is_cliff(r, c)) return {kStart, -100.0, false, true};  // a catastrophe
    const int32_t next = r * kCols + c;
    return {next, -1.0, next == kGoal};
  }

  bool slippery_;
  int32_t max_steps_;
  Matrix xs_, ms_;
};

using VT = ValueType;

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "cliffwalking",
    "Gymnasium's CliffWalking-v1: 4 x 12, -1 a step, the cliff -100 and back to the start",
    "env.cliffwalking.",
    {
        {"env.cliffwalking.slippery", VT::Bool, false,
         "the move is the intended one or either perpendicular one, 1/3 each (Gymnasium's "
         "is_slippery, CliffWalkingSlippery-v1)"},
        {"env.cliffwalking.max_steps", VT::Int, int64_t{200},
         "episode truncation; 0: none, as Gymnasium (then the runner and greedy evaluation, "
         "which need a limit, refuse it)",
         Range::closed(0, 1000000)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      return std::make_unique<CliffWalking>(
          cfg.get_bool("env.cliffwalking.slippery"),
          static_cast<int32_t>(cfg.checked_int("env.cliffwalking.max_steps")));
    }})

}  // namespace xsq
