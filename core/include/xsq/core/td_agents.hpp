// One-step TD rules besides Q-learning (docs/algorithms.md): SARSA, Expected SARSA and Double
// Q-learning, each with an XSQ variant that applies XSQ's propagation rule (XsqPropagator) with
// the base's own target y and td after the base's update. Each base and its variant are
// implemented and registered in one file under core/src/algorithms/ (sarsa.cpp,
// expected_sarsa.cpp, double_q.cpp). Without a neighbour the variants do exactly what their bases
// do, so with a threshold no other pair reaches they equal them bit for bit.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/rng.hpp"
#include "xsq/core/similarity_agents.hpp"

namespace xsq {

// The keys an xsq_* variant reads besides the common ones: XSQ-Learning's (xsq.*, declared with
// it) and the similarity and neighbours.* keys.
const std::vector<std::string>& xsq_propagation_keys();

// sum_b pi(b | s') Q(s', b) for the epsilon-greedy policy of act() on the row q[0..n): every action
// has probability epsilon / n, and the greedy mass 1 - epsilon is spread uniformly over the m
// maximal actions (as act() breaks ties uniformly). The maximal actions share one value, so the
// sum is epsilon * mean(q) + (1 - epsilon) * max(q) whatever m is; that is what is computed.
double expected_value(const double* q, int32_t n, double epsilon);

// A one-step TD rule on one table: y = target_of(t), td = y - Q(s,a), Q(s,a) += alpha * td; with
// a propagator (the xsq_* variants), XSQ's propagation rule follows with that y and td.
class OneStepTdAgent : public PropagatingAgent {
 public:
  OneStepTdAgent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
                 EpsilonSchedule epsilon, std::string name,
                 std::optional<XsqPropagator> propagator);
  std::string algorithm() const override { return name_; }
  std::vector<std::pair<std::string, Value>> parameters() const override;
  // Null for a base.
  const XsqPropagator* propagator() const { return prop_ ? &*prop_ : nullptr; }
  void save_state(StateWriter& w) const override;
  void load_state(StateReader& r) override;
  const Similarity* similarity_used() const override {
    return prop_ ? &prop_->similarity() : nullptr;
  }

 protected:
  // The rule's target, from the table as it is before the step.
  virtual double target_of(const Transition& t) const = 0;
  void apply(const Transition& t) override;

 private:
  std::string name_;
  std::optional<XsqPropagator> prop_;
};

// SARSA (Rummery & Niranjan 1994): y = r (terminated) or r + gamma * Q(s', a'), a' the next
// action (Transition::next_action), also after a truncation, which bootstraps.
class Sarsa final : public OneStepTdAgent {
 public:
  using OneStepTdAgent::OneStepTdAgent;

 protected:
  double target_of(const Transition& t) const override;
};

// Expected SARSA (van Seijen et al. 2009): y = r (terminated) or r + gamma * expected_value of the
// row of s' at the agent's current epsilon (epsilon(), the value act() used for this step).
class ExpectedSarsa final : public OneStepTdAgent {
 public:
  using OneStepTdAgent::OneStepTdAgent;

 protected:
  double target_of(const Transition& t) const override;
};

// Double Q-learning (van Hasselt 2010): two tables; every step one draw of the agent's own stream
// (Rng seeded with derive_seed(seed, kDoubleQStream), `seed` the configuration key) chooses the
// table X to update (A or B, probability 1/2 each; the draw is taken on terminal steps too):
//   a* = argmax_b X(s', b)                 (ties: the lowest action index)
//   y  = r (terminated) or r + gamma * Y(s', a*),  Y the other table
//   X(s,a) += alpha * (y - X(s,a))
// The variant propagates to X with that y and td (an observer's old_q and new_q are X's values).
// q() is (A + B) / 2, refreshed for every entry a
// step changes: its greedy actions and ties are those of A + B (halving is exact), so act(),
// act_greedy() and the evaluation follow the sum. Writing q() changes the policy but not A or B.
class DoubleQLearning final : public PropagatingAgent {
 public:
  static constexpr uint64_t kDoubleQStream = 0x646f75626c65;  // "double"
  DoubleQLearning(int32_t num_states, int32_t num_actions, double alpha, double gamma,
                  EpsilonSchedule epsilon, int64_t seed, std::string name,
                  std::optional<XsqPropagator> propagator);
  std::string algorithm() const override { return name_; }
  std::vector<std::pair<std::string, Value>> parameters() const override;
  QTable& table_a() { return a_; }
  QTable& table_b() { return b_; }
  const QTable& table_a() const { return a_; }
  const QTable& table_b() const { return b_; }
  // Whether the last step updated A.
  bool last_updated_a() const { return last_a_; }
  // Recomputes q() from A and B (after writing them directly).
  void refresh_q() { q_ = 0.5 * (a_ + b_); }
  const XsqPropagator* propagator() const { return prop_ ? &*prop_ : nullptr; }
  void save_state(StateWriter& w) const override;
  void load_state(StateReader& r) override;
  const Similarity* similarity_used() const override {
    return prop_ ? &prop_->similarity() : nullptr;
  }

 protected:
  void apply(const Transition& t) override;

 private:
  std::string name_;
  int64_t seed_;
  Rng roles_;
  QTable a_, b_;
  bool last_a_ = false;
  std::optional<XsqPropagator> prop_;
};

}  // namespace xsq
