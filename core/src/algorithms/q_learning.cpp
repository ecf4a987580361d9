// Q-learning (Watkins 1989), docs/algorithms.md: Q(s,a) += alpha * (y - Q(s,a)).
#include "q_learning.hpp"

#include <cstddef>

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

bool QLearning::train_tables(Agent& agent, TableLoop& loop) {
  QLearning* ql = exactly<QLearning>(agent);
  if (ql == nullptr) return false;
  const ModelTables& w = loop.tables();
  const int32_t na = w.num_actions;
  // apply(), fused: the same operations on the table's cells.
  loop.run(*ql, [ql, &w, na](size_t i, int32_t, int32_t) {
    double* q = ql->q_.data();
    const int32_t next = w.next[i];
    const double r = w.reward[i];
    double y = r;
    if (w.terminal[i] == 0)
      y = r + ql->gamma_ * max_value(q + static_cast<ptrdiff_t>(next) * na, na);
    q[i] += ql->alpha_ * (y - q[i]);
  });
  return true;
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"Q-Learning",
    /*doc=*/"Watkins' Q-learning: Q(s,a) += alpha * (y - Q(s,a))",
    /*section=*/AlgorithmSection::Paper,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/{},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<QLearning>(c.env.num_states(), c.env.num_actions(), c.alpha, c.gamma,
                                         c.epsilon);
    },
    /*train_tables=*/&QLearning::train_tables,
})

}  // namespace xsq
