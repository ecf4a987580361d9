// XSQ-Learning (the paper, Section 3.3), docs/algorithms.md: the Q-learning update, then every pair
// (u,b) != (s,a) with f(s,a,u,b) >= delta_t moves toward y by a step clipped at c, delta_t from a
// threshold policy (threshold.hpp).
#include <algorithm>
#include <cmath>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/similarity_agents.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "xsq";
}  // namespace

std::string XSQLearning::algorithm() const {
  return kName;
}

const std::vector<std::pair<std::string, Propagation>>& propagation_choices() {
  static const std::vector<std::pair<std::string, Propagation>> table = {
      {"target", Propagation::Target}, {"td", Propagation::Td}};
  return table;
}

Propagation parse_propagation(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, propagation_choices());
}

XsqParams xsq_params_from_config(const Config& cfg) {
  XsqParams p;
  p.clip = cfg.get_double("xsq.clip");
  p.iota = cfg.get_double("xsq.iota");
  p.propagation = parse_propagation(cfg.get_string("xsq.propagation"), "xsq.propagation");
  p.threshold = threshold_params_from_config(cfg);
  return p;
}

XSQLearning::XSQLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
                         double gamma, EpsilonSchedule epsilon,
                         std::shared_ptr<const Similarity> similarity, const XsqParams& params,
                         NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()),
                       static_cast<int32_t>(action_features.rows()), alpha, gamma, epsilon),
      params_(validate(params)),
      options_(options),
      similarity_(std::move(similarity)),
      threshold_(params.threshold),
      neighbours_(state_features, action_features, similarity_, options.mode,
                  ThresholdPolicy(params.threshold).lowest(), options.cache_bytes) {
  if (options.eager && threshold_.cap() != 0) neighbours_.build_all(threshold_.lowest_from(0));
}

std::vector<std::pair<std::string, Value>> XSQLearning::parameters() const {
  const ThresholdParams& t = threshold_.params();
  auto p = Agent::parameters();
  p.emplace_back("xsq.threshold", std::string(to_string(t.kind)));
  p.emplace_back("xsq.delta", t.delta0);
  p.emplace_back("xsq.threshold.delta_end", t.delta_end);
  p.emplace_back("xsq.threshold.steps", t.steps);
  p.emplace_back("xsq.threshold.half_life", t.half_life);
  p.emplace_back("xsq.threshold.k", t.k);
  p.emplace_back("xsq.threshold.delta_floor", t.delta_floor);
  p.emplace_back("xsq.threshold.delta_min", t.delta_min);
  p.emplace_back("xsq.threshold.fast", t.fast);
  p.emplace_back("xsq.threshold.slow", t.slow);
  p.emplace_back("xsq.clip", params_.clip);
  p.emplace_back("xsq.iota", params_.iota);
  if (t.iota != params_.iota) p.emplace_back("xsq.iota", t.iota);  // would be a contradiction
  p.emplace_back("xsq.propagation",
                 std::string(choice_name(propagation_choices(), params_.propagation)));
  append_parameters(options_, p);
  return p;
}

const XsqParams& XSQLearning::validate(const XsqParams& params) {
  check_key_value("xsq.clip", Value(params.clip));
  check_key_value("xsq.iota", Value(params.iota));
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

using VT = ValueType;

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"XSQ-Learning",
    /*doc=*/"Q-learning, then pairs with f >= delta_t move toward y, by alpha * f * |td| clipped",
    /*rank=*/300,
    /*needs_next_action=*/false,
    /*keys=*/
    {
        {"xsq.threshold", VT::String, std::string("linear"),
         "threshold policy: constant, linear, exponential, knn or td", std::nullopt,
         choice_names(threshold_kinds())},
        {"xsq.delta", VT::Double, 0.8, "threshold delta (constant) or its start delta0",
         Range::open_closed(0, 1)},
        {"xsq.threshold.delta_end", VT::Double, 1.0, "linear/exponential: final threshold",
         Range::open_closed(0, 1)},
        {"xsq.threshold.steps", VT::Int, int64_t{10000}, "linear: steps from delta0 to delta_end",
         Range::at_least(0)},
        {"xsq.threshold.half_life", VT::Double, 2500.0, "exponential: half-life in steps",
         Range::above(0)},
        {"xsq.threshold.k", VT::Int, int64_t{8}, "knn: neighbours per pair", Range::at_least(0)},
        {"xsq.threshold.delta_floor", VT::Double, 0.5, "knn: lowest similarity considered",
         Range::open_closed(0, 1)},
        {"xsq.threshold.delta_min", VT::Double, 0.5, "td: lowest threshold",
         Range::open_closed(0, 1)},
        {"xsq.threshold.fast", VT::Double, 0.1, "td: rate of the fast moving average of |td|",
         Range::open_closed(0, 1)},
        {"xsq.threshold.slow", VT::Double, 0.001, "td: rate of the slow moving average of |td|",
         Range::open_closed(0, 1)},
        {"xsq.clip", VT::Double, 0.4, "sim_clip_value c, in [0, 1]", Range::closed(0, 1)},
        {"xsq.iota", VT::Double, 1e-5, "iota, > 0", Range::above(0)},
        {"xsq.propagation", VT::String, std::string("target"),
         "target: neighbour moves toward y; td: neighbour receives beta_clip * td", std::nullopt,
         choice_names(propagation_choices())},
    },
    /*shared_keys=*/
    {"similarity", "similarity.params", "neighbours.mode", "neighbours.cache_mb",
     "neighbours.build"},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      const XsqParams p = XSQLearning::validate(xsq_params_from_config(c.cfg));  // the keys first
      const NeighbourOptions options = neighbour_options_from_config(c.cfg);
      return std::make_unique<XSQLearning>(c.env.state_features(), c.env.action_features(), c.alpha,
                                           c.gamma, c.epsilon, c.similarity(), p, options);
    },
})

}  // namespace xsq
