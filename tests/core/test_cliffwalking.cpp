// Environment "cliffwalking" (docs/environments-toytext.md): dynamics by hand, the model against
// step(), the optimum -13 from the exact model, features, keys, and Q-learning reaching -13.
#include <gtest/gtest.h>

#include <array>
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
  for (int64_t bad : {int64_t{-1}, int64_t{1000001}}) {
    const std::string m =
        error_of([&] { cfg.set("env.cliffwalking.max_steps", bad); }, ErrorCode::OutOfRange);
    EXPECT_CONTAINS(m, "configuration key 'env.cliffwalking.max_steps' must be in [0, 1000000]");
  }
  EXPECT_EQ(make(cfg)->max_steps(), 50);  // the refused value did not replace the old one
  const auto spec = xsq::parse_environment_spec("cliffwalking:max_steps=30,slippery=true");
  ASSERT_EQ(spec.values.size(), 2u);
  EXPECT_EQ(spec.values[0].first, "env.cliffwalking.max_steps");
  EXPECT_EQ(spec.values[1].first, "env.cliffwalking.slippery");
  EXPECT_CONTAINS(error_of([] { xsq::parse_environment_spec("cliffwalking:slippery=maybe"); },
                           ErrorCode::WrongType),
                  "env.cliffwalking.slippery");
}

Config slippery() {
  Config cfg;
  cfg.set("env.cliffwalking.slippery", true);
  return cfg;
}

// Gymnasium's CliffWalking-v1 with is_slippery=True (CliffWalkingSlippery-v1): the move taken is
// (a - 1) mod 4, a or (a + 1) mod 4, 1/3 each, in that order (up 0, right 1, down 2, left 3).
TEST(CliffWalking, SlipperyOutcomesByHand) {
  const auto env = make(slippery());
  std::vector<xsq::Outcome> out;
  const auto expect = [&](int32_t s, int32_t a, const std::vector<xsq::Outcome>& want) {
    env->model()->outcomes(s, a, out);
    ASSERT_EQ(out.size(), want.size()) << s << " " << a;
    for (size_t i = 0; i < want.size(); ++i) {
      EXPECT_EQ(out[i].probability, 1.0 / 3.0) << s << " " << a << " " << i;
      EXPECT_EQ(out[i].next_state, want[i].next_state) << s << " " << a << " " << i;
      EXPECT_EQ(out[i].reward, want[i].reward) << s << " " << a << " " << i;
      EXPECT_EQ(out[i].terminated, want[i].terminated) << s << " " << a << " " << i;
      // A slip into the cliff is a catastrophe too (docs/algorithms.md, "Catastrophes").
      EXPECT_EQ(out[i].catastrophe, want[i].reward == -100) << s << " " << a << " " << i;
    }
  };
  const double p = 1.0 / 3.0;
  // Right from the start: up (left of right) -> (2,0); right -> the cliff, back to the start,
  // -100; down -> the wall, stays.
  expect(id(3, 0), kRight,
         {{p, id(2, 0), -1, false}, {p, id(3, 0), -100, false}, {p, id(3, 0), -1, false}});
  // Up from the start: left -> wall, stays; up -> (2,0); right -> the cliff.
  expect(id(3, 0), kUp,
         {{p, id(3, 0), -1, false}, {p, id(2, 0), -1, false}, {p, id(3, 0), -100, false}});
  // Right along the cliff edge from (2,5): up -> (1,5); right -> (2,6); down -> the cliff.
  expect(id(2, 5), kRight,
         {{p, id(1, 5), -1, false}, {p, id(2, 6), -1, false}, {p, id(3, 0), -100, false}});
  // Down from (2,11): right -> wall, stays; down -> the goal, terminated; left -> (2,10).
  expect(id(2, 11), kDown,
         {{p, id(2, 11), -1, false}, {p, id(3, 11), -1, true}, {p, id(2, 10), -1, false}});
  // Left from (0,0): down -> (1,0); left -> wall; up -> wall.
  expect(id(0, 0), kLeft,
         {{p, id(1, 0), -1, false}, {p, id(0, 0), -1, false}, {p, id(0, 0), -1, false}});
  // The start distribution and the terminal state do not change.
  ASSERT_EQ(env->model()->start_distribution().size(), 1u);
  for (int32_t s = 0; s < 48; ++s) EXPECT_EQ(env->model()->is_terminal(s), s == 47) << s;
  // The action features: a third of the move (the perpendicular ones cancel).
  EXPECT_EQ(env->action_features()(kRight, 1), 1.0 / 3.0);
  EXPECT_EQ(env->action_features()(kUp, 0), -1.0 / 3.0);
  EXPECT_EQ(env->action_features()(kUp, 1), 0.0);
}

// Every pair: step() draws a listed outcome; on (2,5) right, 3 x 10^5 draws split 1/3 each
// (chi-square, 2 degrees of freedom, below 20).
TEST(CliffWalking, SlipperyStepsFollowTheModel) {
  const auto env = make(slippery());
  xsq::Rng rng(21);
  std::vector<xsq::Outcome> out;
  for (int32_t s = 0; s < 48; ++s)
    for (int32_t a = 0; a < 4; ++a) {
      env->model()->outcomes(s, a, out);
      for (int i = 0; i < 60; ++i) {
        const xsq::StepResult r = env->step(s, a, rng);
        bool listed = false;
        for (const auto& o : out)
          listed = listed || (o.next_state == r.next_state && o.reward == r.reward &&
                              o.terminated == r.terminated);
        EXPECT_TRUE(listed) << s << " " << a;
      }
    }
  std::array<int64_t, 3> counts{};
  constexpr int64_t kDraws = 300000;
  for (int64_t i = 0; i < kDraws; ++i) {
    const int32_t next = env->step(id(2, 5), kRight, rng).next_state;
    counts[next == id(1, 5) ? 0 : (next == id(2, 6) ? 1 : 2)] += 1;
  }
  double chi2 = 0.0;
  for (int64_t c : counts) chi2 += (c - kDraws / 3.0) * (c - kDraws / 3.0) / (kDraws / 3.0);
  EXPECT_LT(chi2, 20.0) << counts[0] << " " << counts[1] << " " << counts[2];
  // Not slippery (the default), no draw: the same stream after any number of steps.
  const auto firm = make();
  xsq::Rng a(4), b(4);
  for (int i = 0; i < 100; ++i) firm->step(id(2, 5), kRight, a);
  EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(CliffWalking, SlipperyOptimumWalksAwayFromTheCliff) {
  // The finite-horizon value is below the firm -13. From the start, up, right and down each slip
  // into the cliff with 1/3 (right of up, right itself, right of down); left cannot (down and
  // left hit the walls, up leaves): the optimal first move is left.
  const auto env = make(slippery());
  const double v = xsq::finite_horizon_value(*env, 200);
  EXPECT_LT(v, -13.0);
  EXPECT_GT(v, -200.0);
  const xsq::Solution sol = xsq::solve(*env, 0.99);
  EXPECT_EQ(sol.policy[36], kLeft);
}

// max_steps 0: Gymnasium's unlimited episode. Episodes are never truncated, no run counts as
// failed, greedy evaluation (which needs a limit) refuses it, and value iteration still solves it.
TEST(CliffWalking, UnlimitedEpisodes) {
  Config cfg;
  cfg.set("env.cliffwalking.max_steps", int64_t{0});
  const auto env = make(cfg);
  EXPECT_EQ(env->max_steps(), 0);
  EXPECT_FALSE(env->failure_return().has_value());
  xsq::Episode ep(*env);
  xsq::Rng rng(2);
  ep.reset(rng);
  for (int i = 0; i < 1000; ++i) {
    const auto o = ep.step(kLeft, rng);  // against the wall, forever
    EXPECT_FALSE(o.truncated);
    EXPECT_FALSE(o.terminated);
  }
  EXPECT_TRUE(ep.active());
  EXPECT_EQ(ep.steps(), 1000);
  EXPECT_DOUBLE_EQ(xsq::solve(*env, 1.0).optimal_return, -13.0);
  auto agent = xsq::make_agent("q", *env, Config());
  const std::string m =
      error_of([&] { xsq::evaluate_greedy(*agent, *env, 1, rng); }, ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(m, "max_steps > 0");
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
