// Environment "cliffwalking" (docs/environments-toytext.md): dynamics by hand, the model against
// step(), the optimum -13 from the exact model, features, keys, and Q-learning reaching -13.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/training.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {
using xsq::Config;
using xsq::ErrorCode;
using xsq::test::error_of;

constexpr int32_t kUp = 0, kRight = 1, kDown = 2, kLeft = 3;

int32_t id(int32_t r, int32_t c) {
  return r * 12 + c;
}

std::unique_ptr<xsq::Environment> make(const Config& cfg = Config()) {
  return xsq::make_environment("cliffwalking", cfg);
}

TEST(CliffWalking, Shape) {
  const auto env = make();
  EXPECT_EQ(env->num_states(), 48);
  EXPECT_EQ(env->num_actions(), 4);
  EXPECT_EQ(env->max_steps(), 200);
  xsq::Rng rng(1);
  EXPECT_EQ(env->reset(rng), id(3, 0));
  ASSERT_NE(env->model(), nullptr);
  const auto start = env->model()->start_distribution();
  ASSERT_EQ(start.size(), 1u);
  EXPECT_EQ(start[0].state, 36);
  EXPECT_DOUBLE_EQ(start[0].probability, 1.0);
  for (int32_t s = 0; s < 48; ++s) EXPECT_EQ(env->model()->is_terminal(s), s == 47) << s;
}

TEST(CliffWalking, StepsByHand) {
  const auto env = make();
  xsq::Rng rng(7);
  struct Case {
    int32_t state, action, next;
    double reward;
    bool terminated;
  };
  const std::vector<Case> cases = {
      {id(3, 0), kUp, id(2, 0), -1, false},       // off the start
      {id(3, 0), kRight, id(3, 0), -100, false},  // into the cliff: back to the start
      {id(3, 0), kLeft, id(3, 0), -1, false},     // wall: stay
      {id(3, 0), kDown, id(3, 0), -1, false},     // wall: stay
      {id(2, 5), kDown, id(3, 0), -100, false},   // into the cliff from above
      {id(2, 1), kDown, id(3, 0), -100, false},   // the cliff's first cell
      {id(2, 10), kDown, id(3, 0), -100, false},  // the cliff's last cell
      {id(2, 11), kDown, id(3, 11), -1, true},    // into the goal
      {id(0, 0), kUp, id(0, 0), -1, false},       // top wall
      {id(0, 11), kRight, id(0, 11), -1, false},  // right wall
      {id(1, 4), kRight, id(1, 5), -1, false},    // open move
      {id(1, 4), kLeft, id(1, 3), -1, false},     // open move
      {id(2, 0), kRight, id(2, 1), -1, false},    // along the cliff edge
      {id(3, 11), kLeft, id(3, 0), -100, false},  // from the goal (never acted from)
  };
  for (const auto& c : cases) {
    const xsq::StepResult r = env->step(c.state, c.action, rng);
    EXPECT_EQ(r.next_state, c.next) << c.state << " " << c.action;
    EXPECT_DOUBLE_EQ(r.reward, c.reward) << c.state << " " << c.action;
    EXPECT_EQ(r.terminated, c.terminated) << c.state << " " << c.action;
  }
  EXPECT_THROW(env->step(48, 0, rng), xsq::Error);
  EXPECT_THROW(env->step(0, 4, rng), xsq::Error);
}

TEST(CliffWalking, ModelAgreesWithStep) {
  const auto env = make();
  xsq::Rng rng(3);
  std::vector<xsq::Outcome> out;
  for (int32_t s = 0; s < 48; ++s) {
    for (int32_t a = 0; a < 4; ++a) {
      env->model()->outcomes(s, a, out);
      ASSERT_EQ(out.size(), 1u);
      EXPECT_DOUBLE_EQ(out[0].probability, 1.0);
      const xsq::StepResult r = env->step(s, a, rng);
      EXPECT_EQ(out[0].next_state, r.next_state);
      EXPECT_EQ(out[0].reward, r.reward);
      EXPECT_EQ(out[0].terminated, r.terminated);
    }
  }
}

TEST(CliffWalking, OptimalReturnIsMinus13) {
  const auto env = make();
  // Up, 11 times right, down: 13 steps of -1.
  const xsq::Solution sol = xsq::solve(*env, 1.0);
  EXPECT_DOUBLE_EQ(sol.optimal_return, -13.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*env, 200), -13.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*env, 13), -13.0);
  // Within 12 steps the goal is out of reach: the best is 12 steps of -1.
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*env, 12), -12.0);
  EXPECT_EQ(sol.policy[36], kUp);
  for (int32_t c = 0; c < 11; ++c) EXPECT_EQ(sol.policy[static_cast<size_t>(id(2, c))], kRight);
  EXPECT_EQ(sol.policy[static_cast<size_t>(id(2, 11))], kDown);
}

TEST(CliffWalking, Features) {
  const auto env = make();
  const xsq::Matrix& xs = env->state_features();
  ASSERT_EQ(xs.rows(), 48);
  ASSERT_EQ(xs.cols(), 2);
  // The grid world's "unit" features: the cell centre over the larger side (12).
  EXPECT_DOUBLE_EQ(xs(id(3, 0), 0), 3.5 / 12);
  EXPECT_DOUBLE_EQ(xs(id(3, 0), 1), 0.5 / 12);
  EXPECT_DOUBLE_EQ(xs(id(0, 11), 0), 0.5 / 12);
  EXPECT_DOUBLE_EQ(xs(id(0, 11), 1), 11.5 / 12);
  const xsq::Matrix& ms = env->action_features();
  ASSERT_EQ(ms.rows(), 4);
  ASSERT_EQ(ms.cols(), 2);
  const double expected[4][2] = {{-1, 0}, {0, 1}, {1, 0}, {0, -1}};  // (d_row, d_col)
  for (int32_t a = 0; a < 4; ++a) {
    EXPECT_EQ(ms(a, 0), expected[a][0]);
    EXPECT_EQ(ms(a, 1), expected[a][1]);
  }
}

TEST(CliffWalking, Keys) {
  Config cfg;
  cfg.set("env.cliffwalking.max_steps", int64_t{50});
  EXPECT_EQ(make(cfg)->max_steps(), 50);
  const std::string m =
      error_of([&] { cfg.set("env.cliffwalking.max_steps", int64_t{0}); }, ErrorCode::OutOfRange);
  EXPECT_NE(m.find("env.cliffwalking.max_steps"), std::string::npos) << m;
  EXPECT_EQ(make(cfg)->max_steps(), 50);  // the refused value did not replace the old one
  const auto spec = xsq::parse_environment_spec("cliffwalking:max_steps=30");
  ASSERT_EQ(spec.values.size(), 1u);
  EXPECT_EQ(spec.values[0].first, "env.cliffwalking.max_steps");
}

// Q-learning with the library's defaults (alpha 0.1, gamma 0.99, epsilon 1 -> 0.25 over 50,000
// steps) reaches the optimal greedy return -13. Measured: the first evaluation (every 500 steps) at
// -13 comes at steps 11,500 to 19,500 for seeds 0..19 (mean about 16,000); the budget, 40,000, is
// twice the slowest.
TEST(CliffWalking, QLearningReachesTheOptimum) {
  constexpr int64_t kBudget = 40000;
  const auto env = make();
  for (uint64_t seed = 0; seed < 10; ++seed) {
    auto agent = xsq::make_agent("q", *env, Config());
    xsq::TrainOptions o;
    o.steps = kBudget;
    o.eval_every = 500;
    o.eval_episodes = 1;  // deterministic: one greedy episode is the greedy return (ties aside)
    o.seed = seed;
    int64_t reached = -1;
    xsq::train(*agent, *env, o, [&](const xsq::EvalPoint& p) {
      if (p.mean_return == -13.0) {
        reached = p.step;
        return false;
      }
      return true;
    });
    std::cout << "seed " << seed << ": greedy return -13 at step " << reached << "\n";
    EXPECT_GE(reached, 0) << "seed " << seed << " did not reach -13 within " << kBudget;
  }
}

}  // namespace

// layout(): S and G where reset() starts and the episode ends, C exactly on the cells a step
// into which costs -100 and returns to the start.
TEST(CliffWalking, LayoutAgreesWithTheDynamics) {
  const auto env = make();
  const std::vector<std::string> layout = env->layout();
  ASSERT_EQ(layout.size(), 4u);
  xsq::Rng rng(0);
  const int32_t start = env->reset(rng);
  for (int32_t r = 0; r < 4; ++r) {
    ASSERT_EQ(layout[static_cast<size_t>(r)].size(), 12u);
    for (int32_t c = 0; c < 12; ++c) {
      const char ch = layout[static_cast<size_t>(r)][static_cast<size_t>(c)];
      EXPECT_EQ(ch == 'S', id(r, c) == start) << r << "," << c;
      EXPECT_EQ(ch == 'G', env->model()->is_terminal(id(r, c))) << r << "," << c;
      // Step into (r, c) from the cell above it (row 0: from below).
      const int32_t from = r > 0 ? id(r - 1, c) : id(r + 1, c);
      const xsq::StepResult into = env->step(from, r > 0 ? kDown : kUp, rng);
      const bool cliff = into.reward == -100.0;
      EXPECT_EQ(ch == 'C', cliff) << r << "," << c;
      if (cliff) {
        EXPECT_EQ(into.next_state, start);
      }
      EXPECT_TRUE(ch == 'C' || ch == 'S' || ch == 'G' || ch == '.') << ch;
    }
  }
}
