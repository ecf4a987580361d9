// PropagatingAgent (propagation.hpp): the plumbing of an agent's propagator, once for every
// algorithm that has one.
#include "xsq/core/propagation.hpp"

#include <utility>

#include "xsq/core/checkpoint.hpp"

namespace xsq {

PropagatingAgent::PropagatingAgent(int32_t num_states, int32_t num_actions, double alpha,
                                   double gamma, EpsilonSchedule epsilon,
                                   std::optional<XsqPropagator> propagator)
    : Agent(num_states, num_actions, alpha, gamma, epsilon), prop_(std::move(propagator)) {}

std::vector<std::pair<std::string, Value>> PropagatingAgent::parameters() const {
  auto p = Agent::parameters();
  own_parameters(p);
  if (prop_) prop_->append_parameters(p);
  return p;
}

void PropagatingAgent::save_state(StateWriter& w) const {
  Agent::save_state(w);
  save_own_state(w);
  if (prop_) prop_->save_state(w);
}

void PropagatingAgent::load_state(StateReader& r) {
  Agent::load_state(r);
  load_own_state(r);
  if (prop_) prop_->load_state(r);
}

}  // namespace xsq
