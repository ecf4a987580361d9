// Environment "cliffwalking" (docs/environments-toytext.md): Gymnasium's CliffWalking-v1 (Sutton
// and Barto's example 6.6) with its default is_slippery=False, plus a step limit.
//
// 4 x 12 cells; state id row * 12 + col, as Gymnasium's observation (all 48 cells are states, the
// cliff cells (3, 1..10) are never entered). Start (3, 0) = 36, goal (3, 11) = 47. Actions
// 0 = up, 1 = right, 2 = down, 3 = left; a move off the grid stays. Every step gives -1 except a
// step into the cliff, which gives -100 and returns the agent to the start (the episode goes on).
// A step into the goal ends the episode. Gymnasium has no step limit; ours is
// env.cliffwalking.max_steps (200, the grid world's).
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
  explicit CliffWalking(int32_t max_steps)
      : max_steps_(max_steps), xs_(kRows * kCols, 2), ms_(4, 2) {
    // The grid world's "unit" features at cell size 1: the cell centre over the larger side.
    const double side = kCols;
    for (int32_t s = 0; s < kRows * kCols; ++s) {
      xs_(s, 0) = (s / kCols + 0.5) / side;
      xs_(s, 1) = (s % kCols + 0.5) / side;
    }
    for (int32_t a = 0; a < 4; ++a) {
      ms_(a, 0) = kMoves[a].first;
      ms_(a, 1) = kMoves[a].second;
    }
  }
  int32_t num_states() const override { return kRows * kCols; }
  int32_t num_actions() const override { return 4; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& /*rng*/) override { return kStart; }
  StepResult step(int32_t state, int32_t action, Rng& /*rng*/) override {
    check_id(state, kRows * kCols, "cliffwalking: state");
    check_id(action, 4, "cliffwalking: action");
    return move(state, action);
  }
  const FiniteModel* model() const override { return this; }
  // An episode that never reaches the goal: truncated after max_steps steps of -1 (the cliff's
  // -100 is a penalty an agent learns to avoid, not the cost of failing).
  std::optional<double> failure_return() const override { return -1.0 * max_steps_; }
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
    const StepResult r = move(state, action);
    out.assign(1, {1.0, r.next_state, r.reward, r.terminated, r.catastrophe});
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
        {"env.cliffwalking.max_steps", VT::Int, int64_t{200},
         "episode truncation, >= 1 (Gymnasium has none)", Range::closed(1, 1000000)},
    },
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      return std::make_unique<CliffWalking>(
          static_cast<int32_t>(cfg.checked_int("env.cliffwalking.max_steps")));
    }})

}  // namespace xsq
