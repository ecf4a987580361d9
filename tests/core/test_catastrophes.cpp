// Catastrophes (docs/algorithms.md, "Catastrophes"): the flag of every built-in environment that
// has one, the "xsq-mdp 2" format that carries it, the training loop's counts on hand-made MDPs for
// every algorithm, and the safe propagation rule on hand-computed updates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/mdp_file.hpp"
#include "xsq/core/training.hpp"

namespace {
using namespace xsq;
using xsq::test::error_of;

// ---------------------------------------------------------------------------------------------
// The flag of the built-in environments

std::unique_ptr<Environment> env_named(const std::string& name, Config cfg = Config()) {
  return make_environment(name, cfg);
}

// The outcomes of (state, action) of `env`'s model.
std::vector<Outcome> outcomes_of(const Environment& env, int32_t state, int32_t action) {
  std::vector<Outcome> out;
  env.model()->outcomes(state, action, out);
  return out;
}

TEST(Catastrophe, CliffwalkingsCliffIsOneAndNothingElse) {
  auto env = env_named("cliffwalking");
  Rng rng(1);
  // From the start (3, 0) east is the cliff; north is not.
  const StepResult cliff = env->step(36, 1, rng);
  EXPECT_EQ(cliff.next_state, 36);
  EXPECT_EQ(cliff.reward, -100.0);
  EXPECT_TRUE(cliff.catastrophe);
  EXPECT_FALSE(env->step(36, 0, rng).catastrophe);
  int flagged = 0;
  for (int32_t s = 0; s < env->num_states(); ++s)
    for (int32_t a = 0; a < 4; ++a) {
      const std::vector<Outcome> out = outcomes_of(*env, s, a);
      ASSERT_EQ(out.size(), 1u);
      EXPECT_EQ(out[0].catastrophe, out[0].reward == -100.0) << s << " " << a;
      EXPECT_EQ(env->step(s, a, rng).catastrophe, out[0].catastrophe);
      flagged += out[0].catastrophe ? 1 : 0;
    }
  // Exactly the steps into the cliff (its -100) are flagged.
  EXPECT_GT(flagged, 0);
}

TEST(Catastrophe, FrozenLakesHolesAreCatastrophesAndTheGoalIsNot) {
  for (const bool slippery : {false, true}) {
    Config cfg;
    cfg.set("env.frozenlake.slippery", slippery);
    auto env = env_named("frozenlake", cfg);
    const std::vector<std::string> map = env->layout();
    for (int32_t s = 0; s < env->num_states(); ++s)
      for (int32_t a = 0; a < 4; ++a)
        for (const Outcome& o : outcomes_of(*env, s, a)) {
          const char from = map[static_cast<size_t>(s / 4)][static_cast<size_t>(s % 4)];
          const char to =
              map[static_cast<size_t>(o.next_state / 4)][static_cast<size_t>(o.next_state % 4)];
          // A terminal state's own outcome (it stays) is no new catastrophe.
          const bool expected = to == 'H' && from != 'H' && from != 'G';
          EXPECT_EQ(o.catastrophe, expected) << s << " " << a << " -> " << o.next_state;
        }
  }
  // State 4 (1, 0) east is (1, 1), a hole.
  Config cfg;
  cfg.set("env.frozenlake.slippery", false);
  auto env = env_named("frozenlake", cfg);
  Rng rng(0);
  const StepResult r = env->step(4, 2, rng);
  EXPECT_EQ(r.next_state, 5);
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(r.catastrophe);
}

TEST(Catastrophe, TheGridsCliffCellsAreCatastrophes) {
  const GridWorld w = GridWorld::scenario(3);
  int flagged = 0;
  Rng rng(2);
  for (int32_t s = 0; s < w.num_states(); ++s)
    for (int32_t a = 0; a < w.num_actions(); ++a) {
      const StepResult r = w.move(s, a);
      // A step into a cliff cell goes back to the start with the step reward: the only way back
      // to the start from a cell that is not next to it.
      if (r.catastrophe) {
        ++flagged;
        EXPECT_EQ(r.next_state, w.start_state());
        EXPECT_FALSE(r.terminated);
      }
      std::vector<Outcome> out;
      w.outcomes(s, a, out);
      ASSERT_EQ(out.size(), 1u);
      EXPECT_EQ(out[0].catastrophe, r.catastrophe);
    }
  EXPECT_GT(flagged, 0);
}

TEST(Catastrophe, CartPolesFailureIsOneTheOtherControlTasksHaveNone) {
  // Pushing right all along: the pole falls (a termination) after a few steps.
  auto cart = env_named("cartpole");
  Rng rng(3);
  Episode ep(*cart);
  ep.reset(rng);
  Episode::Outcome o{};
  int steps = 0;
  while (ep.active()) {
    o = ep.step(1, rng);
    ++steps;
    if (ep.active()) {
      EXPECT_FALSE(o.catastrophe);
    }
  }
  EXPECT_TRUE(o.terminated);
  EXPECT_TRUE(o.catastrophe);
  EXPECT_LT(steps, 50);
  // MountainCar's termination is its goal; taxi has no catastrophe.
  for (const char* name : {"mountaincar", "acrobot", "pendulum"}) {
    auto env = env_named(name);
    Episode e(*env);
    e.reset(rng);
    for (int i = 0; i < 300 && e.active(); ++i)
      EXPECT_FALSE(e.step(i % 2, rng).catastrophe) << name;
  }
  auto taxi = env_named("taxi");
  for (int32_t s = 0; s < taxi->num_states(); ++s)
    for (int32_t a = 0; a < taxi->num_actions(); ++a)
      for (const Outcome& out : outcomes_of(*taxi, s, a)) EXPECT_FALSE(out.catastrophe);
}

// ---------------------------------------------------------------------------------------------
// The MDP format's version 2

// 0 -a0-> 1 (a catastrophe, going on); 0 -a1-> 2 (ends); 1 -a0-> 2 (ends, a catastrophe) or 0
// (1/2 each); 1 -a1-> 2 (ends).
const char* kFlagged = R"(xsq-mdp 2
states 3 1
actions 2 0
max_steps 20
state 0 0
state 1 0.5
state 2 1
terminal 2
start 0 1
t 0 0  1 1 -5 2
t 0 1  1 2 1 1
t 1 0  0.5 2 -10 3  0.5 0 0 0
t 1 1  1 2 2 1
)";

TEST(MdpVersion2, FlagsAreReadAndWrittenBack) {
  const TabularMdp m = parse_mdp(kFlagged, "m.mdp");
  std::vector<Outcome> out;
  m.outcomes(0, 0, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].catastrophe);
  EXPECT_FALSE(out[0].terminated);
  m.outcomes(1, 0, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].catastrophe);
  EXPECT_TRUE(out[0].terminated);
  EXPECT_FALSE(out[1].catastrophe);
  m.outcomes(0, 1, out);
  EXPECT_FALSE(out[0].catastrophe);
  // step() returns the flag of the outcome it draws.
  TabularMdp copy = m;
  Rng rng(5);
  EXPECT_TRUE(copy.step(0, 0, rng).catastrophe);
  // The writer says version 2 and the flags; read back, the model is the same.
  const std::string text = write_mdp_string(m);
  EXPECT_EQ(text.rfind("xsq-mdp 2\n", 0), 0u) << text;
  const TabularMdp back = parse_mdp(text, "back.mdp");
  for (int32_t s = 0; s < 2; ++s)
    for (int32_t a = 0; a < 2; ++a) {
      std::vector<Outcome> x, y;
      m.outcomes(s, a, x);
      back.outcomes(s, a, y);
      ASSERT_EQ(x.size(), y.size());
      for (size_t i = 0; i < x.size(); ++i) {
        EXPECT_EQ(x[i].catastrophe, y[i].catastrophe);
        EXPECT_EQ(x[i].terminated, y[i].terminated);
        EXPECT_EQ(x[i].reward, y[i].reward);
      }
    }
}

TEST(MdpVersion2, AModelWithoutCatastrophesIsWrittenInVersion1) {
  Config cfg;
  auto taxi = env_named("taxi", cfg);
  EXPECT_EQ(write_mdp_string(*taxi).rfind("xsq-mdp 1\n", 0), 0u);
  // One with them is written in version 2, and reads back with the same flags.
  auto cliff = env_named("cliffwalking");
  const std::string text = write_mdp_string(*cliff);
  EXPECT_EQ(text.rfind("xsq-mdp 2\n", 0), 0u);
  const TabularMdp back = parse_mdp(text, "cliff.mdp");
  for (int32_t s = 0; s < cliff->num_states(); ++s)
    for (int32_t a = 0; a < 4; ++a) {
      if (back.is_terminal(s)) continue;
      EXPECT_EQ(outcomes_of(back, s, a)[0].catastrophe, outcomes_of(*cliff, s, a)[0].catastrophe);
    }
}

TEST(MdpVersion2, BadFlagsAreRefusedNamingTheLine) {
  std::string text = kFlagged;
  text.replace(text.find("1 1 -5 2"), 8, "1 1 -5 4");
  EXPECT_EQ(error_of([&] { parse_mdp(text, "m.mdp"); }, ErrorCode::Parse),
            "m.mdp: line 10: t flags: 4 outside [0, 3]");
  // Version 1 has no flag 2.
  std::string v1 = kFlagged;
  v1.replace(0, 9, "xsq-mdp 1");
  EXPECT_EQ(error_of([&] { parse_mdp(v1, "m.mdp"); }, ErrorCode::Parse),
            "m.mdp: line 10: t terminated: 2 outside [0, 1]");
  // A step into a terminal state must terminate: flags 2 alone is not enough.
  std::string into = kFlagged;
  into.replace(into.find("0.5 2 -10 3"), 11, "0.5 2 -10 2");
  EXPECT_EQ(error_of([&] { parse_mdp(into, "m.mdp"); }, ErrorCode::Parse),
            "m.mdp: line 12: t flags: state 1, action 0: a step into the terminal state 2 must "
            "terminate (flags 1 or 3)");
  std::string v3 = kFlagged;
  v3.replace(0, 9, "xsq-mdp 3");
  EXPECT_EQ(error_of([&] { parse_mdp(v3, "m.mdp"); }, ErrorCode::Parse),
            "m.mdp: line 1: header: unsupported version '3' (this library reads versions 1 and 2)");
}

// ---------------------------------------------------------------------------------------------
// Counts in training

// One action. 0 -> 1 -> 2 (terminal): the step into 2 a catastrophe when `last_flagged`, the
// first step too when `first_flagged`. Each episode is 2 steps long.
std::string chain(bool first_flagged, bool last_flagged, bool two_outcomes) {
  std::string t =
      "xsq-mdp 2\nstates 3 1\nactions 1 0\nmax_steps 10\nstate 0 0\nstate 1 0.5\n"
      "state 2 1\nterminal 2\nstart 0 1\n";
  const std::string f0 = first_flagged ? "2" : "0";
  const std::string f1 = last_flagged ? "3" : "1";
  // Two outcomes of the same kind (a draw, no table loop) or one.
  t += two_outcomes ? "t 0 0  0.5 1 -1 " + f0 + "  0.5 1 -1 " + f0 + "\n"
                    : "t 0 0  1 1 -1 " + f0 + "\n";
  t += "t 1 0  1 2 -1 " + f1 + "\n";
  return t;
}

TEST(CatastropheCounts, EveryAlgorithmCountsTheFlaggedStepsOfATrainingRun) {
  for (const bool two : {false, true})
    for (const auto& [first, last] :
         {std::pair{false, true}, {true, true}, {true, false}, {false, false}}) {
      TabularMdp env = parse_mdp(chain(first, last, two), "chain.mdp");
      for (const std::string& name : agent_algorithms()) {
        Config cfg;
        cfg.set("similarity", std::string("test_inverse_distance"));
        auto agent = make_agent(name, env, cfg, xsq_test::test_factory());
        TrainOptions o;
        o.steps = 101;  // 50 whole episodes and the first step of the 51st
        o.eval_every = 10;
        o.eval_episodes = 1;
        TrainSession session;
        const std::vector<EvalPoint> curve = train(*agent, env, o, {}, {}, &session);
        const int64_t per_episode = (first ? 1 : 0) + (last ? 1 : 0);
        const int64_t expected = 50 * per_episode + (first ? 1 : 0);
        EXPECT_EQ(session.catastrophes, expected) << name << " " << first << last << two;
        ASSERT_EQ(curve.size(), 11u);
        for (const EvalPoint& p : curve) {
          // After k steps: k / 2 whole episodes and maybe the first step of one more.
          const int64_t k = p.step;
          const int64_t at = (k / 2) * per_episode + (k % 2 == 1 && first ? 1 : 0);
          EXPECT_EQ(p.catastrophes, at) << name << " at " << k;
        }
        // train_resume goes on counting.
        train_resume(*agent, env, session, 9);
        EXPECT_EQ(session.catastrophes, 55 * per_episode) << name;
      }
    }
}

TEST(CatastropheCounts, ACallbackEnvironmentsFlagIsCounted) {
  Matrix xs(2, 1);
  xs << 0, 1;
  Matrix ms(2, 1);
  ms << 0, 1;
  // Action 1 from 0 is a catastrophe that goes back to 0; action 0 goes on to 1, then back.
  CallbackEnvironment env(
      xs, ms, 5, [](Rng&) { return 0; },
      [](int32_t s, int32_t a, Rng&) {
        StepResult r{s == 0 ? (a == 1 ? 0 : 1) : 0, -1.0, false};
        r.catastrophe = s == 0 && a == 1;
        return r;
      });
  Config cfg;
  cfg.set("epsilon.schedule", std::string("constant"));
  cfg.set("epsilon.start", 1.0);  // uniform actions
  auto agent = make_agent("q", env, cfg);
  TrainOptions o;
  o.steps = 1000;
  o.eval_every = 0;
  TrainSession session;
  train(*agent, env, o, {}, {}, &session);
  // Replay the same exploration stream: the actions are uniform and the count is the number of
  // action-1 steps taken in state 0.
  Rng explore(derive_seed(o.seed, 1));
  int32_t state = 0, len = 0;
  int64_t expected = 0;
  for (int64_t t = 0; t < o.steps; ++t) {
    const int32_t a = agent->act(state, explore);      // epsilon 1: no greedy choice, any table
    const StepResult r = env.step(state, a, explore);  // the callback draws nothing
    expected += r.catastrophe ? 1 : 0;
    state = r.next_state;
    if (++len >= 5) {
      state = 0;
      len = 0;
    }
  }
  EXPECT_EQ(session.catastrophes, expected);
  EXPECT_GT(expected, 100);
  EXPECT_LT(expected, 500);
}

// ---------------------------------------------------------------------------------------------
// The safe propagation rule

// Three states, one action: f(0,1) = 0.8, f(0,2) = 0.6, f(1,2) = 0.6. The threshold falls from 1
// (step 0: no neighbour) to 0.5 (from step 1 on); its lowest is 0.5.
XSQLearning three_states(bool safe, bool lowest = true) {
  Matrix xs(3, 1);
  xs << 0, 1, 2;
  Matrix ms(1, 1);
  ms << 0;
  auto f = std::make_shared<xsq_test::Table>(
      1, std::vector<std::vector<double>>{{1.0, 0.8, 0.6}, {0.8, 1.0, 0.6}, {0.6, 0.6, 1.0}});
  XsqParams p;
  p.clip = 0.4;
  p.iota = 1e-5;
  p.safe = safe;
  p.safe_lowest = lowest;
  p.threshold.kind = ThresholdKind::Linear;
  p.threshold.delta0 = 1.0;
  p.threshold.delta_end = 0.5;
  p.threshold.steps = 1;
  EpsilonSchedule greedy;
  greedy.kind = EpsilonSchedule::Kind::Constant;
  greedy.start = 0.0;
  XSQLearning a(xs, ms, 0.5, 0.9, greedy, f, p);
  a.q()(0, 0) = 0.0;
  a.q()(1, 0) = 2.0;
  a.q()(2, 0) = -20.0;
  return a;
}

TEST(SafeRule, ACatastropheLowersItsNeighboursBeyondTheThresholdAndRaisesNone) {
  // Step 0 (threshold 1: the paper's rule reaches no neighbour): from 0, reward -10, terminated,
  // a catastrophe. y = -10, td = -10 - 0 = -10, Q(0) = 0 + 0.5 * -10 = -5.
  Transition t{0, 0, -10.0, 2, true};
  t.catastrophe = true;
  XSQLearning paper = three_states(false);
  paper.update(t);
  EXPECT_EQ(paper.q()(0, 0), -5.0);
  EXPECT_EQ(paper.q()(1, 0), 2.0);
  EXPECT_EQ(paper.q()(2, 0), -20.0);
  XSQLearning safe = three_states(true);
  safe.update(t);
  EXPECT_EQ(safe.q()(0, 0), -5.0);
  // Pair 1 (f = 0.8 >= 0.5, the threshold's lowest): y - Q = -12, beta = 0.5 * 0.8 * 10 /
  // (12 + 1e-5) = 0.33333306 (under the clip 0.4), Q(1) = 2 + 0.33333306 * -12 = -1.9999967.
  const double beta1 = 0.5 * 0.8 * 10.0 / (12.0 + 1e-5);
  EXPECT_NEAR(beta1, 0.333333055, 1e-9);
  EXPECT_EQ(safe.q()(1, 0), 2.0 + beta1 * -12.0);
  EXPECT_NEAR(safe.q()(1, 0), -1.99999667, 1e-8);
  // Pair 2 (f = 0.6): y - Q = -10 + 20 = +10, a rise: not made.
  EXPECT_EQ(safe.q()(2, 0), -20.0);
  EXPECT_TRUE(safe.propagator()->marked(0));
  EXPECT_FALSE(safe.propagator()->marked(1));
  EXPECT_FALSE(paper.propagator()->marked(0));  // no marks without the rule
}

TEST(SafeRule, ReachScheduleKeepsTheStepsThreshold) {
  // safe_reach = schedule: the catastrophe at step 0 (threshold 1) reaches no neighbour, but marks
  // its pair; at step 1 (threshold 0.5) a catastrophe from 1 lowers pair 0 and raises nothing.
  XSQLearning a = three_states(true, false);
  Transition t{0, 0, -10.0, 2, true};
  t.catastrophe = true;
  a.update(t);
  EXPECT_EQ(a.q()(0, 0), -5.0);
  EXPECT_EQ(a.q()(1, 0), 2.0);
  EXPECT_EQ(a.q()(2, 0), -20.0);
  EXPECT_TRUE(a.propagator()->marked(0));
  Transition u{1, 0, -4.0, 2, true};
  u.catastrophe = true;
  a.update(u);
  // y = -4, td = -6, Q(1) = 2 - 3 = -1. Pair 0 (f = 0.8): y - Q(0) = 1 > 0, a rise: not made.
  // Pair 2 (f = 0.6): y - Q(2) = 16, a rise: not made.
  EXPECT_EQ(a.q()(1, 0), -1.0);
  EXPECT_EQ(a.q()(0, 0), -5.0);
  EXPECT_EQ(a.q()(2, 0), -20.0);
  // From 2 (f(2, 1) = 0.6 >= 0.5): reward -30, y - Q(1) = -29: lowered by the paper's formula.
  Transition v{2, 0, -30.0, 2, true};
  v.catastrophe = true;
  a.update(v);
  const double beta = std::min(0.5 * 0.6 * 10.0 / (29.0 + 1e-5), 0.4);  // |td| = |-30 + 20|
  EXPECT_EQ(a.q()(1, 0), -1.0 + beta * -29.0);
}

TEST(SafeRule, NoPropagatedRiseIntoAPairWithACatastropheOfItsOwn) {
  XSQLearning safe = three_states(true);
  XSQLearning paper = three_states(false);
  Transition cat{0, 0, -10.0, 2, true};
  cat.catastrophe = true;
  safe.update(cat);
  paper.update(cat);
  // Step 1 (threshold 0.5): from 1, reward 5, terminated. For the safe agent Q(1) = -1.9999967:
  // y = 5, td = 6.9999967, Q(1) += 0.5 * td.
  const double q1 = safe.q()(1, 0);
  const double td = 5.0 - q1;
  const Transition t{1, 0, 5.0, 2, true};
  safe.update(t);
  EXPECT_EQ(safe.q()(1, 0), q1 + 0.5 * td);
  // Pair 0 (marked, f = 0.8): y - Q(0) = 10 > 0, a rise: not made.
  EXPECT_EQ(safe.q()(0, 0), -5.0);
  // Pair 2 (not marked, f = 0.6): y - Q(2) = 25, beta = 0.5 * 0.6 * td / (25 + 1e-5) = 0.084,
  // Q(2) = -20 + 0.084 * 25 = -17.9.
  const double beta2 = std::min(0.5 * 0.6 * td / (25.0 + 1e-5), 0.4);
  EXPECT_NEAR(beta2, 0.0839999, 1e-6);
  EXPECT_EQ(safe.q()(2, 0), -20.0 + beta2 * 25.0);
  // The paper's rule raises pair 0: Q(1) was 2, td = 3, y - Q(0) = 10, beta = 0.5 * 0.8 * 3 /
  // (10 + 1e-5) = 0.12, Q(0) = -5 + 0.12 * 10 = -3.8.
  paper.update(t);
  const double beta0 = std::min(0.5 * 0.8 * 3.0 / (10.0 + 1e-5), 0.4);
  EXPECT_EQ(paper.q()(0, 0), -5.0 + beta0 * 10.0);
  EXPECT_NEAR(paper.q()(0, 0), -3.8, 1e-5);
}

TEST(SafeRule, WithoutCatastrophesItIsThePapersRuleBitForBit) {
  // On taxi (no catastrophe) the safe rule changes nothing: the same Q-table and curve.
  const auto taxi = env_named("taxi");
  Config off, on;
  off.set("similarity", std::string("test_inverse_distance"));
  on = off;
  on.set("xsq.propagation.safe", true);
  TrainOptions o;
  o.steps = 3000;
  o.eval_every = 500;
  auto a = make_agent("xsq", *taxi, off, xsq_test::test_factory());
  auto b = make_agent("xsq", *taxi, on, xsq_test::test_factory());
  auto w1 = env_named("taxi"), w2 = env_named("taxi");
  TrainSession sa;
  const std::vector<EvalPoint> ca = train(*a, *w1, o, {}, {}, &sa);
  const std::vector<EvalPoint> cb = train(*b, *w2, o);
  EXPECT_EQ(sa.catastrophes, 0);
  EXPECT_EQ(a->q(), b->q());
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t i = 0; i < ca.size(); ++i) EXPECT_EQ(ca[i].mean_return, cb[i].mean_return);
  // parameters() reports the key's value.
  const auto value = [](const Agent& x) {
    for (const auto& kv : x.parameters())
      if (kv.first == "xsq.propagation.safe") return std::get<bool>(kv.second);
    ADD_FAILURE() << "no xsq.propagation.safe";
    return false;
  };
  EXPECT_FALSE(value(*a));
  EXPECT_TRUE(value(*b));
}

TEST(SafeRule, OnTheCliffItChangesTheRunAndStillLearns) {
  const GridWorld w = GridWorld::scenario(3);
  Config off, on;
  off.set("similarity", std::string("test_inverse_distance"));
  on = off;
  on.set("xsq.propagation.safe", true);
  TrainOptions o;
  o.steps = 5000;
  o.eval_every = 0;
  auto a = make_agent("xsq", w, off, xsq_test::test_factory());
  auto b = make_agent("xsq", w, on, xsq_test::test_factory());
  GridWorld w1 = w, w2 = w;
  TrainSession sa, sb;
  train(*a, w1, o, {}, {}, &sa);
  train(*b, w2, o, {}, {}, &sb);
  EXPECT_GT(sa.catastrophes, 0);  // scenario 3 has cliff cells
  EXPECT_GT(sb.catastrophes, 0);
  EXPECT_NE(a->q(), b->q());
}

}  // namespace
