// QL-Smooth Action (paper ref. [7]), docs/algorithms.md: the Q-learning update, then
// Q(s,b) += alpha * beta * (y - Q(s,b)) for every action b != a with ||m(b) - m(a)|| <= delta_a.
#include "qlsmooth_act.hpp"

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "qlsmooth_act";
}  // namespace

std::string QLSmoothAction::algorithm() const {
  return kName;
}

QLSmoothAction::QLSmoothAction(int32_t num_states, const Matrix& action_features, double alpha,
                               double gamma, EpsilonSchedule epsilon, double beta, double delta_a)
    : PropagatingAgent(num_states, static_cast<int32_t>(action_features.rows()), alpha, gamma,
                       epsilon),
      ms_(action_features),
      beta_(beta),
      delta_(delta_a) {
  check_key_value("smooth.beta", Value(beta_));
  check_key_value("smooth.delta_a", Value(delta_));
  const int32_t na = num_actions();
  const auto d = static_cast<size_t>(ms_.cols());
  lists_.resize(static_cast<size_t>(na));
  dist_.assign(static_cast<size_t>(na) * static_cast<size_t>(na), 0.0);
  for (int32_t a = 0; a < na; ++a) {
    for (int32_t b = 0; b < na; ++b) {
      const double dist = euclidean_distance(ms_.row(b).data(), ms_.row(a).data(), d);
      dist_[static_cast<size_t>(a) * static_cast<size_t>(na) + static_cast<size_t>(b)] = dist;
      if (b != a && dist <= delta_) lists_[static_cast<size_t>(a)].push_back(b);
    }
  }
}

void QLSmoothAction::own_parameters(std::vector<std::pair<std::string, Value>>& p) const {
  p.emplace_back("smooth.beta", beta_);
  p.emplace_back("smooth.delta_a", delta_);
}

void QLSmoothAction::apply(const Transition& t) {
  const double y = target(t);
  double* row = q_.row(t.state).data();
  const int32_t a = t.action;
  const double td = y - row[a];
  row[a] += alpha_ * td;
  const double rate = alpha_ * beta_;
  for (const int32_t b : lists_[static_cast<size_t>(a)]) {
    const double old = row[b];
    row[b] += rate * (y - row[b]);
    if (observer_)
      observer_({t.state, a, t.state, b,
                 dist_[static_cast<size_t>(a) * static_cast<size_t>(num_actions()) +
                       static_cast<size_t>(b)],
                 old, row[b], y, td});
  }
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"QL-SmoothActions",
    /*doc=*/"Q-learning, then every action within delta_a in the same state moves toward y",
    /*section=*/AlgorithmSection::Paper,
    /*needs_next_action=*/false,
    /*keys=*/
    {
        {"smooth.delta_a", ValueType::Double, 1.4, "QL-Smooth Action threshold on ||m(a)-m(b)||",
         Range::at_least(0)},
    },
    /*shared_keys=*/{"smooth.beta"},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      const double beta = c.cfg.checked_double("smooth.beta");
      const double delta_a = c.cfg.checked_double("smooth.delta_a");
      return std::make_unique<QLSmoothAction>(c.env.num_states(), c.env.action_features(), c.alpha,
                                              c.gamma, c.epsilon, beta, delta_a);
    },
})

}  // namespace xsq
