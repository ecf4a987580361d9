// Expected SARSA (van Seijen et al. 2009) and XSQ-Expected-SARSA, docs/algorithms.md:
// y = r (terminated) or r + gamma * sum_b pi(b|s') Q(s',b), pi epsilon-greedy at the agent's
// current epsilon (expected_value); Q(s,a) += alpha * (y - Q(s,a)); the variant then
// applies XSQ's propagation rule with that y and td.
#include "expected_sarsa.hpp"

#include "xsq/core/algorithm_registry.hpp"

namespace xsq {

double expected_value(const double* q, int32_t n, double epsilon) {
  double best = q[0], sum = 0.0;
  for (int32_t i = 0; i < n; ++i) {
    sum += q[i];
    if (q[i] > best) best = q[i];
  }
  return epsilon * (sum / static_cast<double>(n)) + (1.0 - epsilon) * best;
}

double ExpectedSarsa::target_of(const Transition& t) const {
  if (t.terminated) return t.reward;
  return t.reward + gamma_ * expected_value(q_.row(t.next_state).data(), num_actions(), epsilon());
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/"expected_sarsa",
    /*display_name=*/"Expected SARSA",
    /*doc=*/
    "Expected SARSA: y = r + gamma * E_pi Q(s',.), pi epsilon-greedy at the current epsilon",
    /*section=*/AlgorithmSection::TdRules,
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
    /*section=*/AlgorithmSection::XsqVariants,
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
