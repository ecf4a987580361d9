#include "xsq/core/training.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/table_loop.hpp"

namespace xsq {

namespace {
using VT = ValueType;

using Tables = ModelTables;

// Bounds the tables' memory (13 bytes a pair): larger environments step through Environment::step.
constexpr int64_t kMaxTabulatedPairs = int64_t{1} << 20;

// The tables of `env` when it declares itself deterministic and its model has one start state and
// one outcome per pair; nothing otherwise.
std::optional<Tables> tabulate(const Environment& env) {
  const FiniteModel* m = env.model();
  if (!env.deterministic() || m == nullptr || env.max_steps() <= 0) return std::nullopt;
  const int32_t ns = env.num_states(), na = env.num_actions();
  if (int64_t{ns} * na > kMaxTabulatedPairs) return std::nullopt;
  const std::vector<StartState> starts = m->start_distribution();
  if (starts.size() != 1) return std::nullopt;
  Tables t;
  t.num_actions = na;
  t.start = starts[0].state;
  t.max_steps = env.max_steps();
  const auto pairs = static_cast<size_t>(ns) * static_cast<size_t>(na);
  t.next.reserve(pairs);
  t.reward.reserve(pairs);
  t.terminal.reserve(pairs);
  t.catastrophe.reserve(pairs);
  std::vector<Outcome> out;
  for (int32_t s = 0; s < ns; ++s)
    for (int32_t a = 0; a < na; ++a) {
      m->outcomes(s, a, out);
      // A reward that is not finite is left to Agent::update, which names it.
      if (out.size() != 1 || !std::isfinite(out[0].reward)) return std::nullopt;
      t.next.push_back(out[0].next_state);
      t.reward.push_back(out[0].reward);
      t.terminal.push_back(out[0].terminated ? 1 : 0);
      t.catastrophe.push_back(out[0].catastrophe ? 1 : 0);
      t.any_catastrophe = t.any_catastrophe || out[0].catastrophe;
    }
  return t;
}

// evaluate_greedy over tables: the same episodes, draws and sums.
double evaluate_greedy_tables(const Agent& agent, const Tables& w, int32_t episodes, Rng& rng) {
  const double* q = agent.q().data();
  const int32_t na = w.num_actions;
  double total = 0.0;
  for (int32_t e = 0; e < episodes; ++e) {
    int32_t s = w.start;
    double ret = 0.0;
    const std::array<uint64_t, 4> before = rng.state();
    for (int32_t len = 1;; ++len) {
      const int32_t i = s * na + argmax_random_tie(q + static_cast<ptrdiff_t>(s) * na, na, rng);
      ret += w.reward[static_cast<size_t>(i)];
      if (w.terminal[static_cast<size_t>(i)] != 0 || len >= w.max_steps) break;
      s = w.next[static_cast<size_t>(i)];
    }
    total += ret;
    if (rng.state() == before) {
      // No tie on the way, so no draw: every later episode walks the same path to the same
      // return (same start, same table, same Q). The sum is still taken one episode at a time.
      for (++e; e < episodes; ++e) total += ret;
    }
  }
  return total / episodes;
}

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

namespace {

// An agent runs only on an environment of its own shape (train, train_resume, evaluate_greedy).
void check_shape(const Agent& agent, const Environment& env) {
  if (agent.num_states() != env.num_states() || agent.num_actions() != env.num_actions())
    fail(ErrorCode::InvalidArgument, "the agent's table is " + std::to_string(agent.num_states()) +
                                         " x " + std::to_string(agent.num_actions()) +
                                         " but the environment has " +
                                         std::to_string(env.num_states()) + " states and " +
                                         std::to_string(env.num_actions()) + " actions");
}

}  // namespace

double evaluate_greedy(const Agent& agent, Environment& env, int32_t episodes, Rng& rng) {
  check_shape(agent, env);
  if (episodes < 1) fail(ErrorCode::OutOfRange, "eval_episodes must be >= 1");
  if (env.max_steps() <= 0)
    fail(ErrorCode::InvalidArgument,
         "greedy evaluation needs an environment with max_steps > 0 (a greedy policy may loop)");
  // A stateful environment's own episode (a training episode, a C handle's) is left untouched:
  // the test episodes run on a clone.
  const std::unique_ptr<Environment> copy = env.stateful() ? env.clone() : nullptr;
  Environment& world = copy ? *copy : env;
  double total = 0.0;
  for (int32_t e = 0; e < episodes; ++e) {
    Episode ep(world);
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

// Makes train()'s TableLoop.
class TableLoopAccess {
 public:
  static TableLoop make(const Tables& w, TrainSession& s, int64_t steps,
                        const TableLoop::Context& c) {
    return TableLoop(w, s, steps, c);
  }
};

void TableLoop::after_step() {
  TrainSession& s = s_;
  if (eval_every_ > 0 && s.done % eval_every_ == 0) {
    // evaluate_point over the tables: evaluation k draws from its own stream.
    Rng rng(derive_seed(s.options.seed, 3, s.evaluations++));
    const EvalPoint p{s.done, evaluate_greedy_tables(*c_.agent, w_, s.options.eval_episodes, rng),
                      s.catastrophes};
    c_.curve->push_back(p);
    if (*c_.on_eval && !(*c_.on_eval)(p)) stop_ = true;
  }
  if (progress_every_ > 0 && s.done % progress_every_ == 0 && !c_.progress->fn(s.done))
    fail(ErrorCode::Cancelled, "training cancelled after " + std::to_string(s.done) + " steps");
}

namespace {

// The checks train() and train_resume() share.
void check_call(const Agent& agent, const Environment& env, const Progress& progress) {
  check_shape(agent, env);
  if (progress.fn && progress.every < 1) fail(ErrorCode::OutOfRange, "progress_every must be >= 1");
}

// One greedy evaluation of the run: evaluation k draws from its own stream; over the tables of a
// deterministic environment when there are some (the same episodes, draws and sums).
EvalPoint evaluate_point(const Agent& agent, Environment& env, const std::optional<Tables>& tables,
                         TrainSession& s, int64_t step) {
  Rng rng(derive_seed(s.options.seed, 3, s.evaluations++));
  return {step,
          tables ? evaluate_greedy_tables(agent, *tables, s.options.eval_episodes, rng)
                 : evaluate_greedy(agent, env, s.options.eval_episodes, rng),
          s.catastrophes};
}

// Runs `steps` loop steps of `s` (its running episode in s.state after s.episode_steps steps),
// keeping `s` current after every completed step. An error other than a cancellation between two
// steps marks the session broken. A deterministic environment (`tables`) steps through its tables
// in the off-policy loop: the same outcomes, and neither reset nor step draws from `dynamics`.
std::vector<EvalPoint> run(Agent& agent, Environment& env, const std::optional<Tables>& tables,
                           TrainSession& s, int64_t steps, const EvalCallback& on_eval,
                           const Progress& progress, std::vector<EvalPoint> curve) {
  const int64_t every = progress.fn ? progress.every : 0;
  const int64_t eval_every = s.options.eval_every;
  // A stateful environment runs the training episode on a clone holding the session's
  // continuous state (the caller's object and the evaluations' clones stay apart from it).
  const std::unique_ptr<Environment> own = env.stateful() ? env.clone() : nullptr;
  if (own) own->load_state(s.state, s.env_state);
  Episode ep(own ? *own : env);
  ep.resume(s.state, s.episode_steps, "the training episode's");
  // The session keeps the continuous state of the episode after its last completed step.
  const auto keep_state = [&] {
    if (own) s.env_state = own->save_state();
  };
  bool stop = false;
  // After a step, in state `state` `episode_steps` into its episode: the session is current
  // again; then the evaluation and the progress callback, which may cancel between two steps.
  const auto finish_step = [&](int32_t state, int32_t episode_steps) {
    s.state = state;
    s.episode_steps = episode_steps;
    ++s.done;
    if (eval_every > 0 && s.done % eval_every == 0) {
      const EvalPoint p = evaluate_point(agent, env, tables, s, s.done);
      curve.push_back(p);
      if (on_eval && !on_eval(p)) stop = true;
    }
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
    if (tables && !agent.needs_next_action()) {
      // The off-policy loop over tables: fused with the algorithm's update when its registration
      // provides a hook that takes this agent, else with Agent::apply.
      TableLoop loop =
          TableLoopAccess::make(*tables, s, steps, {&agent, &env, &on_eval, &progress, &curve});
      const AlgorithmSpec* spec = find_algorithm(agent.algorithm());
      if (spec == nullptr || spec->train_tables == nullptr || !spec->train_tables(agent, loop)) {
        loop.run(agent, [&](size_t i, int32_t st, int32_t a) {
          TableLoop::apply(agent, loop.transition(i, st, a));
        });
      }
    } else if (!agent.needs_next_action()) {
      // Off-policy: a is chosen at the start of each step; the update does not see a'.
      for (int64_t t = 0; t < steps && !stop; ++t) {
        const int32_t st = ep.state();
        const int32_t a = agent.act(st, explore);
        const Episode::Outcome o = ep.step(a, dynamics);
        Transition tr{st, a, o.reward, o.state, o.terminated};
        tr.catastrophe = o.catastrophe;
        agent.update(tr);
        s.catastrophes += o.catastrophe ? 1 : 0;
        if (!ep.active()) ep.reset(dynamics);
        finish_step(ep.state(), ep.steps());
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
        tr.catastrophe = o.catastrophe;
        if (!o.terminated) {
          tr.next_action = agent.act(o.state, explore);
          const auto row = agent.q().row(o.state);
          tr.next_greedy = row(tr.next_action) == row.maxCoeff();
        }
        agent.update(tr);
        s.catastrophes += o.catastrophe ? 1 : 0;
        if (!ep.active()) {
          ep.reset(dynamics);
          s.next_action = agent.act(ep.state(), explore);
        } else {
          s.next_action = tr.next_action;
        }
        finish_step(ep.state(), ep.steps());
      }
    }
  } catch (const Error& e) {
    // A cancellation comes after a completed step: the session is whole.
    if (e.code() == ErrorCode::Cancelled) {
      keep_state();
      s.broken = false;
    }
    throw;
  }
  keep_state();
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
  const std::optional<Tables> tables = tabulate(env);
  std::vector<EvalPoint> curve;
  bool stop = false;
  if (options.eval_every > 0 && options.eval_at_start) {
    const EvalPoint p = evaluate_point(agent, env, tables, s, 0);
    curve.push_back(p);
    if (on_eval && !on_eval(p)) stop = true;
  }
  // The first training episode (on a clone for a stateful environment, whose continuous state the
  // session keeps).
  const std::unique_ptr<Environment> own = env.stateful() ? env.clone() : nullptr;
  Episode ep(own ? *own : env);
  s.state = ep.reset(s.dynamics);
  s.episode_steps = 0;
  s.env_state = own ? own->save_state() : std::vector<double>();
  s.broken = false;
  if (stop) return curve;
  return run(agent, env, tables, s, options.steps, on_eval, progress, std::move(curve));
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
  return run(agent, env, tabulate(env), session, steps, on_eval, progress, {});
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
             {"train.seed", VT::Int, int64_t{0}, "seed of the run's random streams, 0 .. 2^64-1"},
         })

}  // namespace xsq
