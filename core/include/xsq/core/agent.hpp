// Agents (docs/algorithms.md). Every agent owns a Q-table and an epsilon schedule; act() draws from
// the caller's Rng, update() applies one learning step.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/qtable.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

class StateWriter;  // checkpoint.hpp
class StateReader;

struct Transition {
  int32_t state;
  int32_t action;
  double reward;
  int32_t next_state;
  bool terminated;  // a truncation is not a termination: it bootstraps
  // The action chosen in next_state by the behaviour policy before this update (SARSA order), -1
  // when not given. Off-policy algorithms ignore it; an algorithm whose AlgorithmSpec declares
  // needs_next_action requires it unless `terminated`.
  int32_t next_action = -1;
  // Whether next_action was a greedy action of the table as it was when it was chosen.
  bool next_greedy = false;
  // The step was a catastrophe (StepResult::catastrophe): only the safe propagation rule reads it
  // (xsq.propagation.safe, docs/algorithms.md); every other update ignores it.
  bool catastrophe = false;
};

// epsilon(t) for t learning steps taken. The members start at the defaults of the epsilon.* keys.
struct EpsilonSchedule {
  enum class Kind { Constant, Linear };
  // The values of epsilon.schedule: "linear", "constant".
  static const std::vector<std::pair<std::string, Kind>>& kinds();
  // Error(InvalidArgument) naming epsilon.schedule and its choices.
  static Kind parse_kind(const std::string& text);
  Kind kind = parse_kind(key_default_string("epsilon.schedule"));
  double start = key_default_double("epsilon.start");
  double end = key_default_double("epsilon.end");
  int64_t steps = key_default_int("epsilon.steps");
  double at(int64_t t) const {
    if (kind == Kind::Constant || t >= steps || steps <= 0)
      return kind == Kind::Constant ? start : end;
    const double f = static_cast<double>(t) / static_cast<double>(steps);
    return start + (end - start) * f;
  }
};

// Index of a maximal entry of q[0..n), ties broken uniformly at random (one rng draw when there is
// more than one maximal entry, none otherwise). Inline, as the two below: called on every step.
inline int32_t argmax_random_tie(const double* q, int32_t n, Rng& rng) {
  double best = q[0];
  int32_t count = 1;
  for (int32_t i = 1; i < n; ++i) {
    if (q[i] > best) {
      best = q[i];
      count = 1;
    } else if (q[i] == best) {
      ++count;
    }
  }
  if (count == 1) {
    for (int32_t i = 0; i < n; ++i)
      if (q[i] == best) return i;
  }
  auto pick = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(count)));
  for (int32_t i = 0; i < n; ++i) {
    if (q[i] == best && pick-- == 0) return i;
  }
  return 0;  // unreachable
}
// Epsilon-greedy: one uniform draw; below epsilon a uniform random action, else argmax_random_tie.
// epsilon == 0 takes no exploration draw.
inline int32_t epsilon_greedy(const double* q, int32_t n, double epsilon, Rng& rng) {
  if (epsilon > 0.0 && rng.uniform() < epsilon)
    return static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(n)));
  return argmax_random_tie(q, n, rng);
}
// max_b q[b] over q[0..n), n >= 1 (a plain loop: the same value as Eigen's maxCoeff).
inline double max_value(const double* q, int32_t n) {
  double m = q[0];
  for (int32_t b = 1; b < n; ++b) m = q[b] > m ? q[b] : m;
  return m;
}

class Agent {
 public:
  Agent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
        EpsilonSchedule epsilon);
  virtual ~Agent() = default;
  virtual std::string algorithm() const = 0;
  // Whether update() needs Transition::next_action (an on-policy rule); train() then chooses a'
  // before the update. False unless the algorithm's class says otherwise (make_agent checks that
  // it agrees with the registration's AlgorithmSpec::needs_next_action).
  virtual bool needs_next_action() const { return false; }

  // Validates the transition (ids in range, next_action -1 or in range, finite reward:
  // Error(OutOfRange/Numeric); next_action -1 on a non-terminal step of an algorithm that needs it:
  // Error(InvalidArgument)), applies the algorithm's update and counts one learning step.
  // A finite reward can still overflow (1.7e308 + 0.99 * 1.7e308 = inf, then inf - inf = NaN):
  // when a value of row s of the Q-table (or of a table of tables_written, double_q's A and B)
  // is not finite after the update, the rows are put back as they were, the step is not counted
  // and Error(Numeric) "update of state s, action a (reward r): a new Q-value is not finite ..."
  // is thrown (XSQ_ERR_NUMERIC). The random draws the step made (double_q's role) stay drawn.
  // Values that a similarity propagates to other states' rows are not checked here (the runner
  // refuses a run whose curve is not finite, xsq-experiment).
  void update(const Transition& t);

  // Epsilon-greedy at the current schedule value.
  int32_t act(int32_t state, Rng& rng) const;
  int32_t act_greedy(int32_t state, Rng& rng) const;
  double epsilon() const { return epsilon_.at(steps_); }
  int64_t steps() const { return steps_; }

  QTable& q() { return q_; }
  const QTable& q() const { return q_; }
  int32_t num_states() const { return static_cast<int32_t>(q_.rows()); }
  int32_t num_actions() const { return static_cast<int32_t>(q_.cols()); }
  double alpha() const { return alpha_; }
  double gamma() const { return gamma_; }
  const EpsilonSchedule& epsilon_schedule() const { return epsilon_; }
  // The values this agent uses for the keys it reads, from its members, by key: alpha, gamma and
  // epsilon.* here, and each algorithm's own keys (the similarity and similarity.params keys
  // excepted: they are resolved by the factory). What the defaults test compares with the schema.
  virtual std::vector<std::pair<std::string, Value>> parameters() const;

  // y = r (terminated) or r + gamma max_b Q(s', b), from the table before this step.
  double target(const Transition& t) const {
    if (t.terminated) return t.reward;
    return t.reward + gamma_ * max_value(q_.row(t.next_state).data(), num_actions());
  }

  // Checkpoints (checkpoint.hpp): the state that the configuration and the environment do not
  // determine, everything a future step reads (the step count and Q-table here; each algorithm
  // adds its tables, random streams and threshold state). load_state reads what save_state wrote
  // into an agent made by make_agent from the same configuration and environment; a derived agent
  // calls its base's first. Caches (neighbourhoods, similarity rows) are not state: they give the
  // same values whether or not they are filled.
  virtual void save_state(StateWriter& w) const;
  virtual void load_state(StateReader& r);
  // The similarity function the agent calls, or nullptr (the algorithms that use none).
  virtual const Similarity* similarity_used() const { return nullptr; }

 protected:
  virtual void apply(const Transition& t) = 0;
  // The tables besides q_ whose row s an update writes (double_q: A and B), added to `out`.
  virtual void tables_written(std::vector<QTable*>& out) { (void)out; }
  friend class TableLoop;  // train()'s loop over a model's tables steps and counts (table_loop.hpp)
  QTable q_;
  double alpha_;
  double gamma_;
  EpsilonSchedule epsilon_;
  int64_t steps_ = 0;

 private:
  int8_t needs_next_ = -1;            // needs_next_action(), once known
  std::vector<QTable*> step_tables_;  // update(): the tables it checks, and
  std::vector<double> undo_;          // their rows s from before the step
};

// The names make_agent() knows, in documentation order: the registered algorithms by section, then
// by name (algorithm_registry.hpp).
const std::vector<std::string>& agent_algorithms();

// Reads the epsilon.* keys of `cfg`, validating them against their ranges and choices (Error
// naming the key).
EpsilonSchedule epsilon_from_config(const Config& cfg);

// Creates an agent by algorithm name ("q", ...) for `env` from `cfg`, through the algorithm's
// registered factory. Throws Error(UnknownName) "unknown algorithm 'x' (expected one of: ...)",
// or Error naming a bad key. `similarities` resolves the `similarity` key for the algorithms that
// need one; it may be empty for those that do not.
std::unique_ptr<Agent> make_agent(const std::string& algorithm, const Environment& env,
                                  const Config& cfg, const SimilarityFactory& similarities = {});

}  // namespace xsq
