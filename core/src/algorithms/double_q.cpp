// Double Q-learning (van Hasselt 2010) and XSQ-Double-Q, docs/algorithms.md: two tables, the one
// updated each step drawn from the agent's own stream; y = r + gamma * Y(s', argmax_b X(s', b));
// X(s,a) += alpha * (y - X(s,a)); the variant then applies XSQ's propagation rule to X with that
// y and td.
#include "double_q.hpp"

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/checkpoint.hpp"

namespace xsq {

namespace {
// The first maximal entry of q[0..n) (deterministic: the lowest index wins a tie).
int32_t argmax_first(const double* q, int32_t n) {
  int32_t best = 0;
  for (int32_t i = 1; i < n; ++i)
    if (q[i] > q[best]) best = i;
  return best;
}
}  // namespace

DoubleQLearning::DoubleQLearning(int32_t num_states, int32_t num_actions, double alpha,
                                 double gamma, EpsilonSchedule epsilon, int64_t seed,
                                 std::string name, std::optional<XsqPropagator> propagator)
    : PropagatingAgent(num_states, num_actions, alpha, gamma, epsilon, std::move(propagator)),
      name_(std::move(name)),
      seed_(seed),
      roles_(derive_seed(static_cast<uint64_t>(seed), kDoubleQStream)),
      a_(QTable::Zero(num_states, num_actions)),
      b_(QTable::Zero(num_states, num_actions)) {}

void DoubleQLearning::own_parameters(std::vector<std::pair<std::string, Value>>& p) const {
  p.emplace_back("seed", seed_);
}

void DoubleQLearning::save_own_state(StateWriter& w) const {
  w.table(a_, "double_q table A");
  w.table(b_, "double_q table B");
  w.rng(roles_);
  w.u8(last_a_ ? 1 : 0);
}

void DoubleQLearning::load_own_state(StateReader& r) {
  r.table(a_, "double_q table A");
  r.table(b_, "double_q table B");
  r.rng(roles_, "double_q role stream");
  last_a_ = r.flag("double_q last role");
}

void DoubleQLearning::apply(const Transition& t) {
  const int32_t n = num_actions();
  const int32_t p = t.state * n + t.action;
  if (prop_) prop_->prepare(p, steps_, t.catastrophe);  // before the first write and the draw
  last_a_ = roles_.bounded(2) == 0;
  double* x = last_a_ ? a_.data() : b_.data();
  const double* other = last_a_ ? b_.data() : a_.data();
  double y = t.reward;
  if (!t.terminated) {
    const int32_t row = t.next_state * n;
    y += gamma_ * other[row + argmax_first(x + row, n)];
  }
  const double td = y - x[p];
  x[p] += alpha_ * td;
  double* q = q_.data();
  const double* qa = a_.data();
  const double* qb = b_.data();
  q[p] = 0.5 * (qa[p] + qb[p]);
  if (!prop_) return;
  prop_->propagate(x, n, alpha_, t, y, td, observer_);
  for (size_t i = 0; i < prop_->last_propagated(); ++i) {
    const int32_t u = prop_->propagated_pair(i);
    q[u] = 0.5 * (qa[u] + qb[u]);
  }
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/"double_q",
    /*display_name=*/"Double Q-Learning",
    /*doc=*/"Double Q-learning: a random table X of two moves toward r + gamma * Y(s', argmax X)",
    /*section=*/AlgorithmSection::TdRules,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/{"seed"},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      return std::make_unique<DoubleQLearning>(c.env.num_states(), c.env.num_actions(), c.alpha,
                                               c.gamma, c.epsilon, c.cfg.get_int("seed"),
                                               c.algorithm, std::nullopt);
    },
})

XSQ_REGISTER_ALGORITHM({
    /*name=*/"xsq_double_q",
    /*display_name=*/"XSQ-Double-Q",
    /*doc=*/"Double Q-learning, then XSQ's propagation to the table updated",
    /*section=*/AlgorithmSection::XsqVariants,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/
    [] {
      std::vector<std::string> k = xsq_propagation_keys();
      k.emplace_back("seed");
      return k;
    }(),
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      auto prop = XsqPropagator::from_context(c);
      return std::make_unique<DoubleQLearning>(c.env.num_states(), c.env.num_actions(), c.alpha,
                                               c.gamma, c.epsilon, c.cfg.get_int("seed"),
                                               c.algorithm, std::move(prop));
    },
})

}  // namespace xsq
