// Environment::failure_return(), the threshold of a failed run (docs/protocol.md, "Other
// environments"), for every built-in environment, the failed-run count it gives on synthetic
// curves, and the optimum the runner reports (finite_horizon_value within max_steps).
#include <gtest/gtest.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/value_iteration.hpp"
#include "xsq/experiment/experiment.hpp"

using namespace xsq;

namespace {

std::unique_ptr<Environment> make(const std::string& name,
                                  const std::vector<std::pair<std::string, Value>>& sets = {}) {
  Config cfg;
  for (const auto& [k, v] : sets) cfg.set(k, v);
  return make_environment(name, cfg);
}

GridWorld grid(int32_t scenario) {
  return GridWorld(GridMap::parse(builtin_base_map()), scenario_options(scenario));
}

}  // namespace

TEST(FailureReturn, GridWorldKeepsMaxStepsTimesTheLowestReward) {
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld g = grid(k);
    ASSERT_TRUE(g.failure_return().has_value());
    EXPECT_EQ(*g.failure_return(), -200.0);
    EXPECT_EQ(lowest_return(g), g.failure_return());
  }
  GridOptions o = scenario_options(1);
  o.max_steps = 50;
  EXPECT_EQ(GridWorld(GridMap::parse(builtin_base_map()), o).failure_return(), -50.0);
}

TEST(FailureReturn, CliffWalkingIsATruncatedEpisodeOfMinusOneSteps) {
  EXPECT_EQ(make("cliffwalking")->failure_return(), -200.0);  // not 200 x -100
  EXPECT_EQ(make("cliffwalking", {{"env.cliffwalking.max_steps", int64_t{40}}})->failure_return(),
            -40.0);
  // Slippery: the same; without a step limit (max_steps 0) no episode is truncated: none.
  EXPECT_EQ(make("cliffwalking", {{"env.cliffwalking.slippery", true}})->failure_return(), -200.0);
  EXPECT_FALSE(make("cliffwalking", {{"env.cliffwalking.max_steps", int64_t{0}}})
                   ->failure_return()
                   .has_value());
}

TEST(FailureReturn, TaxiIsATruncatedEpisodeOfMinusOneSteps) {
  EXPECT_EQ(make("taxi")->failure_return(), -200.0);  // not 200 x -10
  EXPECT_EQ(make("taxi", {{"env.taxi.max_steps", int64_t{75}}})->failure_return(), -75.0);
}

TEST(FailureReturn, FrozenLakeIsZero) {
  for (const char* map : {"4x4", "8x8"})
    for (bool slippery : {true, false})
      EXPECT_EQ(make("frozenlake", {{"env.frozenlake.map", std::string(map)},
                                    {"env.frozenlake.slippery", slippery}})
                    ->failure_return(),
                0.0);
}

TEST(FailureReturn, FrozenLakeIsTheBestEpisodeWithoutTheGoal) {
  // Frozen steps cost 0.02 and a hole 1: falling in at once (-1) beats 100 frozen steps (-2);
  // with a hole of -5 on 8x8, 200 frozen steps (-4) beat it.
  EXPECT_EQ(make("frozenlake", {{"env.frozenlake.reward_schedule", std::string("1/-1/-0.02")}})
                ->failure_return(),
            -1.0);
  EXPECT_EQ(make("frozenlake", {{"env.frozenlake.reward_schedule", std::string("1/-5/-0.02")},
                                {"env.frozenlake.map", std::string("8x8")}})
                ->failure_return(),
            200 * -0.02);
}

TEST(FailureReturn, NoneWithoutAModel) {
  CallbackEnvironment env(
      Matrix::Identity(2, 2), Matrix::Identity(2, 2), 10, [](Rng&) { return 0; },
      [](int32_t, int32_t, Rng&) {
        return StepResult{1, -1.0, true};
      });
  EXPECT_FALSE(env.failure_return().has_value());
  EXPECT_FALSE(lowest_return(env).has_value());
}

TEST(FailureReturn, FailedRunCountOnSyntheticTaxiCurves) {
  const auto env = make("taxi");
  const double threshold = *lowest_return(*env);
  // Never delivering: truncated at -200, or below it after illegal pickups (-10 each); a run
  // that learned to deliver holds a positive return.
  const std::vector<std::vector<EvalPoint>> curves = {
      {{0, -200}, {500, -200}, {1000, -200}},
      {{0, -740}, {500, -227}, {1000, -236.5}},
      {{0, -200}, {500, -20}, {1000, 7.9}},
      {{0, -200}, {500, -199}, {1000, -199}},  // delivered once in a while: not failed
  };
  std::vector<StableMaximum> runs;
  for (const auto& c : curves) runs.push_back(first_stable_maximum(c));
  const GroupSummary g = summarize_runs(runs, threshold);
  EXPECT_EQ(g.runs, 4u);
  EXPECT_EQ(g.failed, 2u);
  // The old threshold, max_steps x the lowest reward (-2000), counted none of them.
  EXPECT_EQ(summarize_runs(runs, 200 * -10.0).failed, 0u);
}

TEST(RunnerOptimum, FiniteHorizonEqualsSolveOnThePapersScenarios) {
  const double expected[] = {94.0, 88.0, 81.0};    // map B, the built-in map
  const double expected_a[] = {95.0, 89.0, 84.0};  // map A, the first release's
  for (int32_t k = 1; k <= 3; ++k) {
    const GridWorld g = grid(k);
    const double fh = finite_horizon_value(g, g.max_steps());
    EXPECT_EQ(fh, solve(g, 0.99).optimal_return) << "scenario " << k;  // bit equality
    EXPECT_EQ(fh, expected[k - 1]) << "scenario " << k;
    const GridWorld a = xsq::test::map_a_scenario(k);
    const double fh_a = finite_horizon_value(a, a.max_steps());
    EXPECT_EQ(fh_a, solve(a, 0.99).optimal_return) << "map A, scenario " << k;
    EXPECT_EQ(fh_a, expected_a[k - 1]) << "map A, scenario " << k;
  }
}

TEST(RunnerOptimum, FrozenLake8x8BeatsTheStationaryGreedyReturn) {
  const auto env = make("frozenlake", {{"env.frozenlake.map", std::string("8x8")}});
  const double fh = finite_horizon_value(*env, env->max_steps());
  EXPECT_NEAR(fh, 0.9132, 1e-4);
  EXPECT_LT(solve(*env, 0.99).optimal_return, fh - 0.01);
}
