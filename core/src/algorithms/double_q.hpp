// Double Q-learning and XSQ-Double-Q (double_q.cpp), for the code that makes one directly (tests).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/propagation.hpp"
#include "xsq/core/rng.hpp"

namespace xsq {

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
  QTable& table_a() { return a_; }
  QTable& table_b() { return b_; }
  const QTable& table_a() const { return a_; }
  const QTable& table_b() const { return b_; }
  // Whether the last step updated A.
  bool last_updated_a() const { return last_a_; }
  // Recomputes q() from A and B (after writing them directly).
  void refresh_q() { q_ = 0.5 * (a_ + b_); }

 protected:
  void apply(const Transition& t) override;
  void tables_written(std::vector<QTable*>& out) override {
    out.push_back(&a_);
    out.push_back(&b_);
  }
  void own_parameters(std::vector<std::pair<std::string, Value>>& out) const override;
  // Tables A and B, the role stream and the last role.
  void save_own_state(StateWriter& w) const override;
  void load_own_state(StateReader& r) override;

 private:
  std::string name_;
  int64_t seed_;
  Rng roles_;
  QTable a_, b_;
  bool last_a_ = false;
};

}  // namespace xsq
