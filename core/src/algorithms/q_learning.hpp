// Watkins' Q-learning (q_learning.cpp), for the code that makes one directly (tests, benchmarks).
#pragma once

#include <string>

#include "xsq/core/agent.hpp"
#include "xsq/core/table_loop.hpp"

namespace xsq {

// Q(s,a) += alpha (y - Q(s,a)). Registered as "q".
class QLearning final : public Agent {
 public:
  using Agent::Agent;
  std::string algorithm() const override;
  // The registration's fused loop (AlgorithmSpec::train_tables): the update inlined in the loop.
  static bool train_tables(Agent& agent, TableLoop& loop);

 protected:
  void apply(const Transition& t) override;
};

}  // namespace xsq
