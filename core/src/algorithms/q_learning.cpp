// Q-learning (Watkins 1989), docs/algorithms.md: Q(s,a) += alpha * (y - Q(s,a)).
#include "xsq/core/algorithm_registry.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "q";
}  // namespace

std::string QLearning::algorithm() const {
  return kName;
}

void QLearning::apply(const Transition& t) {
  const double y = target(t);
  double& q = q_(t.state, t.action);
  q += alpha_ * (y - q);
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"Q-Learning",
    /*doc=*/"Watkins' Q-learning: Q(s,a) += alpha * (y - Q(s,a))",
    /*rank=*/200,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/{},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<QLearning>(c.env.num_states(), c.env.num_actions(), c.alpha, c.gamma,
                                         c.epsilon);
    },
})

}  // namespace xsq
