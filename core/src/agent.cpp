#include "xsq/core/agent.hpp"

#include "xsq/core/memory.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "xsq/core/checkpoint.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

Agent::Agent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
             EpsilonSchedule epsilon)
    : alpha_(alpha), gamma_(gamma), epsilon_(epsilon) {
  if (num_states < 1) fail(ErrorCode::OutOfRange, "the environment has no states");
  if (num_actions < 1) fail(ErrorCode::OutOfRange, "the environment has no actions");
  q_.resize(num_states, num_actions);
  advise_huge_pages(q_.data(), static_cast<size_t>(q_.size()) * sizeof(double));  // before writing
  q_.setZero();
}

std::vector<std::pair<std::string, Value>> Agent::parameters() const {
  return {{"alpha", alpha_},
          {"gamma", gamma_},
          {"epsilon.schedule", std::string(choice_name(EpsilonSchedule::kinds(), epsilon_.kind))},
          {"epsilon.start", epsilon_.start},
          {"epsilon.end", epsilon_.end},
          {"epsilon.steps", epsilon_.steps}};
}

namespace {

// "1.7e+308": %.15g, %.17g when that does not read back.
std::string short_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

void Agent::update(const Transition& t) {
  check_id(t.state, num_states(), "state");
  check_id(t.next_state, num_states(), "next_state");
  check_id(t.action, num_actions(), "action");
  if (t.next_action != -1) check_id(t.next_action, num_actions(), "next_action");
  if (!std::isfinite(t.reward)) fail(ErrorCode::Numeric, "reward is not finite");
  if (t.next_action == -1 && !t.terminated) {
    if (needs_next_ < 0) needs_next_ = needs_next_action() ? 1 : 0;
    if (needs_next_ == 1)
      fail(ErrorCode::InvalidArgument, "algorithm '" + algorithm() +
                                           "' needs the next action (next_action) of a transition "
                                           "that is not terminal");
  }
  // The rows of state s of every table the step writes, to put back when a value it computed is
  // not finite (a finite reward can overflow the target: 1.7e308 + 0.99 * 1.7e308 = inf).
  const int32_t n = num_actions();
  step_tables_.clear();
  step_tables_.push_back(&q_);
  tables_written(step_tables_);
  undo_.clear();
  for (const QTable* m : step_tables_) {
    const double* row = m->data() + static_cast<ptrdiff_t>(t.state) * n;
    undo_.insert(undo_.end(), row, row + n);
  }
  apply(t);
  bool finite = true;
  for (const QTable* m : step_tables_) {
    const double* row = m->data() + static_cast<ptrdiff_t>(t.state) * n;
    for (int32_t b = 0; b < n; ++b) finite = finite && std::isfinite(row[b]);
  }
  if (!finite) {
    for (size_t k = 0; k < step_tables_.size(); ++k)
      std::copy(undo_.begin() + static_cast<ptrdiff_t>(k) * n,
                undo_.begin() + static_cast<ptrdiff_t>(k + 1) * n,
                step_tables_[k]->data() + static_cast<ptrdiff_t>(t.state) * n);
    fail(ErrorCode::Numeric,
         "update of state " + std::to_string(t.state) + ", action " + std::to_string(t.action) +
             " (reward " + short_number(t.reward) +
             "): a new Q-value is not finite (the target overflowed: the reward or the Q-values "
             "are too large for doubles); the table keeps its values from before the step, "
             "which is not counted");
  }
  ++steps_;
}

int32_t Agent::act(int32_t state, Rng& rng) const {
  check_id(state, num_states(), "state");
  return epsilon_greedy(q_.row(state).data(), num_actions(), epsilon(), rng);
}

int32_t Agent::act_greedy(int32_t state, Rng& rng) const {
  check_id(state, num_states(), "state");
  return argmax_random_tie(q_.row(state).data(), num_actions(), rng);
}

void Agent::save_state(StateWriter& w) const {
  w.i64(steps_);
  w.table(q_, "Q-table");
}

void Agent::load_state(StateReader& r) {
  steps_ = r.i64_in("steps", 0, std::numeric_limits<int64_t>::max());
  r.table(q_, "Q-table");
}

const std::vector<std::pair<std::string, EpsilonSchedule::Kind>>& EpsilonSchedule::kinds() {
  static const std::vector<std::pair<std::string, Kind>> table = {{"linear", Kind::Linear},
                                                                  {"constant", Kind::Constant}};
  return table;
}

EpsilonSchedule::Kind EpsilonSchedule::parse_kind(const std::string& text) {
  return parse_choice(key_choice_what("epsilon.schedule"), text, kinds());
}

EpsilonSchedule epsilon_from_config(const Config& cfg) {
  EpsilonSchedule e;
  e.kind = EpsilonSchedule::parse_kind(cfg.get_string("epsilon.schedule"));
  e.start = cfg.checked_double("epsilon.start");
  e.end = cfg.checked_double("epsilon.end");
  e.steps = cfg.checked_int("epsilon.steps");
  return e;
}

// The keys every agent reads (alpha, gamma and the epsilon schedule: make_agent, before the
// algorithm's factory; seed: the C ABI's agent handle, for xsq_agent_act, and double_q's role
// draws).
XSQ_REGISTER_KEYS(
    100,
    {
        {"alpha", ValueType::Double, 0.1, "learning rate, in (0, 1]", Range::open_closed(0, 1)},
        {"gamma", ValueType::Double, 0.99, "discount factor, in [0, 1]", Range::closed(0, 1)},
        {"epsilon.schedule", ValueType::String, std::string("linear"),
         "exploration schedule: linear or constant", std::nullopt,
         choice_names(EpsilonSchedule::kinds())},
        {"epsilon.start", ValueType::Double, 1.0,
         "epsilon at step 0 (the constant value for 'constant')", Range::closed(0, 1)},
        {"epsilon.end", ValueType::Double, 0.25, "epsilon after epsilon.steps steps (linear)",
         Range::closed(0, 1)},
        {"epsilon.steps", ValueType::Int, int64_t{50000}, "steps of the linear decay, >= 0",
         Range::at_least(0)},
        {"seed", ValueType::Int, int64_t{0},
         "seed of the agent's own random stream (xsq_agent_act; double_q's roles), 0 .. 2^64-1"},
    })

}  // namespace xsq
