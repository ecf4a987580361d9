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

namespace {

// The checks train() and train_resume() share.
void check_call(const Agent& agent, const Environment& env, const Progress& progress) {
  if (agent.num_states() != env.num_states() || agent.num_actions() != env.num_actions())
    fail(ErrorCode::InvalidArgument, "the agent's table is " + std::to_string(agent.num_states()) +
                                         " x " + std::to_string(agent.num_actions()) +
                                         " but the environment has " +
                                         std::to_string(env.num_states()) + " states and " +
                                         std::to_string(env.num_actions()) + " actions");
  if (progress.fn && progress.every < 1) fail(ErrorCode::OutOfRange, "progress_every must be >= 1");
}

// Runs `steps` loop steps of `s` (its running episode in s.state after s.episode_steps steps),
// keeping `s` current after every completed step. An error other than a cancellation between two
// steps marks the session broken.
std::vector<EvalPoint> run(Agent& agent, Environment& env, TrainSession& s, int64_t steps,
                           const EvalCallback& on_eval, const Progress& progress,
                           std::vector<EvalPoint> curve) {
  const int64_t every = progress.fn ? progress.every : 0;
  const int64_t eval_every = s.options.eval_every;
  Episode ep(env);
  ep.resume(s.state, s.episode_steps, "the training episode's");
  bool stop = false;
  const auto evaluate = [&](int64_t step) {
    Rng rng(derive_seed(s.options.seed, 3, s.evaluations++));
    const EvalPoint p{step, evaluate_greedy(agent, env, s.options.eval_episodes, rng)};
    curve.push_back(p);
    if (on_eval && !on_eval(p)) stop = true;
  };
  // After a step: the session is current again; then the evaluation and the progress callback,
  // which may cancel between two steps.
  const auto finish_step = [&]() {
    s.state = ep.state();
    s.episode_steps = ep.steps();
    ++s.done;
    if (eval_every > 0 && s.done % eval_every == 0) evaluate(s.done);
    if (every > 0 && s.done % every == 0 && !progress.fn(s.done))
      fail(ErrorCode::Cancelled, "training cancelled after " + std::to_string(s.done) + " steps");
  };
  // Reserved up front, within a bound: a run of 10^12 steps must not ask for its whole curve.
  if (eval_every > 0)
    curve.reserve(curve.size() +
                  static_cast<size_t>(std::min<int64_t>(steps / eval_every + 1, int64_t{1} << 16)));
  Rng& explore = s.explore;
  Rng& dynamics = s.dynamics;
  s.broken = true;  // until the steps are done: an error midway leaves it so
  try {
    if (!agent.needs_next_action()) {
      // Off-policy: a is chosen at the start of each step; the update does not see a'.
      for (int64_t t = 0; t < steps && !stop; ++t) {
        const int32_t st = ep.state();
        const int32_t a = agent.act(st, explore);
        const Episode::Outcome o = ep.step(a, dynamics);
        agent.update({st, a, o.reward, o.state, o.terminated});
        if (!ep.active()) ep.reset(dynamics);
        finish_step();
      }
    } else {
      // On-policy (SARSA order): a' is chosen in s' before the update (unless s' is terminal)
      // and is the next step's action; after a truncation it only serves the bootstrap, and the
      // new episode's first action is chosen after the reset.
      if (steps > 0 && s.next_action < 0) s.next_action = agent.act(ep.state(), explore);
      for (int64_t t = 0; t < steps && !stop; ++t) {
        const int32_t st = ep.state();
        const int32_t a = s.next_action;
        const Episode::Outcome o = ep.step(a, dynamics);
        Transition tr{st, a, o.reward, o.state, o.terminated};
        if (!o.terminated) {
          tr.next_action = agent.act(o.state, explore);
          const auto row = agent.q().row(o.state);
          tr.next_greedy = row(tr.next_action) == row.maxCoeff();
        }
        agent.update(tr);
        if (!ep.active()) {
          ep.reset(dynamics);
          s.next_action = agent.act(ep.state(), explore);
        } else {
          s.next_action = tr.next_action;
        }
        finish_step();
      }
    }
  } catch (const Error& e) {
    // A cancellation comes after a completed step: the session is whole.
    if (e.code() == ErrorCode::Cancelled) s.broken = false;
    throw;
  }
  s.broken = false;
  return curve;
}

}  // namespace

std::vector<EvalPoint> train(Agent& agent, Environment& env, const TrainOptions& options,
                             const EvalCallback& on_eval, const Progress& progress,
                             TrainSession* session) {
  if (options.steps < 0) fail(ErrorCode::OutOfRange, "train.steps must be >= 0");
  if (options.eval_every < 0) fail(ErrorCode::OutOfRange, "train.eval_every must be >= 0");
  if (options.eval_every > 0 && options.eval_episodes < 1)
    fail(ErrorCode::OutOfRange, "train.eval_episodes must be >= 1");
  check_call(agent, env, progress);

  TrainSession local;
  TrainSession& s = session != nullptr ? *session : local;
  s = TrainSession();
  s.options = options;
  s.explore.reseed(derive_seed(options.seed, 1));
  s.dynamics.reseed(derive_seed(options.seed, 2));
  s.broken = true;  // until the episode runs
  std::vector<EvalPoint> curve;
  bool stop = false;
  if (options.eval_every > 0 && options.eval_at_start) {
    Rng rng(derive_seed(options.seed, 3, s.evaluations++));
    const EvalPoint p{0, evaluate_greedy(agent, env, options.eval_episodes, rng)};
    curve.push_back(p);
    if (on_eval && !on_eval(p)) stop = true;
  }
  Episode ep(env);
  s.state = ep.reset(s.dynamics);
  s.episode_steps = 0;
  s.broken = false;
  if (stop) return curve;
  return run(agent, env, s, options.steps, on_eval, progress, std::move(curve));
}

std::vector<EvalPoint> train_resume(Agent& agent, Environment& env, TrainSession& session,
                                    int64_t steps, const EvalCallback& on_eval,
                                    const Progress& progress) {
  if (steps < 0) fail(ErrorCode::OutOfRange, "steps must be >= 0");
  if (session.broken)
    fail(ErrorCode::State,
         "the training run cannot be resumed: its last call failed midway, after " +
             std::to_string(session.done) + " steps; start a new one (train)");
  check_call(agent, env, progress);
  return run(agent, env, session, steps, on_eval, progress, {});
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
