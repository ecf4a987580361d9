#include "xsq/core/agent.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/core/similarity_agents.hpp"

namespace xsq {

double EpsilonSchedule::at(int64_t t) const {
  if (kind == Kind::Constant || t >= steps || steps <= 0)
    return kind == Kind::Constant ? start : end;
  const double f = static_cast<double>(t) / static_cast<double>(steps);
  return start + (end - start) * f;
}

int32_t argmax_random_tie(const double* q, int32_t n, Rng& rng) {
  double best = q[0];
  int32_t count = 1;
  for (int32_t i = 1; i < n; ++i) {
    if (q[i] > best) {
      best = q[i];
      count = 1;
    } else if (q[i] == best) {
      ++count;
    }
  }
  if (count == 1) {
    for (int32_t i = 0; i < n; ++i)
      if (q[i] == best) return i;
  }
  auto pick = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(count)));
  for (int32_t i = 0; i < n; ++i) {
    if (q[i] == best && pick-- == 0) return i;
  }
  return 0;  // unreachable
}

int32_t epsilon_greedy(const double* q, int32_t n, double epsilon, Rng& rng) {
  if (epsilon > 0.0 && rng.uniform() < epsilon)
    return static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(n)));
  return argmax_random_tie(q, n, rng);
}

Agent::Agent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
             EpsilonSchedule epsilon)
    : alpha_(alpha), gamma_(gamma), epsilon_(epsilon) {
  if (num_states < 1) fail(ErrorCode::OutOfRange, "the environment has no states");
  if (num_actions < 1) fail(ErrorCode::OutOfRange, "the environment has no actions");
  q_ = QTable::Zero(num_states, num_actions);
}

void Agent::update(const Transition& t) {
  check_id(t.state, num_states(), "state");
  check_id(t.next_state, num_states(), "next_state");
  check_id(t.action, num_actions(), "action");
  if (!std::isfinite(t.reward)) fail(ErrorCode::Numeric, "reward is not finite");
  apply(t);
  ++steps_;
}

int32_t Agent::act(int32_t state, Rng& rng) const {
  check_id(state, num_states(), "state");
  return epsilon_greedy(q_.row(state).data(), num_actions(), epsilon(), rng);
}

int32_t Agent::act_greedy(int32_t state, Rng& rng) const {
  check_id(state, num_states(), "state");
  return argmax_random_tie(q_.row(state).data(), num_actions(), rng);
}

double Agent::target(const Transition& t) const {
  if (t.terminated) return t.reward;
  return t.reward + gamma_ * q_.row(t.next_state).maxCoeff();
}

void QLearning::apply(const Transition& t) {
  const double y = target(t);
  double& q = q_(t.state, t.action);
  q += alpha_ * (y - q);
}

EpsilonSchedule epsilon_from_config(const Config& cfg) {
  EpsilonSchedule e;
  const std::string kind = cfg.get_string("epsilon.schedule");
  if (kind == "linear") {
    e.kind = EpsilonSchedule::Kind::Linear;
  } else if (kind == "constant") {
    e.kind = EpsilonSchedule::Kind::Constant;
  } else {
    fail(ErrorCode::InvalidArgument,
         "epsilon.schedule must be 'linear' or 'constant', not '" + kind + "'");
  }
  e.start = cfg.get_double("epsilon.start");
  e.end = cfg.get_double("epsilon.end");
  e.steps = cfg.get_int("epsilon.steps");
  if (!(e.start >= 0.0 && e.start <= 1.0))
    fail(ErrorCode::OutOfRange, "epsilon.start must be in [0, 1]");
  if (!(e.end >= 0.0 && e.end <= 1.0)) fail(ErrorCode::OutOfRange, "epsilon.end must be in [0, 1]");
  if (e.steps < 0) fail(ErrorCode::OutOfRange, "epsilon.steps must be >= 0");
  return e;
}

namespace {
void check_common(const Config& cfg) {
  const double alpha = cfg.get_double("alpha");
  if (!(alpha > 0.0 && alpha <= 1.0)) fail(ErrorCode::OutOfRange, "alpha must be in (0, 1]");
  const double gamma = cfg.get_double("gamma");
  if (!(gamma >= 0.0 && gamma <= 1.0)) fail(ErrorCode::OutOfRange, "gamma must be in [0, 1]");
}
}  // namespace

const std::vector<std::string>& agent_algorithms() {
  static const std::vector<std::string> names = {"q", "qlsmooth_obs", "qlsmooth_act", "qs", "xsq"};
  return names;
}

namespace {
// Resolves the `similarity` and `similarity.params` keys; errors name the key and keep their code.
std::shared_ptr<const Similarity> similarity_from_config(const std::string& algorithm,
                                                         const Config& cfg,
                                                         const SimilarityFactory& similarities) {
  const std::string name = cfg.get_string("similarity");
  const std::string params = cfg.get_string("similarity.params");
  if (!similarities)
    fail(ErrorCode::UnknownName, "algorithm '" + algorithm +
                                     "' needs a similarity function, but no similarity plugins "
                                     "are available (configuration key 'similarity' = '" +
                                     name + "')");
  std::shared_ptr<Similarity> f;
  try {
    f = similarities(name, params);
  } catch (const Error& e) {
    fail(e.code(), "configuration key 'similarity' = '" + name + "' (similarity.params '" + params +
                       "'): " + e.what());
  }
  if (!f)
    fail(ErrorCode::UnknownName,
         "configuration key 'similarity': no similarity function '" + name + "'");
  return f;
}
}  // namespace

std::unique_ptr<Agent> make_agent(const std::string& algorithm, const Environment& env,
                                  const Config& cfg, const SimilarityFactory& similarities) {
  check_common(cfg);
  const EpsilonSchedule eps = epsilon_from_config(cfg);
  const double alpha = cfg.get_double("alpha");
  const double gamma = cfg.get_double("gamma");
  if (algorithm == "q")
    return std::make_unique<QLearning>(env.num_states(), env.num_actions(), alpha, gamma, eps);
  if (algorithm == "qlsmooth_obs")
    return std::make_unique<QLSmoothObservation>(
        env.state_features(), env.num_actions(), alpha, gamma, eps, cfg.get_double("smooth.beta"),
        cfg.get_double("smooth.delta_s"), neighbour_options_from_config(cfg));
  if (algorithm == "qlsmooth_act")
    return std::make_unique<QLSmoothAction>(env.num_states(), env.action_features(), alpha, gamma,
                                            eps, cfg.get_double("smooth.beta"),
                                            cfg.get_double("smooth.delta_a"));
  if (algorithm == "qs") {
    const NeighbourOptions opts = neighbour_options_from_config(cfg);
    return std::make_unique<QSLearning>(env.state_features(), env.action_features(), alpha, gamma,
                                        eps, similarity_from_config(algorithm, cfg, similarities),
                                        opts);
  }
  if (algorithm == "xsq") {
    XsqParams p;
    p.clip = cfg.get_double("xsq.clip");
    p.iota = cfg.get_double("xsq.iota");
    p.propagation = parse_propagation(cfg.get_string("xsq.propagation"), "xsq.propagation");
    p.threshold = threshold_params_from_config(cfg);
    XSQLearning::validate(p);  // the keys before the plugin
    const NeighbourOptions opts = neighbour_options_from_config(cfg);
    return std::make_unique<XSQLearning>(env.state_features(), env.action_features(), alpha, gamma,
                                         eps, similarity_from_config(algorithm, cfg, similarities),
                                         p, opts);
  }
  std::string known;
  for (const auto& n : agent_algorithms()) known += (known.empty() ? "" : ", ") + n;
  fail(ErrorCode::UnknownName, "unknown algorithm '" + algorithm + "' (known: " + known + ")");
}

}  // namespace xsq
