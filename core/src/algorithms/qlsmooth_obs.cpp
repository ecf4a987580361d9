// QL-Smooth Observation (paper ref. [7]), docs/algorithms.md: the Q-learning update, then
// Q(u,a) += alpha * beta * (y - Q(u,a)) for every state u != s with ||x(u) - x(s)|| <= delta_s.
#include "qlsmooth_obs.hpp"

#include <algorithm>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "qlsmooth_obs";
}  // namespace

std::string QLSmoothObservation::algorithm() const {
  return kName;
}

QLSmoothObservation::QLSmoothObservation(const Matrix& state_features, int32_t num_actions,
                                         double alpha, double gamma, EpsilonSchedule epsilon,
                                         double beta, double delta_s, NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()), num_actions, alpha, gamma,
                       epsilon),
      xs_(state_features),
      beta_(beta),
      delta_(delta_s),
      options_(options) {
  check_key_value("smooth.beta", Value(beta_));
  check_key_value("smooth.delta_s", Value(delta_));
  if (options_.mode == NeighbourMode::Index) {
    grid_ = std::make_unique<StateGrid>(xs_, delta_);
    lists_.resize(static_cast<size_t>(xs_.rows()));
    built_.assign(static_cast<size_t>(xs_.rows()), 0);
    if (options_.eager)
      for (int32_t s = 0; s < num_states(); ++s) neighbours(s);
  }
}

void QLSmoothObservation::own_parameters(std::vector<std::pair<std::string, Value>>& p) const {
  p.emplace_back("smooth.beta", beta_);
  p.emplace_back("smooth.delta_s", delta_);
  append_parameters(options_, p);
}

void QLSmoothObservation::compute(int32_t state, std::vector<int32_t>& out) {
  out.clear();
  const auto d = static_cast<size_t>(xs_.cols());
  const double* x = xs_.row(state).data();
  const auto keep = [&](int32_t u) {
    if (u != state && euclidean_distance(xs_.row(u).data(), x, d) <= delta_) out.push_back(u);
  };
  if (options_.mode == NeighbourMode::Brute) {
    for (int32_t u = 0; u < num_states(); ++u) keep(u);
    return;
  }
  candidates_.clear();
  grid_->query(state, delta_, candidates_);
  for (const int32_t u : candidates_) keep(u);
  std::sort(out.begin(), out.end());
}

const std::vector<int32_t>& QLSmoothObservation::neighbours(int32_t state) {
  check_id(state, num_states(), "state");
  if (options_.mode == NeighbourMode::Index) {
    const auto s = static_cast<size_t>(state);
    if (built_[s]) return lists_[s];
    compute(state, scratch_);
    const size_t bytes = scratch_.size() * sizeof(int32_t);
    if (cached_bytes_ + bytes <= options_.cache_bytes) {
      lists_[s] = scratch_;
      built_[s] = 1;
      cached_bytes_ += bytes;
      return lists_[s];
    }
    return scratch_;
  }
  compute(state, scratch_);
  return scratch_;
}

void QLSmoothObservation::apply(const Transition& t) {
  const double y = target(t);
  const std::vector<int32_t>& nb = neighbours(t.state);
  const int32_t a = t.action;
  double& q = q_(t.state, a);
  const double td = y - q;
  q += alpha_ * td;
  const double rate = alpha_ * beta_;
  for (const int32_t u : nb) {
    double& qu = q_(u, a);
    const double old = qu;
    qu += rate * (y - qu);
    if (observer_) {
      const auto d = static_cast<size_t>(xs_.cols());
      observer_({t.state, a, u, a,
                 euclidean_distance(xs_.row(u).data(), xs_.row(t.state).data(), d), old, qu, y,
                 td});
    }
  }
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"QL-SmoothObservations",
    /*doc=*/"Q-learning, then the same action in every state within delta_s moves toward y",
    /*section=*/AlgorithmSection::Paper,
    /*needs_next_action=*/false,
    /*keys=*/
    {
        {"smooth.delta_s", ValueType::Double, 1.0,
         "QL-Smooth Observation threshold on ||x(s)-x(u)||", Range::at_least(0)},
    },
    /*shared_keys=*/
    {"smooth.beta", "neighbours.mode", "neighbours.cache_mb", "neighbours.build"},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      const double beta = c.cfg.checked_double("smooth.beta");
      const double delta_s = c.cfg.checked_double("smooth.delta_s");
      return std::make_unique<QLSmoothObservation>(c.env.state_features(), c.env.num_actions(),
                                                   c.alpha, c.gamma, c.epsilon, beta, delta_s,
                                                   neighbour_options_from_config(c.cfg));
    },
})

}  // namespace xsq
