#include "xsq/core/environment.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

std::optional<std::pair<int32_t, int32_t>> Environment::layout_cell(int32_t state) const {
  check_id(state, num_states(), "state");
  return std::nullopt;
}

std::vector<std::string> Environment::layout_of(int32_t state) const {
  std::vector<std::string> rows = layout();
  const auto cell = layout_cell(state);  // checks the state id
  if (cell && cell->first >= 0 && static_cast<size_t>(cell->first) < rows.size()) {
    std::string& row = rows[static_cast<size_t>(cell->first)];
    if (cell->second >= 0 && static_cast<size_t>(cell->second) < row.size())
      row[static_cast<size_t>(cell->second)] = '@';
  }
  return rows;
}

std::optional<int32_t> Environment::layout_state(int32_t row, int32_t col) const {
  if (!one_state_per_cell()) return std::nullopt;
  const std::vector<std::string> rows = layout();
  const int32_t height = static_cast<int32_t>(rows.size());
  const int32_t width = rows.empty() ? 0 : static_cast<int32_t>(rows[0].size());
  if (row < 0 || row >= height || col < 0 || col >= width)
    fail(ErrorCode::OutOfRange, "cell (row " + std::to_string(row) + ", col " +
                                    std::to_string(col) + ") is off the " + std::to_string(height) +
                                    " x " + std::to_string(width) + " layout");
  for (int32_t s = 0; s < num_states(); ++s)
    if (layout_cell(s) == std::make_pair(row, col)) return s;
  return -1;
}

std::optional<double> Environment::failure_return() const {
  const FiniteModel* m = model();
  if (m == nullptr || max_steps() <= 0) return std::nullopt;
  double lowest = 0.0;
  std::vector<Outcome> out;
  for (int32_t s = 0; s < num_states(); ++s) {
    if (m->is_terminal(s)) continue;
    for (int32_t a = 0; a < num_actions(); ++a) {
      m->outcomes(s, a, out);
      for (const auto& t : out) lowest = std::min(lowest, t.reward);
    }
  }
  return lowest * max_steps();
}

std::unique_ptr<Environment> Environment::clone() const {
  fail(ErrorCode::State, "this environment cannot be cloned (it is not stateful: share it)");
}

void Environment::load_state(int32_t /*state*/, const std::vector<double>& values) {
  if (!values.empty())
    fail(ErrorCode::InvalidArgument,
         "environment state: " + std::to_string(values.size()) +
             " values given to an environment that keeps no episode state (0 expected)");
}

CallbackEnvironment::CallbackEnvironment(Matrix state_features, Matrix action_features,
                                         int32_t max_steps, ResetFn reset, StepFn step)
    : xs_(std::move(state_features)),
      ms_(std::move(action_features)),
      max_steps_(max_steps),
      reset_(std::move(reset)),
      step_(std::move(step)) {
  if (xs_.rows() < 1) fail(ErrorCode::OutOfRange, "num_states must be >= 1");
  if (ms_.rows() < 1) fail(ErrorCode::OutOfRange, "num_actions must be >= 1");
  if (max_steps_ < 0) fail(ErrorCode::OutOfRange, "max_steps must be >= 0 (0 = no truncation)");
  if (!xs_.allFinite()) fail(ErrorCode::Numeric, "state_features contain a NaN or infinity");
  if (!ms_.allFinite()) fail(ErrorCode::Numeric, "action_features contain a NaN or infinity");
  if (!reset_) fail(ErrorCode::NullArgument, "reset callback is empty");
  if (!step_) fail(ErrorCode::NullArgument, "step callback is empty");
}

int32_t CallbackEnvironment::reset(Rng& rng) {
  const int32_t s = reset_(rng);
  if (s < 0 || s >= num_states())
    fail(ErrorCode::Callback, "reset callback returned state " + std::to_string(s) +
                                  ", outside [0, " + std::to_string(num_states()) + ")");
  return s;
}

StepResult CallbackEnvironment::step(int32_t state, int32_t action, Rng& rng) {
  const StepResult r = step_(state, action, rng);
  if (r.next_state < 0 || r.next_state >= num_states())
    fail(ErrorCode::Callback, "step callback returned next state " + std::to_string(r.next_state) +
                                  ", outside [0, " + std::to_string(num_states()) + ")");
  if (!std::isfinite(r.reward))
    fail(ErrorCode::Callback, "step callback returned a non-finite reward for state " +
                                  std::to_string(state) + ", action " + std::to_string(action));
  return r;
}

int32_t Episode::reset(Rng& rng) {
  active_ = false;
  state_ = env_->reset(rng);
  steps_ = 0;
  active_ = true;
  return state_;
}

void Episode::resume(int32_t state, int32_t steps, const std::string& what) {
  check_id(state, env_->num_states(), (what + " state").c_str());
  if (steps < 0 || (env_->max_steps() > 0 && steps >= env_->max_steps()))
    fail(ErrorCode::OutOfRange,
         what + " step count " + std::to_string(steps) + " is outside [0, " +
             (env_->max_steps() > 0 ? std::to_string(env_->max_steps()) : std::string("inf")) +
             ")");
  state_ = state;
  steps_ = steps;
  active_ = true;
}

Episode::Outcome Episode::step(int32_t action, Rng& rng) {
  if (!active_)
    fail(ErrorCode::State, "the episode has ended or was never reset: call reset first");
  check_id(action, env_->num_actions(), "action");
  const StepResult r = env_->step(state_, action, rng);
  state_ = r.next_state;
  ++steps_;
  const bool truncated = !r.terminated && env_->max_steps() > 0 && steps_ >= env_->max_steps();
  if (r.terminated || truncated) active_ = false;
  return {state_, r.reward, r.terminated, truncated, r.catastrophe};
}

}  // namespace xsq
