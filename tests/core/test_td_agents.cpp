// SARSA, Expected SARSA and Double Q-learning and their XSQ variants
// (core/src/algorithms/sarsa.cpp, expected_sarsa.cpp, double_q.cpp): single updates computed by
// hand (Expected SARSA with ties, Double Q with both role draws), SARSA's terminal and truncated
// steps through the training loop, Double Q's role stream, and the `visits` threshold policy
// through an agent. The invariants against the bases over whole runs are in
// test_agents_invariants.cpp.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "algorithms/double_q.hpp"
#include "algorithms/expected_sarsa.hpp"
#include "algorithms/sarsa.hpp"
#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::constant_epsilon;
using xsq::test::error_of;
using xsq_test::id_features;
using xsq_test::Table;

namespace {

Transition with_next(int32_t s, int32_t a, double r, int32_t s2, int32_t a2) {
  Transition t{s, a, r, s2, false};
  t.next_action = a2;
  return t;
}

// One state feature per state, one action; a chain reset to 0 by `reset`, stepped by `step`.
CallbackEnvironment chain(int32_t states, int32_t max_steps, CallbackEnvironment::StepFn step) {
  return CallbackEnvironment(
      id_features(states), id_features(1), max_steps, [](Rng&) { return int32_t{0}; },
      std::move(step));
}

TrainOptions no_eval(int64_t steps) {
  TrainOptions o;
  o.steps = steps;
  o.eval_every = 0;
  o.seed = 3;
  return o;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// SARSA

TEST(Sarsa, StepsByHand) {
  Sarsa a(3, 2, 0.5, 0.9, constant_epsilon(0.0), "sarsa", std::nullopt);
  a.q()(1, 0) = 2.0;
  a.q()(1, 1) = 4.0;
  a.update(with_next(0, 0, 1.0, 1, 0));  // y = 1 + 0.9 * Q(1, 0), not max = 4
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 0.5 * 2.8);
  a.update(with_next(0, 1, 0.0, 1, 1));  // y = 0.9 * 4
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 0.5 * 3.6);
  a.update({1, 0, -1.0, 2, true});  // terminal: y = r, no next action needed
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.0 + 0.5 * (-1.0 - 2.0));
  EXPECT_NE(error_of(
                [&] {
                  a.update({0, 0, 0.0, 1, false});
                },
                ErrorCode::InvalidArgument)
                .find("next_action"),
            std::string::npos);
  EXPECT_EQ(a.steps(), 3);
}

TEST(Sarsa, TerminalStepsThroughTheTrainingLoop) {
  // 0 -> 1 (reward 0), 1 -> 2 terminal (reward 1); never truncated.
  CallbackEnvironment env = chain(3, 0, [](int32_t s, int32_t, Rng&) {
    return s == 0 ? StepResult{1, 0.0, false} : StepResult{2, 1.0, true};
  });
  Config c;
  c.set("alpha", 0.5);
  c.set("gamma", 0.9);
  auto a = make_agent("sarsa", env, c);
  train(*a, env, no_eval(10));
  double q0 = 0.0, q1 = 0.0;  // the one action's values, episode by episode
  for (int e = 0; e < 5; ++e) {
    q0 += 0.5 * (0.0 + 0.9 * q1 - q0);  // a' of state 1 is the one action
    q1 += 0.5 * (1.0 - q1);             // terminal: y = r
  }
  EXPECT_DOUBLE_EQ(a->q()(0, 0), q0);
  EXPECT_DOUBLE_EQ(a->q()(1, 0), q1);
  EXPECT_EQ(a->q()(2, 0), 0.0);
}

TEST(Sarsa, TruncationBootstrapsThroughTheTrainingLoop) {
  // 0 -> 0 with reward 1, truncated after every step: y = 1 + gamma * Q(0, a'), so Q rises toward
  // 1 / (1 - gamma) = 10 instead of stopping at 1 as a terminal step would.
  CallbackEnvironment env = chain(1, 1, [](int32_t, int32_t, Rng&) {
    return StepResult{0, 1.0, false};
  });
  Config c;
  c.set("alpha", 0.5);
  c.set("gamma", 0.9);
  for (const char* name : {"sarsa", "xsq_sarsa", "expected_sarsa", "double_q"}) {
    Config cc = c;
    if (std::string(name) == "xsq_sarsa") cc.set("similarity", std::string("test_diagonal"));
    auto a = make_agent(name, env, cc, xsq_test::test_factory());
    train(*a, env, no_eval(40));
    if (std::string(name) == "double_q") {
      EXPECT_GT(a->q()(0, 0), 2.0) << name;  // each table bootstraps on the other
      continue;
    }
    double q = 0.0;
    for (int t = 0; t < 40; ++t) q += 0.5 * (1.0 + 0.9 * q - q);
    EXPECT_DOUBLE_EQ(a->q()(0, 0), q) << name;
    EXPECT_GT(q, 8.0);  // a terminal step would have stopped at 1
  }
}

// ---------------------------------------------------------------------------------------------
// Expected SARSA

TEST(ExpectedSarsa, ExpectedValueSpreadsTheGreedyMassOverTies) {
  const double row[] = {3.0, 3.0, 0.0};
  // pi = (0.2/3 + 0.4, 0.2/3 + 0.4, 0.2/3): 2 * 3 * (0.2/3 + 0.4) = 2.8
  EXPECT_DOUBLE_EQ(expected_value(row, 3, 0.2), 2.8);
  EXPECT_DOUBLE_EQ(expected_value(row, 3, 0.0), 3.0);
  EXPECT_DOUBLE_EQ(expected_value(row, 3, 1.0), 2.0);
  const double one[] = {-1.5};
  EXPECT_DOUBLE_EQ(expected_value(one, 1, 0.7), -1.5);
}

TEST(ExpectedSarsa, StepsByHandAtTheCurrentEpsilon) {
  EpsilonSchedule e;
  e.kind = EpsilonSchedule::Kind::Linear;
  e.start = 1.0;
  e.end = 0.0;
  e.steps = 2;  // epsilon 1 at step 0, 0.5 at step 1, 0 from step 2
  ExpectedSarsa a(3, 3, 0.5, 0.9, e, "expected_sarsa", std::nullopt);
  a.q()(1, 0) = 3.0;
  a.q()(1, 1) = 3.0;
  a.q()(1, 2) = 0.0;
  a.update({0, 0, 1.0, 1, false});  // epsilon 1: y = 1 + 0.9 * mean = 2.8
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 0.5 * 2.8);
  a.update({0, 1, 1.0, 1, false});  // epsilon 0.5: E = 0.5 * 2 + 0.5 * 3 = 2.5 (ties: 1/6 + 1/4)
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 0.5 * (1.0 + 0.9 * 2.5));
  a.update({0, 2, 1.0, 1, false});  // epsilon 0: the max
  EXPECT_DOUBLE_EQ(a.q()(0, 2), 0.5 * (1.0 + 0.9 * 3.0));
  a.update({1, 2, 2.0, 0, true});  // terminal: y = r
  EXPECT_DOUBLE_EQ(a.q()(1, 2), 1.0);
}

// ---------------------------------------------------------------------------------------------
// Double Q-learning

namespace {
DoubleQLearning double_q(int64_t seed) {
  DoubleQLearning a(3, 3, 0.5, 0.9, constant_epsilon(0.0), seed, "double_q", std::nullopt);
  a.table_a().row(1) << 1.0, 5.0, 5.0;  // argmax ties: the lowest index, action 1
  a.table_b().row(1) << 2.0, 3.0, 7.0;
  a.table_b()(0, 0) = 1.0;
  a.refresh_q();
  return a;
}
}  // namespace

TEST(DoubleQ, BothRoleDrawsByHand) {
  bool seen_a = false, seen_b = false;
  for (int64_t seed = 0; seed < 64 && !(seen_a && seen_b); ++seed) {
    DoubleQLearning a = double_q(seed);
    a.update({0, 0, 1.0, 1, false});
    if (a.last_updated_a()) {
      seen_a = true;  // a* = argmax A(1, .) = 1 (tie 1, 2); y = 1 + 0.9 * B(1, 1) = 3.7
      EXPECT_DOUBLE_EQ(a.table_a()(0, 0), 0.5 * 3.7);
      EXPECT_EQ(a.table_b()(0, 0), 1.0);
      EXPECT_DOUBLE_EQ(a.q()(0, 0), 0.5 * (0.5 * 3.7 + 1.0));
    } else {
      seen_b = true;  // a* = argmax B(1, .) = 2; y = 1 + 0.9 * A(1, 2) = 5.5
      EXPECT_EQ(a.table_a()(0, 0), 0.0);
      EXPECT_DOUBLE_EQ(a.table_b()(0, 0), 1.0 + 0.5 * (5.5 - 1.0));
      EXPECT_DOUBLE_EQ(a.q()(0, 0), 0.5 * (1.0 + 0.5 * 4.5));
    }
    EXPECT_EQ(a.q()(1, 2), 6.0);      // (A + B) / 2 elsewhere, unchanged
    a.update({2, 1, -2.0, 0, true});  // terminal: y = r in the table drawn
    const QTable& x = a.last_updated_a() ? a.table_a() : a.table_b();
    EXPECT_DOUBLE_EQ(x(2, 1), -1.0);
    EXPECT_DOUBLE_EQ(a.q()(2, 1), -0.5);
  }
  EXPECT_TRUE(seen_a && seen_b);
}

TEST(DoubleQ, RolesComeFromTheAgentsOwnStream) {
  for (int64_t seed : {0, 1, 12345}) {
    DoubleQLearning a = double_q(seed);
    Rng expected(derive_seed(static_cast<uint64_t>(seed), DoubleQLearning::kDoubleQStream));
    for (int i = 0; i < 200; ++i) {
      a.update({i % 3, i % 2, 0.5, (i + 1) % 3, i % 7 == 0});
      EXPECT_EQ(a.last_updated_a(), expected.bounded(2) == 0) << seed << " " << i;
    }
  }
  // Through make_agent: the `seed` key; the same seed, the same tables; another, other draws.
  GridWorld w = GridWorld::scenario(1);
  const auto trained = [&](const char* name, int64_t seed) {
    Config c;
    c.set("seed", seed);
    c.set("similarity", std::string("test_inverse_distance"));
    auto a = make_agent(name, w, c, xsq_test::test_factory());
    TrainOptions o = no_eval(3000);
    train(*a, w, o);
    return a;
  };
  for (const char* name : {"double_q", "xsq_double_q"}) {
    auto a = trained(name, 4), b = trained(name, 4), c = trained(name, 5);
    auto& da = dynamic_cast<DoubleQLearning&>(*a);
    auto& db = dynamic_cast<DoubleQLearning&>(*b);
    auto& dc = dynamic_cast<DoubleQLearning&>(*c);
    EXPECT_EQ(da.table_a(), db.table_a()) << name;
    EXPECT_EQ(da.table_b(), db.table_b()) << name;
    EXPECT_EQ(a->q(), b->q()) << name;
    EXPECT_NE(da.table_a(), dc.table_a()) << name;
    EXPECT_EQ(a->parameters()[6].first, "seed");
  }
}

TEST(DoubleQ, LeavesTheTrainingLoopsStreamsAlone) {
  // With epsilon = 1 every action is drawn from the loop's exploration stream whatever the table
  // holds, so a q run and a double_q run with the same train.seed take the same actions in the same
  // states if and only if double_q draws its roles from its own stream. (With epsilon < 1 the
  // greedy actions depend on the tables, which differ, so nothing more is comparable.)
  GridWorld w = GridWorld::scenario(1);
  const auto path = [&](const char* name) {
    std::vector<int32_t> seen;
    CallbackEnvironment env(
        w.state_features(), w.action_features(), w.max_steps(),
        [&](Rng& rng) { return w.reset(rng); },
        [&](int32_t s, int32_t a, Rng& rng) {
          seen.push_back(s * w.num_actions() + a);
          return w.step(s, a, rng);
        });
    Config c;
    c.set("epsilon.schedule", std::string("constant"));
    c.set("epsilon.start", 1.0);
    auto agent = make_agent(name, env, c);
    train(*agent, env, no_eval(2000));
    return seen;
  };
  const std::vector<int32_t> q = path("q");
  ASSERT_EQ(q.size(), 2000u);
  EXPECT_EQ(path("double_q"), q);
  EXPECT_EQ(path("expected_sarsa"), q);
}

// ---------------------------------------------------------------------------------------------
// The xsq_* variants: one step by hand

TEST(XsqVariants, PropagateTheirBasesTargetAndTd) {
  // Three states, one action: f(0,1) = 0.8, f(0,2) = 0.6; constant threshold 0.5, target rule.
  auto f = std::make_shared<Table>(
      1, std::vector<std::vector<double>>{{1.0, 0.8, 0.6}, {0.8, 1.0, 0.3}, {0.6, 0.3, 1.0}});
  XsqParams p;
  p.clip = 0.4;
  p.iota = 1e-5;
  p.threshold.kind = ThresholdKind::Constant;
  p.threshold.delta0 = 0.5;
  const auto prop = [&] { return XsqPropagator(id_features(3), id_features(1), f, p, {}); };
  Sarsa s(3, 1, 0.5, 0.9, constant_epsilon(0.0), "xsq_sarsa", prop());
  s.q()(1, 0) = 2.0;
  s.update(with_next(0, 0, 1.0, 1, 0));  // y = 2.8, td = 2.8
  EXPECT_DOUBLE_EQ(s.q()(0, 0), 1.4);
  // neighbour 1: beta = 0.5 * 0.8 * 2.8 / (0.8 + iota) > c: 2 + 0.4 * 0.8
  EXPECT_DOUBLE_EQ(s.q()(1, 0), 2.0 + 0.4 * 0.8);
  // neighbour 2: beta = 0.5 * 0.6 * 2.8 / (2.8 + iota) < c
  EXPECT_DOUBLE_EQ(s.q()(2, 0), 0.5 * 0.6 * 2.8 / (2.8 + 1e-5) * 2.8);
  EXPECT_EQ(s.propagator()->last_propagated(), 2u);

  DoubleQLearning d(3, 1, 0.5, 0.9, constant_epsilon(0.0), 0, "xsq_double_q", prop());
  d.table_a()(1, 0) = 2.0;
  d.table_b()(1, 0) = 2.0;
  d.refresh_q();
  d.update({0, 0, 1.0, 1, false});  // y = 1 + 0.9 * 2 in either table, td = 2.8
  const QTable& x = d.last_updated_a() ? d.table_a() : d.table_b();
  const QTable& other = d.last_updated_a() ? d.table_b() : d.table_a();
  EXPECT_DOUBLE_EQ(x(0, 0), 1.4);
  EXPECT_DOUBLE_EQ(x(1, 0), 2.0 + 0.4 * 0.8);
  EXPECT_EQ(other(1, 0), 2.0);  // only the table updated receives the propagation
  EXPECT_DOUBLE_EQ(d.q()(1, 0), 0.5 * (2.0 + 0.4 * 0.8 + 2.0));
  EXPECT_DOUBLE_EQ(d.q()(2, 0), 0.5 * x(2, 0));
}

// ---------------------------------------------------------------------------------------------
// The visits threshold policy through an agent

TEST(VisitsThreshold, PerPairThresholdRisesWithItsOwnVisits) {
  // f(0,1) = 0.8: propagated while delta(0) <= 0.8. delta0 = 0.5, delta_end = 1, n_conf = 4:
  // delta after k visits = 0.5, 0.625, 0.75, 0.875, 1.
  auto f = std::make_shared<Table>(1, std::vector<std::vector<double>>{{1.0, 0.8}, {0.8, 1.0}});
  XsqParams p;
  p.threshold.kind = ThresholdKind::Visits;
  p.threshold.delta0 = 0.5;
  p.threshold.delta_end = 1.0;
  p.threshold.n_conf = 4;
  XSQLearning a(id_features(2), id_features(1), 0.5, 0.9, constant_epsilon(0.0), f, p);
  const std::vector<size_t> want = {1, 1, 1, 0, 0};
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(a.propagator()->visits(0), static_cast<int64_t>(k));
    a.update({0, 0, 1.0, 0, true});
    EXPECT_EQ(a.last_propagated(), want[k]) << k;
  }
  // Pair 1 has its own count: its first visit propagates at delta0 again.
  a.update({1, 0, 1.0, 0, true});
  EXPECT_EQ(a.last_propagated(), 1u);
  EXPECT_EQ(a.propagator()->visits(1), 1);
  EXPECT_EQ(a.propagator()->visits(0), 5);
}
