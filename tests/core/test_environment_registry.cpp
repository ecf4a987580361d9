// The environment registry (environment_registry.hpp), the exact-model interface and value
// iteration on a model that is not a grid world.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {

using xsq::Config;
using xsq::ErrorCode;
using xsq::test::error_of;

TEST(EnvironmentRegistry, GridIsRegisteredWithItsKeys) {
  const xsq::EnvironmentType& grid = xsq::find_environment("grid");
  EXPECT_EQ(grid.key_prefix, "env.grid.");
  std::vector<std::string> keys;
  for (const auto& k : grid.keys) keys.push_back(k.key);
  EXPECT_EQ(keys,
            (std::vector<std::string>{"env.grid.scenario", "env.grid.map", "env.grid.cell_size",
                                      "env.grid.actions", "env.grid.slip", "env.grid.features",
                                      "env.grid.action_features", "env.grid.max_steps"}));
  for (const auto& k : keys) {
    ASSERT_NE(xsq::find_key(k), nullptr) << k;  // in the configuration schema
    EXPECT_EQ(xsq::environment_of_key(k), &grid);
  }
  EXPECT_EQ(xsq::environment_of_key("alpha"), nullptr);
  const auto names = xsq::environment_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "grid"), names.end());
}

TEST(EnvironmentRegistry, GridByNameIsTheScenario) {
  for (int32_t k = 1; k <= 3; ++k) {
    Config cfg;
    cfg.set("env.grid.cell_size", int64_t{k});
    const auto env = xsq::make_environment("grid", cfg);
    const xsq::GridWorld scenario = xsq::GridWorld::scenario(k);
    ASSERT_EQ(env->num_states(), scenario.num_states());
    EXPECT_EQ(env->state_features(), scenario.state_features());
    EXPECT_EQ(env->action_features(), scenario.action_features());
    EXPECT_EQ(xsq::solve(*env, 0.99).q, xsq::solve(scenario, 0.99).q);
  }
}

TEST(EnvironmentRegistry, UnknownNameAndBadKeys) {
  const std::string msg =
      error_of([] { xsq::make_environment("nope", Config{}); }, ErrorCode::UnknownName);
  EXPECT_CONTAINS(msg, "unknown environment 'nope' (expected one of: ");
  EXPECT_CONTAINS(msg, "grid");
  Config bad;
  EXPECT_CONTAINS(
      error_of([&] { bad.set("env.grid.cell_size", int64_t{0}); }, ErrorCode::OutOfRange),
      "configuration key 'env.grid.cell_size' must be >= 1");
  EXPECT_CONTAINS(
      error_of([&] { bad.set("env.grid.features", std::string("polar")); },
               ErrorCode::InvalidArgument),
      "unknown value of configuration key 'env.grid.features': 'polar' (expected one of: "
      "unit, cells, fine)");
  EXPECT_TRUE(bad.explicit_values().empty());
}

TEST(EnvironmentRegistry, ParsesNameAndParameters) {
  const xsq::EnvironmentSpec s = xsq::parse_environment_spec("grid:cell_size=2,env.grid.actions=4");
  EXPECT_EQ(s.name, "grid");
  ASSERT_EQ(s.values.size(), 2u);
  EXPECT_EQ(s.values[0], (std::pair<std::string, std::string>{"env.grid.cell_size", "2"}));
  EXPECT_EQ(s.values[1], (std::pair<std::string, std::string>{"env.grid.actions", "4"}));
  EXPECT_TRUE(xsq::parse_environment_spec("grid").values.empty());
  error_of([] { xsq::parse_environment_spec("nope:x=1"); }, ErrorCode::UnknownName);
  EXPECT_CONTAINS(
      error_of([] { xsq::parse_environment_spec("grid:size=2"); }, ErrorCode::UnknownKey),
      "'size' (expected one of: scenario, map, cell_size, actions, slip");
  error_of([] { xsq::parse_environment_spec("grid:cell_size"); }, ErrorCode::InvalidArgument);
  error_of([] { xsq::parse_environment_spec("grid:cell_size=1,cell_size=2"); },
           ErrorCode::InvalidArgument);
  error_of([] { xsq::parse_environment_spec("grid:cell_size=x"); }, ErrorCode::WrongType);
  error_of([] { xsq::parse_environment_spec("grid:cell_size=0"); }, ErrorCode::OutOfRange);
  // ';' (the separator of plugin parameters) where ',' was meant: the message names ','; a bad
  // value without it, or with a ';' that starts no parameter, does not.
  EXPECT_CONTAINS(error_of([] { xsq::parse_environment_spec("grid:scenario=1;slip=0.1"); },
                           ErrorCode::WrongType),
                  "not '1;slip=0.1' (environment parameters are separated by ',', not ';')");
  EXPECT_CONTAINS(error_of([] { xsq::parse_environment_spec("grid:cell_size=0;actions=4"); },
                           ErrorCode::WrongType),
                  "(environment parameters are separated by ',', not ';')");
  EXPECT_EQ(error_of([] { xsq::parse_environment_spec("grid:cell_size=x"); }, ErrorCode::WrongType)
                .find("separated"),
            std::string::npos);
  EXPECT_EQ(
      error_of([] { xsq::parse_environment_spec("grid:cell_size=2;3"); }, ErrorCode::WrongType)
          .find("separated"),
      std::string::npos);
}

// A two-state MDP that is not a grid: from state 0, action 0 reaches the terminal state 1 with
// probability 0.5 (reward 10) and stays with 0.5 (reward -1); action 1 stays (reward 0).
class Coin final : public xsq::Environment, public xsq::FiniteModel {
 public:
  Coin() : xs_(xsq::Matrix::Zero(2, 1)), ms_(xsq::Matrix::Zero(2, 1)) {}
  int32_t num_states() const override { return 2; }
  int32_t num_actions() const override { return 2; }
  const xsq::Matrix& state_features() const override { return xs_; }
  const xsq::Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return 3; }
  int32_t reset(xsq::Rng&) override { return 0; }
  xsq::StepResult step(int32_t, int32_t, xsq::Rng&) override { return {}; }
  const xsq::FiniteModel* model() const override { return this; }
  void outcomes(int32_t, int32_t a, std::vector<xsq::Outcome>& out) const override {
    out.clear();
    if (a == 0) {
      out.push_back({0.5, 1, 10.0, true});
      out.push_back({0.5, 0, -1.0, false});
    } else {
      out.push_back({1.0, 0, 0.0, false});
    }
  }
  std::vector<xsq::StartState> start_distribution() const override { return {{0, 1.0}}; }
  bool is_terminal(int32_t s) const override { return s == 1; }

 private:
  xsq::Matrix xs_, ms_;
};

TEST(ValueIterationOnAModel, TwoStateCoin) {
  // V = 0.5 * 10 + 0.5 * (-1 + g V)  =>  V = 4.5 / (1 - 0.5 g).
  const double g = 0.9;
  const Coin coin;
  const xsq::Solution sol = xsq::solve(coin, g);
  const double v = 4.5 / (1 - 0.5 * g);
  EXPECT_NEAR(sol.q(0, 0), v, 1e-9);
  EXPECT_NEAR(sol.q(0, 1), g * v, 1e-9);
  EXPECT_EQ(sol.q(1, 0), 0.0);
  EXPECT_EQ(sol.policy, (std::vector<int32_t>{0, 0}));
  // Three steps: 4.5 + 0.5 * 4.5 + 0.25 * 4.5.
  EXPECT_NEAR(sol.optimal_return, 4.5 * 1.75, 1e-12);
}

TEST(ValueIterationOnAModel, NoModelIsAnError) {
  xsq::CallbackEnvironment env(
      xsq::Matrix::Zero(1, 1), xsq::Matrix::Zero(1, 1), 5, [](xsq::Rng&) { return 0; },
      [](int32_t, int32_t, xsq::Rng&) { return xsq::StepResult{}; });
  EXPECT_EQ(env.model(), nullptr);
  EXPECT_CONTAINS(error_of([&] { xsq::solve(env, 0.9); }, ErrorCode::InvalidArgument), "model");
}

TEST(GridModel, OutcomesFollowSlip) {
  const xsq::GridWorld det = xsq::GridWorld::scenario(1);
  std::vector<xsq::Outcome> out;
  det.outcomes(det.start_state(), 1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].probability, 1.0);
  EXPECT_EQ(out[0].next_state, det.move(det.start_state(), 1).next_state);
  xsq::GridOptions o;
  o.slip = 0.2;
  const xsq::GridWorld slip(xsq::GridMap::parse(xsq::builtin_base_map()), o);
  slip.outcomes(slip.start_state(), 2, out);
  ASSERT_EQ(out.size(), 8u);
  double total = 0.0;
  for (size_t b = 0; b < out.size(); ++b) {
    EXPECT_DOUBLE_EQ(out[b].probability, b == 2 ? 0.8 : 0.2 / 7) << b;
    EXPECT_EQ(out[b].next_state, slip.move(slip.start_state(), static_cast<int32_t>(b)).next_state);
    total += out[b].probability;
  }
  EXPECT_NEAR(total, 1.0, 1e-15);
  EXPECT_TRUE(slip.is_terminal(slip.state_id(1, 6)));  // map B's goal
  EXPECT_FALSE(slip.is_terminal(slip.start_state()));
  ASSERT_EQ(slip.start_distribution().size(), 1u);
  EXPECT_EQ(slip.start_distribution()[0].state, slip.start_state());
}

}  // namespace
