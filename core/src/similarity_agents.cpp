#include "xsq/core/similarity_agents.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "xsq/core/error.hpp"

namespace xsq {

NeighbourOptions neighbour_options_from_config(const Config& cfg) {
  NeighbourOptions o;
  o.mode = parse_neighbour_mode(cfg.get_string("neighbours.mode"), "neighbours.mode");
  const double mb = cfg.get_double("neighbours.cache_mb");
  if (!(mb >= 0.0 && mb <= 1048576.0))
    fail(ErrorCode::OutOfRange, "configuration key 'neighbours.cache_mb' must be in [0, 1048576]");
  o.cache_bytes = static_cast<size_t>(mb * 1048576.0);
  const std::string build = cfg.get_string("neighbours.build");
  if (build == "lazy") {
    o.eager = false;
  } else if (build == "eager") {
    o.eager = true;
  } else {
    fail(ErrorCode::InvalidArgument,
         "configuration key 'neighbours.build' must be lazy or eager, not '" + build + "'");
  }
  return o;
}

Propagation parse_propagation(const std::string& text, const std::string& key) {
  if (text == "target") return Propagation::Target;
  if (text == "td") return Propagation::Td;
  fail(ErrorCode::InvalidArgument,
       "configuration key '" + key + "' must be target or td, not '" + text + "'");
}

namespace {
void check_beta(double beta) {
  if (!(beta >= 0.0 && beta <= 1.0))
    fail(ErrorCode::OutOfRange, "configuration key 'smooth.beta' must be in [0, 1]");
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// QL-Smooth Observation

QLSmoothObservation::QLSmoothObservation(const Matrix& state_features, int32_t num_actions,
                                         double alpha, double gamma, EpsilonSchedule epsilon,
                                         double beta, double delta_s, NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()), num_actions, alpha, gamma,
                       epsilon),
      xs_(state_features),
      beta_(beta),
      delta_(delta_s),
      options_(options) {
  check_beta(beta_);
  if (!(delta_ >= 0.0 && std::isfinite(delta_)))
    fail(ErrorCode::OutOfRange, "configuration key 'smooth.delta_s' must be finite and >= 0");
  if (options_.mode == NeighbourMode::Index) {
    grid_ = std::make_unique<StateGrid>(xs_, delta_);
    lists_.resize(static_cast<size_t>(xs_.rows()));
    built_.assign(static_cast<size_t>(xs_.rows()), 0);
    if (options_.eager)
      for (int32_t s = 0; s < num_states(); ++s) neighbours(s);
  }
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
  if (state < 0 || state >= num_states())
    fail(ErrorCode::OutOfRange, "state " + std::to_string(state) + " out of range");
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

// ---------------------------------------------------------------------------------------------
// QL-Smooth Action

QLSmoothAction::QLSmoothAction(int32_t num_states, const Matrix& action_features, double alpha,
                               double gamma, EpsilonSchedule epsilon, double beta, double delta_a)
    : PropagatingAgent(num_states, static_cast<int32_t>(action_features.rows()), alpha, gamma,
                       epsilon),
      ms_(action_features),
      beta_(beta),
      delta_(delta_a) {
  check_beta(beta_);
  if (!(delta_ >= 0.0 && std::isfinite(delta_)))
    fail(ErrorCode::OutOfRange, "configuration key 'smooth.delta_a' must be finite and >= 0");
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

// ---------------------------------------------------------------------------------------------
// QSLearning

QSLearning::QSLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
                       double gamma, EpsilonSchedule epsilon,
                       std::shared_ptr<const Similarity> similarity, NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()),
                       static_cast<int32_t>(action_features.rows()), alpha, gamma, epsilon),
      rows_(state_features, action_features, std::move(similarity), options.mode,
            options.cache_bytes) {
  if (options.eager) rows_.build_all();
}

void QSLearning::apply(const Transition& t) {
  const double y = target(t);
  const int32_t p = t.state * num_actions() + t.action;
  const double* sigma = rows_.get(p);  // before any write
  double* q = q_.data();
  const auto n = static_cast<Eigen::Index>(q_.size());
  const double qp = q[p];
  const double td = y - qp;
  if (observer_) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (i == p || !(sigma[i] > 0.0)) continue;
      const double old = q[i];
      q[i] += alpha_ * sigma[i] * (y - q[i]);
      observer_({t.state, t.action, static_cast<int32_t>(i) / num_actions(),
                 static_cast<int32_t>(i) % num_actions(), sigma[i], old, q[i], y, td});
    }
  } else {
    Eigen::Map<Eigen::ArrayXd> qa(q, n);
    const Eigen::Map<const Eigen::ArrayXd> sa(sigma, n);
    qa += alpha_ * sa * (y - qa);  // sigma = 0 adds +-0: the pair is unchanged
  }
  q[p] = qp + alpha_ * td;  // the pair itself: exactly the Q-learning update
}

// ---------------------------------------------------------------------------------------------
// XSQ-Learning

XSQLearning::XSQLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
                         double gamma, EpsilonSchedule epsilon,
                         std::shared_ptr<const Similarity> similarity, const XsqParams& params,
                         NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()),
                       static_cast<int32_t>(action_features.rows()), alpha, gamma, epsilon),
      params_(validate(params)),
      threshold_(params.threshold),
      neighbours_(state_features, action_features, std::move(similarity), options.mode,
                  ThresholdPolicy(params.threshold).lowest(), options.cache_bytes) {
  if (options.eager && threshold_.cap() != 0) neighbours_.build_all(threshold_.lowest_from(0));
}

const XsqParams& XSQLearning::validate(const XsqParams& params) {
  if (!(params.clip >= 0.0 && params.clip <= 1.0))
    fail(ErrorCode::OutOfRange, "configuration key 'xsq.clip' must be in [0, 1]");
  if (!(params.iota > 0.0 && std::isfinite(params.iota)))
    fail(ErrorCode::OutOfRange, "configuration key 'xsq.iota' must be > 0");
  ThresholdPolicy check(params.threshold);
  (void)check;
  return params;
}

template <bool kObserve, bool kTarget>
void XSQLearning::propagate(const Transition& t, const NeighbourList& nb, size_t n, double y,
                            double td) {
  double* q = q_.data();
  const double abs_td = std::abs(td);
  const double alpha = alpha_, c = params_.clip, iota = params_.iota;
  for (size_t i = 0; i < n; ++i) {
    const int32_t u = nb.base + nb.offsets[i];
    const double f = nb.sims[i];
    const double old = q[u];
    const double diff = y - old;
    const double beta = alpha * f * abs_td / (std::abs(diff) + iota);
    const double beta_clip = std::min(beta, c);
    q[u] = old + beta_clip * (kTarget ? diff : td);
    if (kObserve)
      observer_({t.state, t.action, u / num_actions(), u % num_actions(), f, old, q[u], y, td});
  }
}

void XSQLearning::apply(const Transition& t) {
  const int32_t p = t.state * num_actions() + t.action;
  const double delta = threshold_.delta(steps_);
  const int64_t cap = threshold_.cap();
  NeighbourList nb;
  if (cap != 0)  // every similarity of the step is known before the first write
    nb = neighbours_.get(p, std::min(threshold_.lowest_from(steps_), delta));
  const double y = target(t);
  double* q = q_.data();
  const double td = y - q[p];
  size_t n = 0;
  while (n < nb.size && nb.sims[n] >= delta) ++n;
  if (cap > 0 && n > static_cast<size_t>(cap)) n = static_cast<size_t>(cap);
  q[p] += alpha_ * td;  // = QLearning::apply
  const bool target_rule = params_.propagation == Propagation::Target;
  if (n > 0) {
    if (observer_) {
      if (target_rule) {
        propagate<true, true>(t, nb, n, y, td);
      } else {
        propagate<true, false>(t, nb, n, y, td);
      }
    } else if (target_rule) {
      propagate<false, true>(t, nb, n, y, td);
    } else {
      propagate<false, false>(t, nb, n, y, td);
    }
  }
  last_propagated_ = n;
  threshold_.observe(std::abs(td));
}

}  // namespace xsq
