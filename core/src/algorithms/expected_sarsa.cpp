// Expected SARSA (van Seijen et al. 2009) and XSQ-Expected-SARSA, docs/algorithms.md:
// y = r (terminated) or r + gamma * sum_b pi(b|s') Q(s',b), pi epsilon-greedy at the agent's
// current epsilon (expected_value, td_agents.hpp); Q(s,a) += alpha * (y - Q(s,a)); the variant then
// applies XSQ's propagation rule with that y and td.
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/td_agents.hpp"

namespace xsq {

double ExpectedSarsa::target_of(const Transition& t) const {
  if (t.terminated) return t.reward;
  return t.reward + gamma_ * expected_value(q_.row(t.next_state).data(), num_actions(), epsilon());
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/"expected_sarsa",
    /*display_name=*/"Expected SARSA",
    /*doc=*/
    "Expected SARSA: y = r + gamma * E_pi Q(s',.), pi epsilon-greedy at the current epsilon",
    /*rank=*/320,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/{},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<ExpectedSarsa>(c.env.num_states(), c.env.num_actions(), c.alpha,
                                             c.gamma, c.epsilon, c.algorithm, std::nullopt);
    },
})

XSQ_REGISTER_ALGORITHM({
    /*name=*/"xsq_expected_sarsa",
    /*display_name=*/"XSQ-Expected-SARSA",
    /*doc=*/"Expected SARSA, then XSQ's propagation with its y and td",
    /*rank=*/350,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/xsq_propagation_keys(),
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<ExpectedSarsa>(c.env.num_states(), c.env.num_actions(), c.alpha,
                                             c.gamma, c.epsilon, c.algorithm,
                                             XsqPropagator::from_context(c));
    },
})

}  // namespace xsq
