// SARSA and XSQ-SARSA (sarsa.cpp), for the code that makes one directly (tests).
#pragma once

#include "one_step_td.hpp"

namespace xsq {

// SARSA (Rummery & Niranjan 1994): y = r (terminated) or r + gamma * Q(s', a'), a' the next
// action (Transition::next_action), also after a truncation, which bootstraps. On-policy.
class Sarsa final : public OneStepTdAgent {
 public:
  using OneStepTdAgent::OneStepTdAgent;
  bool needs_next_action() const override { return true; }

 protected:
  double target_of(const Transition& t) const override;
};

}  // namespace xsq
