// The similarity-based agents of docs/algorithms.md on hand-computed two- and three-state examples
// (terminal steps, truncation, ties, a neighbour already at the target, iota with a zero
// denominator), their creation by name from a configuration, and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/qlsmooth_act.hpp"
#include "algorithms/qlsmooth_obs.hpp"
#include "algorithms/qs_learning.hpp"
#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"
#include "xsq/core/value_iteration.hpp"

using namespace xsq;
using xsq_test::id_features;
using xsq_test::Table;

namespace {
using xsq::test::error_of;

EpsilonSchedule greedy() {
  EpsilonSchedule s;
  s.kind = EpsilonSchedule::Kind::Constant;
  s.start = 0.0;
  return s;
}

// Three states, one action: f(0,1) = 0.8, f(0,2) = 0.6, f(1,2) = 0.3.
std::shared_ptr<Table> three_state_table(double f01 = 0.8, double f02 = 0.6) {
  return std::make_shared<Table>(
      1, std::vector<std::vector<double>>{{1.0, f01, f02}, {f01, 1.0, 0.3}, {f02, 0.3, 1.0}});
}

XsqParams constant_threshold(double delta, Propagation rule = Propagation::Target) {
  XsqParams p;
  p.clip = 0.4;
  p.iota = 1e-5;
  p.propagation = rule;
  p.threshold.kind = ThresholdKind::Constant;
  p.threshold.delta0 = delta;
  return p;
}

XSQLearning three_state_xsq(const XsqParams& p, std::shared_ptr<Table> f = three_state_table()) {
  XSQLearning a(id_features(3), id_features(1), 0.5, 0.9, greedy(), f, p);
  a.q()(0, 0) = 1.0;
  a.q()(1, 0) = 2.0;
  a.q()(2, 0) = 0.0;
  return a;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// XSQ-Learning

TEST(Xsq, NonTerminalStepByHand) {
  XSQLearning a = three_state_xsq(constant_threshold(0.5));
  a.update({0, 0, 1.0, 1, false});
  // y = 1 + 0.9 * Q(1) = 2.8 (Q(1) before the step, although state 1 is also a neighbour).
  // td = 1.8; Q(0) = 1 + 0.5 * 1.8 = 1.9.
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.9);
  // Pair 1: f 0.8, y - Q = 0.8, beta = 0.5 * 0.8 * 1.8 / (0.8 + 1e-5) = 0.89999 -> clipped to 0.4:
  // Q = 2 + 0.4 * 0.8 = 2.32.
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.32);
  // Pair 2: f 0.6, y - Q = 2.8, beta = 0.5 * 0.6 * 1.8 / 2.80001 = 0.192856454... (not clipped):
  // Q = beta * 2.8 = 0.539998071...
  const double beta2 = 0.5 * 0.6 * 1.8 / (2.8 + 1e-5);
  EXPECT_DOUBLE_EQ(a.q()(2, 0), beta2 * 2.8);
  EXPECT_NEAR(a.q()(2, 0), 0.539998071, 1e-9);
  EXPECT_EQ(a.last_propagated(), 2u);
  EXPECT_EQ(a.steps(), 1);
}

TEST(Xsq, TdPropagationReading) {
  XSQLearning a = three_state_xsq(constant_threshold(0.5, Propagation::Td));
  a.update({0, 0, 1.0, 1, false});
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.9);
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.0 + 0.4 * 1.8);  // beta_clip * td
  EXPECT_DOUBLE_EQ(a.q()(2, 0), 0.5 * 0.6 * 1.8 / (2.8 + 1e-5) * 1.8);
}

TEST(Xsq, TerminalStepIgnoresTheNextState) {
  XSQLearning a = three_state_xsq(constant_threshold(0.5));
  a.q()(1, 0) = 2.0;
  a.update({0, 0, 5.0, 1, true});
  // y = 5, td = 4; Q(0) = 1 + 2 = 3.
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 3.0);
  // Pair 1: beta = 0.5 * 0.8 * 4 / 3.00001 = 0.533 -> 0.4: Q = 2 + 0.4 * 3 = 3.2.
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 3.2);
  // Pair 2: beta = 0.5 * 0.6 * 4 / 5.00001: Q = beta * 5.
  EXPECT_DOUBLE_EQ(a.q()(2, 0), 0.5 * 0.6 * 4.0 / (5.0 + 1e-5) * 5.0);
}

TEST(Xsq, TruncationBootstrapsThroughTheTrainingLoop) {
  // Two states, one action, episodes of one step: the step from the start state 0 to state 1 is a
  // truncation, not a termination, so it bootstraps on Q(1) (and state 1 gets no propagation as
  // f(0,1) = 0.3 < delta).
  auto f = std::make_shared<Table>(1, std::vector<std::vector<double>>{{1.0, 0.3}, {0.3, 1.0}});
  CallbackEnvironment env(
      id_features(2), id_features(1), 1, [](Rng&) { return 0; },
      [](int32_t, int32_t, Rng&) {
        return StepResult{1, -1.0, false};
      });
  XSQLearning a(id_features(2), id_features(1), 0.5, 0.5, greedy(), f, constant_threshold(0.5));
  a.q()(1, 0) = 4.0;
  TrainOptions o;
  o.steps = 1;
  o.eval_every = 0;
  train(a, env, o);
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 0.5 * (-1.0 + 0.5 * 4.0));
  EXPECT_EQ(a.q()(1, 0), 4.0);
}

TEST(Xsq, ThresholdSelectsTheNeighbours) {
  XSQLearning a = three_state_xsq(constant_threshold(0.7));
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 1u);
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.32);
  EXPECT_EQ(a.q()(2, 0), 0.0);  // f = 0.6 < 0.7
  // f exactly at the threshold is in (f >= delta).
  XSQLearning b = three_state_xsq(constant_threshold(0.6));
  b.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(b.last_propagated(), 2u);
}

TEST(Xsq, KnnTiesGoToTheLowerPairId) {
  XsqParams p = constant_threshold(0.5);
  p.threshold.kind = ThresholdKind::Knn;
  p.threshold.k = 1;
  p.threshold.delta_floor = 0.5;
  XSQLearning a = three_state_xsq(p, three_state_table(0.7, 0.7));
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 1u);
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.0 + 0.4 * 0.8);  // pair 1 wins the tie with pair 2
  EXPECT_EQ(a.q()(2, 0), 0.0);
  // From state 2 the two neighbours are 0 (0.7) and 1 (0.3): k = 1 and the floor keep pair 0.
  a.update({2, 0, 0.0, 2, true});
  EXPECT_EQ(a.last_propagated(), 1u);
  // With k = 0 there is no propagation at all.
  p.threshold.k = 0;
  XSQLearning none = three_state_xsq(p, three_state_table(0.7, 0.7));
  none.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(none.last_propagated(), 0u);
  EXPECT_EQ(none.q()(1, 0), 2.0);
}

TEST(Xsq, ANeighbourAlreadyAtTheTargetIsUnchanged) {
  // Q(1) = y: the denominator is iota alone, beta = 0.5 * 0.8 * 1.8 / 1e-5 = 36000, clipped to c,
  // and beta_clip * (y - Q) = 0.
  XSQLearning a = three_state_xsq(constant_threshold(0.5));
  a.q()(1, 0) = 2.8;
  a.q()(2, 0) = 2.8;
  a.update({0, 0, 2.8, 1, true});  // y = 2.8, td = 1.8
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.9);
  EXPECT_EQ(a.q()(1, 0), 2.8);
  EXPECT_EQ(a.q()(2, 0), 2.8);
  EXPECT_TRUE(std::isfinite(a.q()(1, 0)));
}

TEST(Xsq, IotaWithAZeroDenominatorUnderTheTdReading) {
  // Same zero denominator, td reading: beta = 36000 clipped to 0.4, the neighbour receives 0.4 *
  // td.
  XSQLearning a = three_state_xsq(constant_threshold(0.5, Propagation::Td));
  a.q()(1, 0) = 2.8;
  a.update({0, 0, 2.8, 1, true});
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.8 + 0.4 * 1.8);
  // Zero td and a zero denominator: beta = 0 / iota = 0, nothing moves.
  XSQLearning b = three_state_xsq(constant_threshold(0.5));
  b.q()(0, 0) = 1.0;
  b.q()(1, 0) = 1.0;
  b.update({0, 0, 1.0, 1, true});  // y = 1 = Q(0) = Q(1)
  EXPECT_EQ(b.q()(0, 0), 1.0);
  EXPECT_EQ(b.q()(1, 0), 1.0);
  EXPECT_EQ(b.q()(2, 0), 0.0);
}

TEST(Xsq, ClipZeroIsQLearning) {
  XsqParams p = constant_threshold(0.5);
  p.clip = 0.0;
  XSQLearning a = three_state_xsq(p);
  a.update({0, 0, 1.0, 1, false});
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.9);
  EXPECT_EQ(a.q()(1, 0), 2.0);
  EXPECT_EQ(a.q()(2, 0), 0.0);
}

TEST(Xsq, LinearScheduleNarrowsTheNeighbourhoodStepByStep) {
  XsqParams p = constant_threshold(0.5);
  p.threshold.kind = ThresholdKind::Linear;
  p.threshold.delta0 = 0.5;
  p.threshold.delta_end = 1.0;
  p.threshold.steps = 2;  // delta = 0.5, 0.75, then 1.0
  XSQLearning a = three_state_xsq(p);
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 2u);
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 1u);
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 0u);
}

TEST(Xsq, TdThresholdStartsLooseAndTightensWithLargeErrors) {
  XsqParams p = constant_threshold(0.5);
  p.threshold.kind = ThresholdKind::Td;
  p.threshold.delta_min = 0.55;
  p.threshold.fast = 0.5;
  p.threshold.slow = 0.01;
  XSQLearning a = three_state_xsq(p);
  a.update({0, 0, 1.0, 1, false});  // delta_0 = 0.55: both neighbours
  EXPECT_EQ(a.last_propagated(), 2u);
  // |td| = 1.8: e_fast = 0.9, e_slow = 0.018; delta = 0.55 + 0.45 * 0.9 / 0.91801 = 0.99...
  EXPECT_DOUBLE_EQ(a.threshold().e_fast(), 0.9);
  a.update({0, 0, 1.0, 1, false});
  EXPECT_EQ(a.last_propagated(), 0u);
}

TEST(Xsq, ObserverSeesEveryPropagatedUpdate) {
  XSQLearning a = three_state_xsq(constant_threshold(0.5));
  std::vector<PropagationEvent> seen;
  a.set_observer([&](const PropagationEvent& e) { seen.push_back(e); });
  a.update({0, 0, 1.0, 1, false});
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].neighbour_state, 1);
  EXPECT_EQ(seen[0].weight, 0.8);
  EXPECT_EQ(seen[0].old_q, 2.0);
  EXPECT_DOUBLE_EQ(seen[0].new_q, 2.32);
  EXPECT_DOUBLE_EQ(seen[0].y, 2.8);
  EXPECT_DOUBLE_EQ(seen[0].td, 1.8);
  EXPECT_EQ(seen[1].neighbour_state, 2);
  EXPECT_EQ(seen[1].new_q, a.q()(2, 0));
}

TEST(Xsq, AMovedAgentKeepsItsIndex) {
  GridWorld w = GridWorld::scenario(1);
  const auto make = [&] {
    XsqParams p = constant_threshold(0.8);
    return XSQLearning(w.state_features(), w.action_features(), 0.1, 0.99, greedy(),
                       std::make_shared<xsq_test::InverseDistance>(), p);
  };
  XSQLearning stay = make();
  XSQLearning before = make();
  Rng rng(4);
  std::vector<Transition> ts;
  for (int i = 0; i < 2000; ++i) {
    const auto s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(w.num_states())));
    const auto a = static_cast<int32_t>(rng.bounded(8));
    const StepResult r = w.move(s, a);
    ts.push_back({s, a, r.reward, r.next_state, r.terminated});
  }
  for (size_t i = 0; i < 1000; ++i) {
    stay.update(ts[i]);
    before.update(ts[i]);
  }
  XSQLearning moved(std::move(before));
  for (size_t i = 1000; i < ts.size(); ++i) {
    stay.update(ts[i]);
    moved.update(ts[i]);
  }
  EXPECT_EQ(moved.q(), stay.q());
  EXPECT_TRUE(moved.neighbourhoods().uses_radius());
}

TEST(Xsq, NonFiniteSimilarityStopsTheStepBeforeAnyWrite) {
  // Five states on a line, one action; NaN for pairs involving x >= 3.
  Matrix xs(5, 1);
  xs << 0, 1, 2, 3, 4;
  auto f = std::make_shared<xsq_test::NanFrom>(3.0);
  XSQLearning a(xs, id_features(1), 0.5, 0.9, greedy(), f, constant_threshold(0.2));
  a.q().setConstant(1.0);
  a.q()(4, 0) = 7.0;
  const QTable before = a.q();
  EXPECT_NE(error_of(
                [&] {
                  a.update({2, 0, 1.0, 4, false});
                },
                ErrorCode::Numeric)
                .find("test_nan"),
            std::string::npos);
  EXPECT_EQ(a.q(), before);
  EXPECT_EQ(a.steps(), 0);
  // The training loop stops with the error.
  CallbackEnvironment env(
      xs, id_features(1), 10, [](Rng&) { return 2; },
      [](int32_t, int32_t, Rng&) {
        return StepResult{3, -1.0, false};
      });
  TrainOptions o;
  o.steps = 10;
  o.eval_every = 0;
  EXPECT_THROW(train(a, env, o), Error);
  EXPECT_EQ(a.q(), before);
}

// ---------------------------------------------------------------------------------------------
// QSLearning

TEST(Qs, DenseUpdateByHand) {
  // Two states x two actions; sigma from pair 0: pair 1 0.5, pair 2 0.25, pair 3 0.
  auto f = std::make_shared<Table>(2, std::vector<std::vector<double>>{{1.0, 0.5, 0.25, 0.0},
                                                                       {0.5, 1.0, 0.1, 0.1},
                                                                       {0.25, 0.1, 1.0, 0.1},
                                                                       {0.0, 0.1, 0.1, 1.0}});
  QSLearning a(id_features(2), id_features(2), 0.5, 0.5, greedy(), f);
  a.q()(1, 0) = 2.0;
  a.q()(1, 1) = 4.0;
  a.update({0, 0, 1.0, 1, false});
  // y = 1 + 0.5 * 4 = 3.
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.5);                     // 0 + 0.5 * 1 * 3
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 0.75);                    // 0 + 0.5 * 0.5 * 3
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.0 + 0.5 * 0.25 * 1.0);  // 2.125
  EXPECT_EQ(a.q()(1, 1), 4.0);                            // sigma 0: unchanged
  // Terminal: y = r = -2 from pair 3, whose row is 0 to pair 0 and 0.1 to pairs 1 and 2.
  a.update({1, 1, -2.0, 0, true});
  EXPECT_DOUBLE_EQ(a.q()(1, 1), 4.0 + 0.5 * (-6.0));
  EXPECT_EQ(a.q()(0, 0), 1.5);
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 0.75 + 0.05 * (-2.75));
  EXPECT_DOUBLE_EQ(a.q()(1, 0), 2.125 + 0.05 * (-4.125));
}

TEST(Qs, ObserverPathGivesTheSameTable) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  QSLearning plain(w.state_features(), w.action_features(), 0.1, 0.99, greedy(), f);
  QSLearning seen(w.state_features(), w.action_features(), 0.1, 0.99, greedy(), f);
  int64_t events = 0;
  seen.set_observer([&](const PropagationEvent& e) {
    ++events;
    EXPECT_GT(e.weight, 0.0);
  });
  Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    const auto s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(w.num_states())));
    const auto a = static_cast<int32_t>(rng.bounded(8));
    const StepResult r = w.move(s, a);
    plain.update({s, a, r.reward, r.next_state, r.terminated});
    seen.update({s, a, r.reward, r.next_state, r.terminated});
  }
  EXPECT_EQ(plain.q(), seen.q());
  EXPECT_EQ(events, 200 * (w.num_states() * 8 - 1));  // inverse distance is > 0 everywhere
}

TEST(Qs, NonFiniteSimilarityLeavesTheTableUnchanged) {
  Matrix xs(4, 1);
  xs << 0, 1, 2, 3;
  QSLearning a(xs, id_features(1), 0.5, 0.9, greedy(), std::make_shared<xsq_test::NanFrom>(3.0));
  a.q().setConstant(2.0);
  const QTable before = a.q();
  EXPECT_EQ(error_of(
                [&] {
                  a.update({0, 0, 1.0, 1, false});
                },
                ErrorCode::Numeric)
                    .find("test_nan") != std::string::npos,
            true);
  EXPECT_EQ(a.q(), before);
  EXPECT_EQ(a.steps(), 0);
}

// ---------------------------------------------------------------------------------------------
// QL-Smooth

TEST(QlSmooth, ObservationByHand) {
  // States at x = 0, 0.5, 2; delta_s = 1: the neighbours of state 0 are {1}.
  Matrix xs(3, 1);
  xs << 0.0, 0.5, 2.0;
  for (const auto mode : {NeighbourMode::Index, NeighbourMode::Brute}) {
    NeighbourOptions o;
    o.mode = mode;
    QLSmoothObservation a(xs, 2, 0.5, 0.9, greedy(), 0.2, 1.0, o);
    EXPECT_EQ(a.neighbours(0), std::vector<int32_t>({1}));
    EXPECT_EQ(a.neighbours(1), std::vector<int32_t>({0}));
    EXPECT_TRUE(a.neighbours(2).empty());
    a.q()(1, 0) = 1.0;
    a.q()(2, 1) = 10.0;
    a.update({0, 0, 0.0, 2, false});
    // y = 0 + 0.9 * 10 = 9; Q(0,0) = 4.5; Q(1,0) = 1 + 0.5 * 0.2 * 8 = 1.8; nothing else moves.
    EXPECT_DOUBLE_EQ(a.q()(0, 0), 4.5);
    EXPECT_DOUBLE_EQ(a.q()(1, 0), 1.8);
    EXPECT_EQ(a.q()(1, 1), 0.0);
    EXPECT_EQ(a.q()(2, 0), 0.0);
    EXPECT_EQ(a.q()(2, 1), 10.0);
    // Terminal: y = r.
    a.update({1, 0, 3.0, 2, true});
    EXPECT_DOUBLE_EQ(a.q()(1, 0), 1.8 + 0.5 * (3.0 - 1.8));
    EXPECT_DOUBLE_EQ(a.q()(0, 0), 4.5 + 0.1 * (3.0 - 4.5));
  }
  // A distance exactly at delta_s is in.
  QLSmoothObservation edge(xs, 1, 0.5, 0.9, greedy(), 0.2, 0.5);
  EXPECT_EQ(edge.neighbours(0), std::vector<int32_t>({1}));
}

TEST(QlSmooth, ActionByHand) {
  // Actions at (0,0), (1,0), (0,1), (3,3); delta_a = 1.4: action 0's neighbours are 1 and 2.
  Matrix ms(4, 2);
  ms << 0, 0, 1, 0, 0, 1, 3, 3;
  QLSmoothAction a(2, ms, 0.5, 0.9, greedy(), 0.2, 1.4);
  EXPECT_EQ(a.neighbours(0), std::vector<int32_t>({1, 2}));
  EXPECT_EQ(a.neighbours(1), std::vector<int32_t>({0}));  // ||(1,0) - (0,1)|| = 1.414 > 1.4
  EXPECT_TRUE(a.neighbours(3).empty());
  a.q()(1, 0) = 50.0;
  a.update({0, 0, 2.0, 1, true});
  // y = 2 (terminal); Q(0,0) = 1; Q(0,1) = Q(0,2) = 0.1 * 2 = 0.2; Q(0,3) = 0.
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 0.2);
  EXPECT_DOUBLE_EQ(a.q()(0, 2), 0.2);
  EXPECT_EQ(a.q()(0, 3), 0.0);
  EXPECT_EQ(a.q()(1, 1), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Creation by name

TEST(MakeAgent, EveryAlgorithmByName) {
  // The shipped algorithms come first, in documentation order; every registered one (an added
  // algorithm too) must be created by name and learn.
  const std::vector<std::string> shipped = {"q", "qlsmooth_act", "qlsmooth_obs", "qs", "xsq"};
  const std::vector<std::string> names = agent_algorithms();
  ASSERT_GE(names.size(), shipped.size());
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.begin() + 5), shipped);
  GridWorld w = GridWorld::scenario(1);
  const double optimum = solve(w, 0.99).optimal_return;
  ASSERT_EQ(optimum, 94.0);
  for (const auto& n : names) {
    Config c;
    c.set("similarity", std::string("test_inverse_distance"));
    // Under the paper's settings QL-Smooth Observation and QS-Learning fail on this map, as in the
    // paper; with a narrower neighbourhood each of them learns too.
    if (n == "qlsmooth_obs") c.set("smooth.delta_s", 0.15);
    if (n == "qs") c.set("similarity", std::string("test_gaussian_narrow"));
    auto a = make_agent(n, w, c, xsq_test::test_factory());
    EXPECT_EQ(a->algorithm(), n);
    EXPECT_EQ(a->num_states(), 39);
    EXPECT_EQ(a->num_actions(), 8);
    TrainOptions o;
    o.steps = 20000;
    o.eval_every = 5000;
    o.eval_episodes = 5;
    const auto curve = train(*a, w, o);
    EXPECT_EQ(curve.size(), 5u);
    EXPECT_EQ(a->steps(), 20000);
    // It learned: the greedy return at the end is within 10 % of the optimum (a policy that never
    // reaches the goal returns -200).
    EXPECT_GE(curve.back().mean_return, 0.9 * optimum) << n;
    Rng rng(5);
    EXPECT_GE(evaluate_greedy(*a, w, 21, rng), 0.9 * optimum) << n;
  }
}

TEST(MakeAgent, DefaultsAreThePaperSettings) {
  const GridWorld w = GridWorld::scenario(1);
  Config c;
  c.set("similarity", std::string("test_inverse_distance"));
  auto a = make_agent("xsq", w, c, xsq_test::test_factory());
  auto* x = dynamic_cast<XSQLearning*>(a.get());
  ASSERT_NE(x, nullptr);
  EXPECT_EQ(x->params().clip, 0.4);
  EXPECT_EQ(x->params().iota, 1e-5);
  EXPECT_EQ(x->params().propagation, Propagation::Target);
  EXPECT_EQ(x->threshold().kind(), ThresholdKind::Linear);
  EXPECT_EQ(x->threshold().delta(0), 0.8);
  EXPECT_EQ(x->threshold().delta(10000), 1.0);
  EXPECT_EQ(x->alpha(), 0.1);
  EXPECT_EQ(x->gamma(), 0.99);
  EXPECT_TRUE(x->neighbourhoods().uses_radius());
}

TEST(MakeAgent, BadValuesNameTheirKey) {
  const GridWorld w = GridWorld::scenario(1);
  const auto fac = xsq_test::test_factory();
  // Outside a key's range or choices: refused where it is set, and the config keeps its value.
  const auto check = [&](const std::string& assignment, const std::string& key, ErrorCode code) {
    Config c;
    const std::string m = error_of([&] { c.set_assignment(assignment); }, code);
    EXPECT_NE(m.find(key), std::string::npos) << assignment << ": " << m;
    EXPECT_FALSE(c.is_set(key)) << assignment;
  };
  check("smooth.beta=1.5", "smooth.beta", ErrorCode::OutOfRange);
  check("smooth.beta=-1", "smooth.beta", ErrorCode::OutOfRange);
  check("smooth.delta_s=-1", "smooth.delta_s", ErrorCode::OutOfRange);
  check("smooth.delta_a=-0.5", "smooth.delta_a", ErrorCode::OutOfRange);
  check("xsq.clip=2", "xsq.clip", ErrorCode::OutOfRange);
  check("xsq.iota=0", "xsq.iota", ErrorCode::OutOfRange);
  check("xsq.delta=0", "xsq.delta", ErrorCode::OutOfRange);
  check("xsq.threshold=cosine", "xsq.threshold", ErrorCode::InvalidArgument);
  check("xsq.propagation=both", "xsq.propagation", ErrorCode::InvalidArgument);
  check("neighbours.mode=kdtree", "neighbours.mode", ErrorCode::InvalidArgument);
  check("neighbours.cache_mb=-1", "neighbours.cache_mb", ErrorCode::OutOfRange);
  check("neighbours.build=sometimes", "neighbours.build", ErrorCode::InvalidArgument);
  check("alpha=0", "alpha", ErrorCode::OutOfRange);
  // A similarity is looked up when the agent is made.
  const auto check_make = [&](const std::string& algo, const std::string& key) {
    Config c;
    c.set("similarity", std::string("cosine"));
    const std::string m = error_of([&] { make_agent(algo, w, c, fac); }, ErrorCode::UnknownName);
    EXPECT_NE(m.find(key), std::string::npos) << algo << ": " << m;
  };
  check_make("xsq", "cosine");
  check_make("qs", "similarity");
  const std::string m = error_of([&] { make_agent("xsq", w, Config(), SimilarityFactory()); },
                                 ErrorCode::UnknownName);
  EXPECT_NE(m.find("similarity"), std::string::npos) << m;
  EXPECT_NE(
      error_of([&] { make_agent("no_such_algorithm", w, Config(), fac); }, ErrorCode::UnknownName)
          .find("no_such_algorithm"),
      std::string::npos);
}

TEST(MakeAgent, EagerBuildAndCacheBudgetGiveTheSameTable) {
  const GridWorld w = GridWorld::scenario(2);
  const auto run = [&](const std::vector<std::string>& assignments) {
    Config c;
    c.set("similarity", std::string("test_inverse_distance"));
    c.set("xsq.threshold", std::string("constant"));
    for (const auto& a : assignments) c.set_assignment(a);
    auto agent = make_agent("xsq", w, c, xsq_test::test_factory());
    GridWorld env = GridWorld::scenario(2);
    TrainOptions o;
    o.steps = 5000;
    o.eval_every = 0;
    train(*agent, env, o);
    return agent->q();
  };
  const QTable lazy = run({});
  EXPECT_EQ(run({"neighbours.build=eager"}), lazy);
  EXPECT_EQ(run({"neighbours.cache_mb=0"}), lazy);
  EXPECT_EQ(run({"neighbours.cache_mb=0.01"}), lazy);
}

// XSQ-Learning's step at a fixed threshold (constant, or linear at its end) takes a short path
// when no observer is set, and the general path walks a list two entries at a time; with an
// observer every step takes the general path's scalar loop. Both give the same table bit for bit
// and the same neighbour counts, under both rules and both thresholds, through update() and
// through train()'s loop; the linear run crosses the end of its schedule, and walks of odd and
// even lengths occur (two entries at a time, then a last one alone).
TEST(Xsq, FixedThresholdPathGivesTheGeneralPathsNumbers) {
  for (const char* rule : {"target", "td"})
    for (const char* kind : {"constant", "linear"}) {
      SCOPED_TRACE(std::string(rule) + " " + kind);
      const GridWorld w = GridWorld::scenario(2);
      Config c;
      c.set("similarity", std::string("test_inverse_distance"));
      c.set("xsq.propagation", std::string(rule));
      c.set("xsq.threshold", std::string(kind));
      c.set("xsq.threshold.steps", int64_t{300});
      auto plain = make_agent("xsq", w, c, xsq_test::test_factory());
      auto seen = make_agent("xsq", w, c, xsq_test::test_factory());
      int64_t events = 0;
      dynamic_cast<XSQLearning&>(*seen).set_observer([&](const PropagationEvent&) { ++events; });
      Rng rng(4);
      size_t propagated = 0, odd = 0, even = 0;
      for (int i = 0; i < 600; ++i) {
        const auto s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(w.num_states())));
        const auto a = static_cast<int32_t>(rng.bounded(8));
        const StepResult r = w.move(s, a);
        plain->update({s, a, r.reward, r.next_state, r.terminated});
        seen->update({s, a, r.reward, r.next_state, r.terminated});
        const size_t n = dynamic_cast<XSQLearning&>(*plain).last_propagated();
        ASSERT_EQ(n, dynamic_cast<XSQLearning&>(*seen).last_propagated()) << kind << " step " << i;
        propagated += n;
        (n % 2 == 1 ? odd : even) += n > 1;
      }
      EXPECT_GT(odd, 0u);
      EXPECT_GT(even, 0u);
      EXPECT_EQ(plain->q(), seen->q()) << kind;
      EXPECT_EQ(static_cast<int64_t>(propagated), events) << kind;
      EXPECT_GT(propagated, 0u) << kind;
      // train()'s loop over the world's tables (the fixed path inline) and with the observer.
      GridWorld tw = GridWorld::scenario(2);
      TrainOptions o;
      o.steps = 3000;
      o.eval_every = 1000;
      o.eval_episodes = 3;
      const auto ca = train(*plain, tw, o);
      const auto cb = train(*seen, tw, o);
      EXPECT_EQ(plain->q(), seen->q()) << kind;
      ASSERT_EQ(ca.size(), cb.size());
      for (size_t k = 0; k < ca.size(); ++k) EXPECT_EQ(ca[k].mean_return, cb[k].mean_return);
    }
}

// On a Q-table of XsqPropagator::kPrefetchBytes or more the walk prefetches (the headers of the
// neighbours, the cells one move further); the numbers are those of the observer's scalar loop,
// under both rules, through update() on random walks and through train()'s loop. A 256 x 256 open
// map with `cells` features: 65,536 states x 8 actions = 4 MB of Q-table.
TEST(Xsq, PrefetchingWalkOfALargeTableGivesTheScalarLoopsNumbers) {
  std::string text;
  for (int r = 0; r < 256; ++r) {
    std::string row(256, '.');
    if (r == 0) row[0] = 'S';
    if (r == 255) row[255] = 'G';
    text += row + "\n";
  }
  GridOptions go;
  go.features = StateFeatures::Cells;
  GridWorld w(GridMap::parse(text), go);
  ASSERT_GE(static_cast<size_t>(w.num_states()) * 8 * sizeof(double),
            XsqPropagator::kPrefetchBytes);
  for (const char* rule : {"target", "td"}) {
    SCOPED_TRACE(rule);
    Config c;
    c.set("similarity", std::string("test_inverse_distance"));
    c.set("xsq.propagation", std::string(rule));
    c.set("xsq.threshold", std::string("constant"));
    c.set("xsq.delta", 0.3);
    auto plain = make_agent("xsq", w, c, xsq_test::test_factory());
    auto seen = make_agent("xsq", w, c, xsq_test::test_factory());
    auto& px = dynamic_cast<XSQLearning&>(*plain);
    auto& sx = dynamic_cast<XSQLearning&>(*seen);
    EXPECT_TRUE(px.propagator()->prefetching());
    sx.set_observer([](const PropagationEvent&) {});
    Rng rng(8);
    size_t propagated = 0;
    int32_t s = 0;
    for (int i = 0; i < 3000; ++i) {
      if (i % 300 == 0)
        s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(w.num_states())));
      const auto a = static_cast<int32_t>(rng.bounded(8));
      const StepResult r = w.move(s, a);
      plain->update({s, a, 1.0 + 0.001 * i, r.next_state, r.terminated});
      seen->update({s, a, 1.0 + 0.001 * i, r.next_state, r.terminated});
      ASSERT_EQ(px.last_propagated(), sx.last_propagated()) << "step " << i;
      propagated += px.last_propagated();
      s = r.terminated ? 0 : r.next_state;
    }
    EXPECT_GT(propagated, 3000u * 20);
    EXPECT_EQ(plain->q(), seen->q());
    TrainOptions o;
    o.steps = 3000;
    o.eval_every = 0;
    train(*plain, w, o);
    train(*seen, w, o);
    EXPECT_EQ(plain->q(), seen->q());
  }
  // A small table does not prefetch.
  const GridWorld small = GridWorld::scenario(2);
  Config c;
  c.set("similarity", std::string("test_inverse_distance"));
  EXPECT_FALSE(dynamic_cast<XSQLearning&>(*make_agent("xsq", small, c, xsq_test::test_factory()))
                   .propagator()
                   ->prefetching());
}
