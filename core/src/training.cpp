#include "xsq/core/training.hpp"

#include <algorithm>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {
using VT = ValueType;
}  // namespace

TrainOptions train_options_from_config(const Config& cfg) {
  TrainOptions o;
  o.steps = cfg.checked_int("train.steps");
  o.eval_every = cfg.checked_int("train.eval_every");
  o.eval_episodes = static_cast<int32_t>(cfg.checked_int("train.eval_episodes"));
  o.eval_at_start = cfg.get_bool("train.eval_at_start");
  o.seed = static_cast<uint64_t>(cfg.get_int("train.seed"));
  return o;
}

double evaluate_greedy(const Agent& agent, Environment& env, int32_t episodes, Rng& rng) {
  if (episodes < 1) fail(ErrorCode::OutOfRange, "eval_episodes must be >= 1");
  if (env.max_steps() <= 0)
    fail(ErrorCode::InvalidArgument,
         "greedy evaluation needs an environment with max_steps > 0 (a greedy policy may loop)");
  double total = 0.0;
  for (int32_t e = 0; e < episodes; ++e) {
    Episode ep(env);
    int32_t s = ep.reset(rng);
    double ret = 0.0;
    while (ep.active()) {
      const Episode::Outcome o = ep.step(agent.act_greedy(s, rng), rng);
      ret += o.reward;
      s = o.state;
    }
    total += ret;
  }
  return total / episodes;
}

std::vector<EvalPoint> train(Agent& agent, Environment& env, const TrainOptions& options,
                             const EvalCallback& on_eval, const Progress& progress) {
  if (options.steps < 0) fail(ErrorCode::OutOfRange, "train.steps must be >= 0");
  if (options.eval_every < 0) fail(ErrorCode::OutOfRange, "train.eval_every must be >= 0");
  if (options.eval_every > 0 && options.eval_episodes < 1)
    fail(ErrorCode::OutOfRange, "train.eval_episodes must be >= 1");
  if (agent.num_states() != env.num_states() || agent.num_actions() != env.num_actions())
    fail(ErrorCode::InvalidArgument, "the agent's table is " + std::to_string(agent.num_states()) +
                                         " x " + std::to_string(agent.num_actions()) +
                                         " but the environment has " +
                                         std::to_string(env.num_states()) + " states and " +
                                         std::to_string(env.num_actions()) + " actions");

  if (progress.fn && progress.every < 1) fail(ErrorCode::OutOfRange, "progress_every must be >= 1");
  const int64_t every = progress.fn ? progress.every : 0;
  // After step t + 1: the progress callback, which may cancel between two steps.
  const auto poll = [&](int64_t done) {
    if (every > 0 && done % every == 0 && !progress.fn(done))
      fail(ErrorCode::Cancelled, "training cancelled after " + std::to_string(done) + " steps");
  };

  Rng explore(derive_seed(options.seed, 1));
  Rng dynamics(derive_seed(options.seed, 2));
  std::vector<EvalPoint> curve;
  // Reserved up front, within a bound: a run of 10^12 steps must not ask for its whole curve.
  if (options.eval_every > 0)
    curve.reserve(static_cast<size_t>(
        std::min<int64_t>(options.steps / options.eval_every + 2, int64_t{1} << 16)));
  uint64_t eval_index = 0;
  bool stop = false;
  const auto evaluate = [&](int64_t step) {
    Rng rng(derive_seed(options.seed, 3, eval_index++));
    const EvalPoint p{step, evaluate_greedy(agent, env, options.eval_episodes, rng)};
    curve.push_back(p);
    if (on_eval && !on_eval(p)) stop = true;
  };

  if (options.eval_every > 0 && options.eval_at_start) evaluate(0);
  Episode ep(env);
  ep.reset(dynamics);
  if (!agent.needs_next_action()) {
    // Off-policy: a is chosen at the start of each step; the update does not see a'.
    for (int64_t t = 0; t < options.steps && !stop; ++t) {
      const int32_t s = ep.state();
      const int32_t a = agent.act(s, explore);
      const Episode::Outcome o = ep.step(a, dynamics);
      agent.update({s, a, o.reward, o.state, o.terminated});
      if (!ep.active()) ep.reset(dynamics);
      if (options.eval_every > 0 && (t + 1) % options.eval_every == 0) evaluate(t + 1);
      poll(t + 1);
    }
    return curve;
  }
  // On-policy (SARSA order): a' is chosen in s' before the update (unless s' is terminal) and is
  // the next step's action; after a truncation it only serves the bootstrap, and the new
  // episode's first action is chosen after the reset.
  int32_t a = options.steps > 0 ? agent.act(ep.state(), explore) : -1;
  for (int64_t t = 0; t < options.steps && !stop; ++t) {
    const int32_t s = ep.state();
    const Episode::Outcome o = ep.step(a, dynamics);
    Transition tr{s, a, o.reward, o.state, o.terminated};
    if (!o.terminated) {
      tr.next_action = agent.act(o.state, explore);
      const auto row = agent.q().row(o.state);
      tr.next_greedy = row(tr.next_action) == row.maxCoeff();
    }
    agent.update(tr);
    if (!ep.active()) {
      ep.reset(dynamics);
      a = agent.act(ep.state(), explore);
    } else {
      a = tr.next_action;
    }
    if (options.eval_every > 0 && (t + 1) % options.eval_every == 0) evaluate(t + 1);
    poll(t + 1);
  }
  return curve;
}

// Training loop
XSQ_REGISTER_KEYS(
    600, {
             {"train.steps", VT::Int, int64_t{80000}, "learning steps, >= 0", Range::at_least(0)},
             {"train.eval_every", VT::Int, int64_t{500}, "steps between evaluations, 0 = none",
              Range::at_least(0)},
             {"train.eval_episodes", VT::Int, int64_t{21},
              "greedy test episodes per evaluation, >= 1", Range::closed(1, 1000000)},
             {"train.eval_at_start", VT::Bool, true, "evaluate once before the first step"},
             {"train.seed", VT::Int, int64_t{0}, "seed of the run's random streams"},
         })

}  // namespace xsq
