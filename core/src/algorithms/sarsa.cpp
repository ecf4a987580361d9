// SARSA (Rummery & Niranjan 1994) and XSQ-SARSA, docs/algorithms.md: y = r (terminated) or
// r + gamma * Q(s', a'), a' the action taken next; Q(s,a) += alpha * (y - Q(s,a)); XSQ-SARSA then
// applies XSQ's propagation rule with that y and td.
#include "sarsa.hpp"

#include "xsq/core/algorithm_registry.hpp"

namespace xsq {

double Sarsa::target_of(const Transition& t) const {
  if (t.terminated) return t.reward;
  return t.reward + gamma_ * q_(t.next_state, t.next_action);
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/"sarsa",
    /*display_name=*/"SARSA",
    /*doc=*/"SARSA: Q(s,a) += alpha * (r + gamma * Q(s',a') - Q(s,a)), a' the next action",
    /*section=*/AlgorithmSection::TdRules,
    /*needs_next_action=*/true,
    /*keys=*/{},
    /*shared_keys=*/{},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<Sarsa>(c.env.num_states(), c.env.num_actions(), c.alpha, c.gamma,
                                     c.epsilon, c.algorithm, std::nullopt);
    },
})

XSQ_REGISTER_ALGORITHM({
    /*name=*/"xsq_sarsa",
    /*display_name=*/"XSQ-SARSA",
    /*doc=*/"SARSA, then XSQ's propagation with SARSA's y and td",
    /*section=*/AlgorithmSection::XsqVariants,
    /*needs_next_action=*/true,
    /*keys=*/{},
    /*shared_keys=*/xsq_propagation_keys(),
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<Sarsa>(c.env.num_states(), c.env.num_actions(), c.alpha, c.gamma,
                                     c.epsilon, c.algorithm, XsqPropagator::from_context(c));
    },
})

}  // namespace xsq
