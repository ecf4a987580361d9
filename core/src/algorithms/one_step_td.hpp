// The base of the one-step TD rules on one table besides Q-learning (SARSA, Expected SARSA) and of
// their XSQ variants, which apply XSQ's propagation rule (XsqPropagator) with the base's own target
// y and td after the base's update; each rule and its variant are implemented and registered in
// one file (sarsa.cpp, expected_sarsa.cpp). Without a neighbour the variants do exactly what their
// bases do, so with a threshold no other pair reaches they equal them bit for bit.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "xsq/core/propagation.hpp"

namespace xsq {

// A one-step TD rule on one table: y = target_of(t), td = y - Q(s,a), Q(s,a) += alpha * td; with
// a propagator (the xsq_* variants), XSQ's propagation rule follows with that y and td.
class OneStepTdAgent : public PropagatingAgent {
 public:
  OneStepTdAgent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
                 EpsilonSchedule epsilon, std::string name, std::optional<XsqPropagator> propagator)
      : PropagatingAgent(num_states, num_actions, alpha, gamma, epsilon, std::move(propagator)),
        name_(std::move(name)) {}
  std::string algorithm() const override { return name_; }

 protected:
  // The rule's target, from the table as it is before the step.
  virtual double target_of(const Transition& t) const = 0;
  void apply(const Transition& t) override {
    const int32_t p = t.state * num_actions() + t.action;
    if (prop_) prop_->prepare(p, steps_, t.catastrophe);  // before the first write
    const double y = target_of(t);
    double* q = q_.data();
    const double td = y - q[p];
    q[p] += alpha_ * td;
    if (prop_) prop_->propagate(q, num_actions(), alpha_, t, y, td, observer_);
  }

 private:
  std::string name_;
};

}  // namespace xsq
