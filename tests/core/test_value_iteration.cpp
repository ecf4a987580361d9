// Value iteration (xsq::solve) on grid worlds: hand-computed Q*, the built-in scenarios' optimal
// returns (docs/gridworld.md), slip, the Bellman equation and argument checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {
using xsq::test::error_of;

using xsq::Error;
using xsq::ErrorCode;
using xsq::GridMap;
using xsq::GridOptions;
using xsq::GridWorld;

GridOptions opts(int32_t cell_size, int32_t actions, double slip = 0.0, int32_t max_steps = 200) {
  GridOptions o;
  o.cell_size = cell_size;
  o.actions = actions;
  o.slip = slip;
  o.max_steps = max_steps;
  return o;
}

GridWorld builtin(int32_t cell_size, int32_t actions, double slip = 0.0, int32_t max_steps = 200) {
  return GridWorld(GridMap::parse(xsq::builtin_base_map()),
                   opts(cell_size, actions, slip, max_steps));
}

// The first release's map (map A), shipped as a map file.
GridWorld map_a(int32_t cell_size, int32_t actions) {
  return GridWorld(xsq::test::map_a(), opts(cell_size, actions));
}

// Largest |Q(s,a) - (B Q)(s,a)| over non-goal states, with B the Bellman optimality operator
// written independently of the solver (slip: 1 - slip on the chosen move, slip/(A-1) on others).
double bellman_residual(const GridWorld& w, const xsq::Matrix& q, double gamma) {
  const int32_t na = w.num_actions();
  const double slip = w.options().slip;
  double worst = 0.0;
  for (int32_t s = 0; s < w.num_states(); ++s) {
    if (w.is_goal(s)) continue;
    for (int32_t a = 0; a < na; ++a) {
      double expected = 0.0;
      for (int32_t b = 0; b < na; ++b) {
        const double p = b == a ? 1.0 - slip : slip / (na - 1);
        const xsq::StepResult r = w.move(s, b);
        const double v = r.terminated ? 0.0 : q.row(r.next_state).maxCoeff();
        expected += p * (r.reward + gamma * v);
      }
      worst = std::max(worst, std::fabs(q(s, a) - expected));
    }
  }
  return worst;
}

TEST(ValueIteration, HandMadeMap) {
  // S ~ G      states: 0 = (0,0) S, 1 = (0,2) G, 2 = (1,0), 3 = (1,1), 4 = (1,2)
  // . . .      4 actions (N, E, S, W), gamma 0.9.
  // V(4) = 100, V(3) = -1 + 0.9*100 = 89, V(2) = -1 + 0.9*89 = 79.1, V(0) = -1 + 0.9*79.1 = 70.19;
  // the cliff (0,1) sends back to the start: -1 + 0.9*70.19 = 62.171.
  const GridWorld w(GridMap::parse("S~G\n...\n"), opts(1, 4));
  ASSERT_EQ(w.num_states(), 5);
  const xsq::Solution sol = xsq::solve(w, 0.9);
  const double expected[5][4] = {
      {62.171, 62.171, 70.19, 62.171},  // S: N stays, E cliff, S down, W stays
      {0.0, 0.0, 0.0, 0.0},             // goal
      {62.171, 79.1, 70.19, 70.19},     // (1,0): N to S, E, S stays, W stays
      {62.171, 89.0, 79.1, 70.19},      // (1,1): N cliff, E, S stays, W
      {100.0, 89.0, 89.0, 79.1},        // (1,2): N goal, E stays, S stays, W
  };
  ASSERT_EQ(sol.q.rows(), 5);
  ASSERT_EQ(sol.q.cols(), 4);
  for (int32_t s = 0; s < 5; ++s) {
    for (int32_t a = 0; a < 4; ++a) EXPECT_NEAR(sol.q(s, a), expected[s][a], 1e-9) << s << "," << a;
  }
  EXPECT_DOUBLE_EQ(sol.optimal_return, 97.0);  // 3 steps of -1, then +100
  EXPECT_GT(sol.iterations, 0);
  EXPECT_EQ(sol.policy, (std::vector<int32_t>{2, 0, 1, 1, 0}));
}

TEST(ValueIteration, HandMadeSlip) {
  // S G with 4 actions and slip p = 0.3: E reaches the goal with probability 0.7, every other
  // outcome stays. V = 0.7*100 + 0.3*(-1 + g V)  =>  V = 69.7 / (1 - 0.3 g).
  const double p = 0.3, g = 0.9;
  const GridWorld w(GridMap::parse("SG"), opts(1, 4, p));
  const xsq::Solution sol = xsq::solve(w, g);
  const double v = (100.0 * (1 - p) - p) / (1 - p * g);
  EXPECT_NEAR(v, 95.47945205479452, 1e-12);
  EXPECT_NEAR(sol.q(0, 1), v, 1e-9);
  const double other = (1 - p / 3) * (-1 + g * v) + p / 3 * 100.0;
  for (int32_t a : {0, 2, 3}) EXPECT_NEAR(sol.q(0, a), other, 1e-9);
  // Undiscounted return: sum_t 0.3^t * 69.7 over 200 steps.
  EXPECT_NEAR(sol.optimal_return, 69.7 * (1 - std::pow(0.3, 200)) / 0.7, 1e-9);
  const GridWorld two(GridMap::parse("SG"), opts(1, 4, p, 2));
  EXPECT_NEAR(xsq::solve(two, g).optimal_return, 69.7 * 1.3, 1e-12);
  const GridWorld one(GridMap::parse("SG"), opts(1, 4, p, 1));
  EXPECT_NEAR(xsq::solve(one, g).optimal_return, 69.7, 1e-12);
}

TEST(ValueIteration, TiesPickTheLowestAction) {
  // From S both E (1) and S (2) start a shortest path, with exactly equal Q*.
  const GridWorld w(GridMap::parse("S.\n.G\n"), opts(1, 4));
  const xsq::Solution sol = xsq::solve(w, 0.99);
  const int32_t s = w.start_state();
  ASSERT_EQ(sol.q(s, 1), sol.q(s, 2));
  EXPECT_EQ(sol.policy[static_cast<size_t>(s)], 1);
  EXPECT_DOUBLE_EQ(sol.optimal_return, 99.0);
}

// Map B (the built-in map): 94, 88 and 81 with 8 (or 9) actions; map A: 95, 89 and 84.
TEST(ValueIteration, ScenarioReturnsEightActions) {
  const double expected[] = {94.0, 88.0, 81.0};
  const double expected_a[] = {95.0, 89.0, 84.0};
  for (int32_t k = 1; k <= 3; ++k) {
    const xsq::Solution sol = xsq::solve(GridWorld::scenario(k), 0.99);
    EXPECT_DOUBLE_EQ(sol.optimal_return, expected[k - 1]) << "scenario " << k;
    EXPECT_DOUBLE_EQ(xsq::solve(builtin(k, 9), 0.99).optimal_return, expected[k - 1]) << k;
    for (int32_t n : {8, 9})
      EXPECT_DOUBLE_EQ(xsq::solve(map_a(k, n), 0.99).optimal_return, expected_a[k - 1]) << k;
  }
}

// Map B: 90, 80 and 70 with 4 (or 5) actions; map A: 92, 85 and 78.
TEST(ValueIteration, ScenarioReturnsFourActions) {
  const double expected[] = {90.0, 80.0, 70.0};
  const double expected_a[] = {92.0, 85.0, 78.0};
  for (int32_t k = 1; k <= 3; ++k) {
    for (int32_t n : {4, 5}) {
      EXPECT_DOUBLE_EQ(xsq::solve(builtin(k, n), 0.99).optimal_return, expected[k - 1]) << k;
      EXPECT_DOUBLE_EQ(xsq::solve(map_a(k, n), 0.99).optimal_return, expected_a[k - 1]) << k;
    }
  }
}

TEST(ValueIteration, DeterministicQMatchesShortestPath) {
  // Scenario 1: 7 moves from the start, so V(start) = -sum_{t<6} 0.99^t + 0.99^6 * 100.
  const GridWorld w = GridWorld::scenario(1);
  const xsq::Solution sol = xsq::solve(w, 0.99);
  double v = 0.0;
  for (int t = 0; t < 6; ++t) v -= std::pow(0.99, t);
  v += std::pow(0.99, 6) * 100.0;
  EXPECT_NEAR(sol.q.row(w.start_state()).maxCoeff(), v, 1e-9);
  // Undiscounted (gamma = 1) Q* is the return itself.
  const xsq::Solution undiscounted = xsq::solve(w, 1.0);
  EXPECT_NEAR(undiscounted.q.row(w.start_state()).maxCoeff(), 94.0, 1e-9);
  EXPECT_DOUBLE_EQ(undiscounted.optimal_return, 94.0);
}

TEST(ValueIteration, GoalRowsAreZeroAndBellmanHolds) {
  for (int32_t k = 1; k <= 2; ++k) {
    const GridWorld w = GridWorld::scenario(k);
    const xsq::Solution sol = xsq::solve(w, 0.99);
    for (int32_t s = 0; s < w.num_states(); ++s) {
      if (w.is_goal(s)) {
        EXPECT_EQ(sol.q.row(s).cwiseAbs().maxCoeff(), 0.0);
      }
    }
    EXPECT_LT(bellman_residual(w, sol.q, 0.99), 1e-9);
  }
}

TEST(ValueIteration, SlipLowersTheReturnAndBellmanHolds) {
  const double deterministic[] = {94.0, 88.0, 81.0};
  for (int32_t k = 1; k <= 3; ++k) {
    for (double slip : {0.1, 0.3}) {
      const GridWorld w = builtin(k, 8, slip);
      const xsq::Solution sol = xsq::solve(w, 0.99);
      EXPECT_LT(sol.optimal_return, deterministic[k - 1]) << k << " " << slip;
      EXPECT_GT(sol.optimal_return, 0.0) << k << " " << slip;
      EXPECT_LT(bellman_residual(w, sol.q, 0.99), 1e-9) << k << " " << slip;
      // The slippery world's Q* is not the deterministic one's.
      const GridWorld det = builtin(k, 8);
      EXPECT_GT(bellman_residual(det, sol.q, 0.99), 1e-3);
    }
  }
  // More slip, lower return (scenario 1).
  EXPECT_LT(xsq::solve(builtin(1, 8, 0.3), 0.99).optimal_return,
            xsq::solve(builtin(1, 8, 0.1), 0.99).optimal_return);
}

TEST(ValueIteration, TruncationAtMaxSteps) {
  // The shortest path of scenario 1 has 7 moves.
  EXPECT_DOUBLE_EQ(xsq::solve(builtin(1, 8, 0.0, 6), 0.99).optimal_return, -6.0);
  EXPECT_DOUBLE_EQ(xsq::solve(builtin(1, 8, 0.0, 7), 0.99).optimal_return, 94.0);
}

TEST(ValueIteration, UnreachableGoalGivesMinimumReturn) {
  const GridWorld w(GridMap::parse("S#G\n.#.\n"), opts(1, 8));
  const xsq::Solution sol = xsq::solve(w, 0.9);
  EXPECT_NEAR(sol.q(w.start_state(), 0), -10.0, 1e-9);  // -1 / (1 - 0.9)
  EXPECT_DOUBLE_EQ(sol.optimal_return, -200.0);
  // Undiscounted, the values diverge (the start can never end its episode and pays -1 a step):
  // refused before iterating, naming the state.
  const std::string msg =
      error_of([&] { xsq::solve(w, 1.0, 1e-12, 1000); }, ErrorCode::InvalidArgument);
  EXPECT_NE(msg.find("gamma = 1 needs a proper problem"), std::string::npos) << msg;
  EXPECT_NE(msg.find("from state " + std::to_string(w.start_state())), std::string::npos) << msg;
}

TEST(ValueIteration, ArgumentChecks) {
  const GridWorld w = GridWorld::scenario(1);
  for (double g : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    const std::string msg = error_of([&] { xsq::solve(w, g); }, ErrorCode::OutOfRange);
    EXPECT_NE(msg.find("gamma"), std::string::npos) << msg;
  }
  for (double tol : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    const std::string msg = error_of([&] { xsq::solve(w, 0.9, tol); }, ErrorCode::OutOfRange);
    EXPECT_NE(msg.find("tol"), std::string::npos) << msg;
  }
  const std::string it = error_of([&] { xsq::solve(w, 0.9, 1e-12, 0); }, ErrorCode::OutOfRange);
  EXPECT_NE(it.find("max_iter"), std::string::npos) << it;
  const std::string slow = error_of([&] { xsq::solve(w, 0.99, 1e-12, 3); }, ErrorCode::Numeric);
  EXPECT_NE(slow.find("max_iter"), std::string::npos) << slow;
}

}  // namespace

// finite_horizon_value: the optimum within a step limit, on the built-in map at cell size 1 with 8
// actions (a shortest path of 7 moves, the last into the goal: 94).
TEST(FiniteHorizon, DeterministicShortestPath) {
  const GridWorld w = builtin(1, 8);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 0), 0.0);
  // Within 6 steps the goal cannot be reached: 6 steps of -1.
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 6), -6.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 7), 94.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 200), 94.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 200), xsq::solve(w, 1.0).optimal_return);
}

TEST(FiniteHorizon, OneStepIsTheBestExpectedReward) {
  // With slip 0.5 and 8 actions, one step from the start: the best expected reward of one step.
  const GridWorld w = builtin(1, 8, 0.5);
  std::vector<xsq::Outcome> out;
  double best = -1e300;
  for (int32_t a = 0; a < 8; ++a) {
    w.outcomes(w.start_state(), a, out);
    double e = 0.0;
    for (const auto& o : out) e += o.probability * o.reward;
    best = std::max(best, e);
  }
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(w, 1), best);
}

TEST(FiniteHorizon, AtLeastTheStationaryGreedyPolicy) {
  // The stationary greedy policy of Q* is one policy of the finite horizon: never better.
  for (double slip : {0.1, 0.3, 0.6}) {
    for (int32_t steps : {8, 12, 50}) {
      const GridWorld w = builtin(2, 8, slip, steps);
      const double fh = xsq::finite_horizon_value(w, steps);
      EXPECT_GE(fh + 1e-9, xsq::solve(w, 1.0).optimal_return) << slip << " " << steps;
    }
  }
}

TEST(FiniteHorizon, Arguments) {
  const GridWorld w = builtin(1, 8);
  EXPECT_NE(error_of([&] { xsq::finite_horizon_value(w, -1); }, ErrorCode::OutOfRange)
                .find("horizon must be >= 0, got -1"),
            std::string::npos);
  xsq::CallbackEnvironment no_model(
      xsq::Matrix::Zero(2, 1), xsq::Matrix::Zero(2, 1), 10, [](xsq::Rng&) { return 0; },
      [](int32_t s, int32_t, xsq::Rng&) {
        return xsq::StepResult{s, 0.0, false};
      });
  EXPECT_NE(error_of([&] { xsq::finite_horizon_value(no_model, 3); }, ErrorCode::InvalidArgument)
                .find("no exact model"),
            std::string::npos);
}

// Sweeps of every state (the definition) give the value the sweeps over the states within reach
// of the start compute: slip, 4 or 8 actions, horizons shorter and longer than the map's size.
TEST(FiniteHorizon, EqualsSweepsOverEveryState) {
  const auto reference = [](const GridWorld& w, int32_t horizon) {
    const auto ns = static_cast<size_t>(w.num_states());
    std::vector<double> v(ns, 0.0), next(ns, 0.0);
    std::vector<xsq::Outcome> out;
    for (int32_t k = 1; k <= horizon; ++k) {
      for (int32_t s = 0; s < w.num_states(); ++s) {
        double best = -std::numeric_limits<double>::infinity();
        for (int32_t a = 0; a < w.num_actions(); ++a) {
          w.outcomes(s, a, out);
          double q = 0.0;
          for (const auto& o : out)
            q += o.probability *
                 (o.reward + (o.terminated ? 0.0 : v[static_cast<size_t>(o.next_state)]));
          best = std::max(best, q);
        }
        next[static_cast<size_t>(s)] = w.is_terminal(s) ? 0.0 : best;
      }
      v.swap(next);
    }
    return v[static_cast<size_t>(w.start_state())];
  };
  for (const int32_t actions : {4, 8}) {
    for (const double slip : {0.0, 0.2}) {
      const GridWorld w = builtin(2, actions, slip, 200);
      for (const int32_t horizon : {1, 3, 10, 25, 60}) {
        EXPECT_NEAR(xsq::finite_horizon_value(w, horizon), reference(w, horizon), 1e-9)
            << actions << " actions, slip " << slip << ", horizon " << horizon;
      }
    }
  }
}
