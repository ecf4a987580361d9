// Expected SARSA and XSQ-Expected-SARSA (expected_sarsa.cpp), for the code that makes one directly
// (tests).
#pragma once

#include <cstdint>

#include "one_step_td.hpp"

namespace xsq {

// sum_b pi(b | s') Q(s', b) for the epsilon-greedy policy of act() on the row q[0..n): every action
// has probability epsilon / n, and the greedy mass 1 - epsilon is spread uniformly over the m
// maximal actions (as act() breaks ties uniformly). The maximal actions share one value, so the
// sum is epsilon * mean(q) + (1 - epsilon) * max(q) whatever m is; that is what is computed.
double expected_value(const double* q, int32_t n, double epsilon);

// Expected SARSA (van Seijen et al. 2009): y = r (terminated) or r + gamma * expected_value of the
// row of s' at the agent's current epsilon (epsilon(), the value act() used for this step).
class ExpectedSarsa final : public OneStepTdAgent {
 public:
  using OneStepTdAgent::OneStepTdAgent;

 protected:
  double target_of(const Transition& t) const override;
};

}  // namespace xsq
