#include "xsq/core/agent.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

double EpsilonSchedule::at(int64_t t) const {
  if (kind == Kind::Constant || t >= steps || steps <= 0) return kind == Kind::Constant ? start : end;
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
  if (t.state < 0 || t.state >= num_states())
    fail(ErrorCode::OutOfRange, "state " + std::to_string(t.state) + " outside [0, " +
                                    std::to_string(num_states()) + ")");
  if (t.next_state < 0 || t.next_state >= num_states())
    fail(ErrorCode::OutOfRange, "next_state " + std::to_string(t.next_state) + " outside [0, " +
                                    std::to_string(num_states()) + ")");
  if (t.action < 0 || t.action >= num_actions())
    fail(ErrorCode::OutOfRange, "action " + std::to_string(t.action) + " outside [0, " +
                                    std::to_string(num_actions()) + ")");
  if (!std::isfinite(t.reward)) fail(ErrorCode::InvalidArgument, "reward is not finite");
  apply(t);
  ++steps_;
}

int32_t Agent::act(int32_t state, Rng& rng) const {
  if (state < 0 || state >= num_states())
    fail(ErrorCode::OutOfRange, "state " + std::to_string(state) + " outside [0, " +
                                    std::to_string(num_states()) + ")");
  return epsilon_greedy(q_.row(state).data(), num_actions(), epsilon(), rng);
}

int32_t Agent::act_greedy(int32_t state, Rng& rng) const {
  if (state < 0 || state >= num_states())
    fail(ErrorCode::OutOfRange, "state " + std::to_string(state) + " outside [0, " +
                                    std::to_string(num_states()) + ")");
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
  static const std::vector<std::string> names = {"q"};
  return names;
}

std::unique_ptr<Agent> make_agent(const std::string& algorithm, const Environment& env,
                                  const Config& cfg, const SimilarityFactory& similarities) {
  (void)similarities;
  check_common(cfg);
  const EpsilonSchedule eps = epsilon_from_config(cfg);
  if (algorithm == "q")
    return std::make_unique<QLearning>(env.num_states(), env.num_actions(),
                                       cfg.get_double("alpha"), cfg.get_double("gamma"), eps);
  std::string known;
  for (const auto& n : agent_algorithms()) known += (known.empty() ? "" : ", ") + n;
  fail(ErrorCode::UnknownName, "unknown algorithm '" + algorithm + "' (known: " + known + ")");
}

}  // namespace xsq
