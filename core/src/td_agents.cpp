// The one-step TD agents of td_agents.hpp; their algorithms are registered in
// core/src/algorithms/sarsa.cpp, expected_sarsa.cpp and double_q.cpp.
#include "xsq/core/td_agents.hpp"

#include <utility>

#include "xsq/core/checkpoint.hpp"

namespace xsq {

double expected_value(const double* q, int32_t n, double epsilon) {
  double best = q[0], sum = 0.0;
  for (int32_t i = 0; i < n; ++i) {
    sum += q[i];
    if (q[i] > best) best = q[i];
  }
  return epsilon * (sum / static_cast<double>(n)) + (1.0 - epsilon) * best;
}

OneStepTdAgent::OneStepTdAgent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
                               EpsilonSchedule epsilon, std::string name,
                               std::optional<XsqPropagator> propagator)
    : PropagatingAgent(num_states, num_actions, alpha, gamma, epsilon),
      name_(std::move(name)),
      prop_(std::move(propagator)) {}

std::vector<std::pair<std::string, Value>> OneStepTdAgent::parameters() const {
  auto p = Agent::parameters();
  if (prop_) prop_->append_parameters(p);
  return p;
}

void OneStepTdAgent::save_state(StateWriter& w) const {
  PropagatingAgent::save_state(w);
  if (prop_) prop_->save_state(w);
}

void OneStepTdAgent::load_state(StateReader& r) {
  PropagatingAgent::load_state(r);
  if (prop_) prop_->load_state(r);
}

void OneStepTdAgent::apply(const Transition& t) {
  const int32_t p = t.state * num_actions() + t.action;
  if (prop_) prop_->prepare(p, steps_);  // before the first write
  const double y = target_of(t);
  double* q = q_.data();
  const double td = y - q[p];
  q[p] += alpha_ * td;
  if (prop_) prop_->propagate(q, num_actions(), alpha_, t, y, td, observer_);
}

}  // namespace xsq
