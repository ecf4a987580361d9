#include "xsq/core/training.hpp"

#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {
using VT = ValueType;

// A deterministic environment's model as tables (Environment::deterministic): pair id s|A| + a.
struct Tables {
  int32_t num_actions = 0, start = 0, max_steps = 0;
  std::vector<int32_t> next;
  std::vector<double> reward;
  std::vector<uint8_t> terminal;
};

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
  std::vector<Outcome> out;
  for (int32_t s = 0; s < ns; ++s)
    for (int32_t a = 0; a < na; ++a) {
      m->outcomes(s, a, out);
      if (out.size() != 1) return std::nullopt;
      t.next.push_back(out[0].next_state);
      t.reward.push_back(out[0].reward);
      t.terminal.push_back(out[0].terminated ? 1 : 0);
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
    for (int32_t len = 1;; ++len) {
      const int32_t i = s * na + argmax_random_tie(q + static_cast<ptrdiff_t>(s) * na, na, rng);
      ret += w.reward[static_cast<size_t>(i)];
      if (w.terminal[static_cast<size_t>(i)] != 0 || len >= w.max_steps) break;
      s = w.next[static_cast<size_t>(i)];
    }
    total += ret;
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

// What train()'s fused loop needs of an agent besides its public members.
class TrainingAccess {
 public:
  static void count_step(Agent& agent) { ++agent.steps_; }
};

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
  // A deterministic environment steps through tables (the same outcomes, no draw either way).
  const std::optional<Tables> tables = tabulate(env);
  std::vector<EvalPoint> curve;
  // Reserved up front, within a bound: a run of 10^12 steps must not ask for its whole curve.
  if (options.eval_every > 0)
    curve.reserve(static_cast<size_t>(
        std::min<int64_t>(options.steps / options.eval_every + 2, int64_t{1} << 16)));
  uint64_t eval_index = 0;
  bool stop = false;
  const auto evaluate = [&](int64_t step) {
    Rng rng(derive_seed(options.seed, 3, eval_index++));
    const EvalPoint p{step, tables
                                ? evaluate_greedy_tables(agent, *tables, options.eval_episodes, rng)
                                : evaluate_greedy(agent, env, options.eval_episodes, rng)};
    curve.push_back(p);
    if (on_eval && !on_eval(p)) stop = true;
  };

  if (options.eval_every > 0 && options.eval_at_start) evaluate(0);
  if (tables && !agent.needs_next_action()) {
    // The off-policy loop over tables: reset and step draw nothing from `dynamics`.
    const Tables& w = *tables;
    const int32_t na = w.num_actions;
    int32_t s = w.start, len = 0;
    auto* ql = dynamic_cast<QLearning*>(&agent);
    for (int64_t t = 0; t < options.steps && !stop; ++t) {
      int32_t a;
      if (ql != nullptr) {
        // Q-learning fused: Agent::act and Agent::update without their id checks (the ids come
        // from the tables) and without the virtual call.
        double* q = ql->q().data();
        a = epsilon_greedy(q + static_cast<ptrdiff_t>(s) * na, na, ql->epsilon(), explore);
        const auto i = static_cast<size_t>(s * na + a);
        const int32_t next = w.next[i];
        const double r = w.reward[i];
        double y = r;
        if (w.terminal[i] == 0)
          y = r + ql->gamma() * max_value(q + static_cast<ptrdiff_t>(next) * na, na);
        q[i] += ql->alpha() * (y - q[i]);
        TrainingAccess::count_step(*ql);
      } else {
        a = agent.act(s, explore);
        const auto i = static_cast<size_t>(s * na + a);
        agent.update({s, a, w.reward[i], w.next[i], w.terminal[i] != 0});
      }
      const auto i = static_cast<size_t>(s * na + a);
      if (w.terminal[i] != 0 || ++len >= w.max_steps) {
        s = w.start;
        len = 0;
      } else {
        s = w.next[i];
      }
      if (options.eval_every > 0 && (t + 1) % options.eval_every == 0) evaluate(t + 1);
      poll(t + 1);
    }
    return curve;
  }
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
