// Environment "frozenlake" (docs/environments-toytext.md): dynamics by hand, slip frequencies, the
// model against step(), the finite-horizon optima 0.7442 (4x4) and 0.9132 (8x8), features, keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {
using xsq::Config;
using xsq::ErrorCode;
using xsq::test::error_of;

constexpr int32_t kLeft = 0, kDown = 1, kRight = 2, kUp = 3;

std::unique_ptr<xsq::Environment> make(const std::string& map, bool slippery = true) {
  Config cfg;
  cfg.set("env.frozenlake.map", map);
  cfg.set("env.frozenlake.slippery", slippery);
  return xsq::make_environment("frozenlake", cfg);
}

TEST(FrozenLake, ShapeAndStepLimits) {
  const auto small = make("4x4");
  EXPECT_EQ(small->num_states(), 16);
  EXPECT_EQ(small->num_actions(), 4);
  EXPECT_EQ(small->max_steps(), 100);
  const auto big = make("8x8");
  EXPECT_EQ(big->num_states(), 64);
  EXPECT_EQ(big->max_steps(), 200);
  Config cfg;
  cfg.set("env.frozenlake.max_steps", int64_t{30});
  EXPECT_EQ(xsq::make_environment("frozenlake", cfg)->max_steps(), 30);
  // The default map and slipperiness.
  const auto dflt = xsq::make_environment("frozenlake", Config());
  EXPECT_EQ(dflt->num_states(), 16);
  EXPECT_DOUBLE_EQ(dflt->action_features()(kDown, 0), 1.0 / 3.0);
  xsq::Rng rng(0);
  EXPECT_EQ(small->reset(rng), 0);
  EXPECT_EQ(big->reset(rng), 0);
}

TEST(FrozenLake, TerminalStates) {
  // 4x4: SFFF / FHFH / FFFH / HFFG.
  const auto env = make("4x4");
  const std::vector<int32_t> terminal4 = {5, 7, 11, 12, 15};
  for (int32_t s = 0; s < 16; ++s) {
    const bool expected = std::find(terminal4.begin(), terminal4.end(), s) != terminal4.end();
    EXPECT_EQ(env->model()->is_terminal(s), expected) << s;
  }
  // 8x8: holes at (2,3) (3,5) (4,3) (5,1) (5,2) (5,6) (6,1) (6,4) (6,6) (7,3), goal (7,7).
  const auto big = make("8x8");
  const std::vector<int32_t> terminal8 = {19, 29, 35, 41, 42, 46, 49, 52, 54, 59, 63};
  for (int32_t s = 0; s < 64; ++s) {
    const bool expected = std::find(terminal8.begin(), terminal8.end(), s) != terminal8.end();
    EXPECT_EQ(big->model()->is_terminal(s), expected) << s;
  }
}

TEST(FrozenLake, DeterministicStepsByHand) {
  const auto env = make("4x4", false);
  xsq::Rng rng(5);
  struct Case {
    int32_t state, action, next;
    double reward;
    bool terminated;
  };
  const std::vector<Case> cases = {
      {0, kLeft, 0, 0, false},    // wall: stay
      {0, kUp, 0, 0, false},      // wall: stay
      {0, kRight, 1, 0, false},   // frozen
      {0, kDown, 4, 0, false},    // frozen
      {1, kDown, 5, 0, true},     // into a hole: 0, terminated
      {6, kRight, 7, 0, true},    // hole (1,3)
      {14, kRight, 15, 1, true},  // into the goal: 1, terminated
      {10, kDown, 14, 0, false},  // frozen
  };
  for (const auto& c : cases) {
    const xsq::StepResult r = env->step(c.state, c.action, rng);
    EXPECT_EQ(r.next_state, c.next) << c.state << " " << c.action;
    EXPECT_DOUBLE_EQ(r.reward, c.reward) << c.state << " " << c.action;
    EXPECT_EQ(r.terminated, c.terminated) << c.state << " " << c.action;
  }
  // Acting from a hole or the goal (an episode never does) stays there, 0, terminated, as
  // Gymnasium's transition table.
  for (int32_t s : {5, 15}) {
    for (int32_t a = 0; a < 4; ++a) {
      const xsq::StepResult r = env->step(s, a, rng);
      EXPECT_EQ(r.next_state, s);
      EXPECT_EQ(r.reward, 0.0);
      EXPECT_TRUE(r.terminated);
    }
  }
  EXPECT_THROW(env->step(16, 0, rng), xsq::Error);
  EXPECT_THROW(env->step(0, 4, rng), xsq::Error);
}

TEST(FrozenLake, SlipperyOutcomesByHand) {
  const auto env = make("4x4");
  std::vector<xsq::Outcome> out;
  // Down from (0,1): (a-1) = left -> (0,0), down -> hole (1,1), (a+1) = right -> (0,2).
  env->model()->outcomes(1, kDown, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].next_state, 0);
  EXPECT_EQ(out[1].next_state, 5);
  EXPECT_TRUE(out[1].terminated);
  EXPECT_EQ(out[2].next_state, 2);
  for (const auto& o : out) EXPECT_DOUBLE_EQ(o.probability, 1.0 / 3.0);
  // Right from (3,2): (a-1) = down -> wall, stays (3,2); right -> goal; up -> (2,2).
  env->model()->outcomes(14, kRight, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].next_state, 14);
  EXPECT_EQ(out[1].next_state, 15);
  EXPECT_EQ(out[1].reward, 1.0);
  EXPECT_EQ(out[2].next_state, 10);
  // Left from the start: up -> stay, left -> stay, down -> (1,0).
  env->model()->outcomes(0, kLeft, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].next_state, 0);
  EXPECT_EQ(out[1].next_state, 0);
  EXPECT_EQ(out[2].next_state, 4);
}

// Every (state, action) of both maps, slippery or not: probabilities sum to 1, and every draw of
// step() (300 per pair when slippery) is a listed outcome with its reward and termination.
TEST(FrozenLake, ModelSumsToOneAndAgreesWithStep) {
  for (const char* map : {"4x4", "8x8"}) {
    for (bool slippery : {true, false}) {
      const auto env = make(map, slippery);
      xsq::Rng rng(11);
      std::vector<xsq::Outcome> out;
      for (int32_t s = 0; s < env->num_states(); ++s) {
        for (int32_t a = 0; a < 4; ++a) {
          env->model()->outcomes(s, a, out);
          double total = 0.0;
          for (const auto& o : out) total += o.probability;
          EXPECT_NEAR(total, 1.0, 1e-12);
          for (int i = 0; i < (slippery ? 300 : 3); ++i) {
            const xsq::StepResult r = env->step(s, a, rng);
            bool listed = false;
            for (const auto& o : out)
              listed = listed || (o.next_state == r.next_state && o.reward == r.reward &&
                                  o.terminated == r.terminated);
            EXPECT_TRUE(listed) << map << " " << s << " " << a;
          }
        }
      }
    }
  }
}

// 10^6 draws of one (state, action) with three distinct next states: Pearson's chi-square with 2
// degrees of freedom must stay below 20 (its survival function at 20 is exp(-10) = 4.5e-5).
TEST(FrozenLake, SlipFrequencies) {
  // (1,2) on 4x4 is frozen; action down: left -> hole (1,1), down -> (2,2), right -> hole (1,3).
  // Three distinct next states, 1/3 each.
  const auto env = make("4x4");
  xsq::Rng rng(2024);
  constexpr int64_t kDraws = 1000000;
  std::array<int64_t, 3> counts{};
  for (int64_t i = 0; i < kDraws; ++i) {
    const int32_t next = env->step(6, kDown, rng).next_state;
    if (next == 5)
      ++counts[0];
    else if (next == 10)
      ++counts[1];
    else if (next == 7)
      ++counts[2];
    else
      ADD_FAILURE() << "unexpected next state " << next;
  }
  const double expected = kDraws / 3.0;
  double chi2 = 0.0;
  for (int64_t c : counts) chi2 += (c - expected) * (c - expected) / expected;
  EXPECT_LT(chi2, 20.0) << counts[0] << " " << counts[1] << " " << counts[2];
  // Not slippery: always the intended move.
  const auto firm = make("4x4", false);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(firm->step(6, kDown, rng).next_state, 10);
}

TEST(FrozenLake, FiniteHorizonOptima) {
  // Best probability of reaching the goal within the step limit, from the start.
  const auto small = make("4x4");
  const double p4 = xsq::finite_horizon_value(*small, 100);
  EXPECT_NEAR(p4, 0.7442, 1e-4) << p4;
  const auto big = make("8x8");
  const double p8 = xsq::finite_horizon_value(*big, 200);
  EXPECT_NEAR(p8, 0.9132, 1e-4) << p8;
  // The same recursion written independently (numpy, from Gymnasium's transition table) gives
  // 0.7441902878 and 0.9132201502.
  EXPECT_NEAR(p4, 0.7441902878, 1e-9);
  EXPECT_NEAR(p8, 0.9132201502, 1e-9);
  // The stationary greedy policy of gamma = 1 value iteration, truncated, cannot do better.
  EXPECT_LE(xsq::solve(*small, 1.0, 1e-12, 1000000).optimal_return, p4 + 1e-12);
  // Not slippery: a shortest path of 6 (4x4) or 14 (8x8) moves reaches the goal for sure.
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*make("4x4", false), 100), 1.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*make("4x4", false), 6), 1.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*make("4x4", false), 5), 0.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*make("8x8", false), 14), 1.0);
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*make("8x8", false), 13), 0.0);
}

TEST(FrozenLake, Features) {
  const auto env = make("8x8");
  const xsq::Matrix& xs = env->state_features();
  ASSERT_EQ(xs.rows(), 64);
  ASSERT_EQ(xs.cols(), 2);
  EXPECT_DOUBLE_EQ(xs(0, 0), 0.5 / 8);
  EXPECT_DOUBLE_EQ(xs(63, 0), 7.5 / 8);
  EXPECT_DOUBLE_EQ(xs(10, 0), 1.5 / 8);  // (1, 2)
  EXPECT_DOUBLE_EQ(xs(10, 1), 2.5 / 8);
  const double moves[4][2] = {{0, -1}, {1, 0}, {0, 1}, {-1, 0}};  // left, down, right, up
  const auto firm = make("4x4", false);
  for (int32_t a = 0; a < 4; ++a) {
    // Slippery: the expected displacement, a third of the move (the perpendicular ones cancel).
    EXPECT_DOUBLE_EQ(env->action_features()(a, 0), moves[a][0] / 3.0);
    EXPECT_DOUBLE_EQ(env->action_features()(a, 1), moves[a][1] / 3.0);
    EXPECT_EQ(firm->action_features()(a, 0), moves[a][0]);
    EXPECT_EQ(firm->action_features()(a, 1), moves[a][1]);
  }
}

TEST(FrozenLake, KeyErrors) {
  Config cfg;
  const std::string m = error_of([&] { cfg.set("env.frozenlake.map", std::string("16x16")); },
                                 ErrorCode::InvalidArgument);
  EXPECT_NE(m.find("env.frozenlake.map"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown value"), std::string::npos) << m;
  EXPECT_NE(m.find("(expected one of: 4x4, 8x8)"), std::string::npos) << m;
  Config neg;
  const std::string n =
      error_of([&] { neg.set("env.frozenlake.max_steps", int64_t{-1}); }, ErrorCode::OutOfRange);
  EXPECT_NE(n.find("env.frozenlake.max_steps"), std::string::npos) << n;
  const auto spec = xsq::parse_environment_spec("frozenlake:map=8x8,slippery=false");
  ASSERT_EQ(spec.values.size(), 2u);
  EXPECT_EQ(spec.values[0].first, "env.frozenlake.map");
  EXPECT_EQ(spec.values[1].first, "env.frozenlake.slippery");
}

// A custom map (desc): rows separated by '/', any rectangle. "SHF/FFG" is
//   (0,0) S  (0,1) H  (0,2) F
//   (1,0) F  (1,1) F  (1,2) G
// state ids row * 3 + col: 0 S, 1 H, 2 F, 3 F, 4 F, 5 G.
std::unique_ptr<xsq::Environment> custom(const std::string& desc, bool slippery,
                                         const std::string& schedule = "",
                                         double success_rate = -1.0) {
  Config cfg;
  cfg.set("env.frozenlake.desc", desc);
  cfg.set("env.frozenlake.slippery", slippery);
  if (!schedule.empty()) cfg.set("env.frozenlake.reward_schedule", schedule);
  if (success_rate >= 0.0) cfg.set("env.frozenlake.success_rate", success_rate);
  return xsq::make_environment("frozenlake", cfg);
}

// The message of the InvalidArgument error a frozenlake refuses `value` of text key `key` with.
std::string refused_text(const std::string& key, const std::string& value) {
  Config cfg;
  cfg.set(key, value);
  return error_of([&] { xsq::make_environment("frozenlake", cfg); }, ErrorCode::InvalidArgument);
}

TEST(FrozenLake, CustomMapByHand) {
  const auto env = custom("SHF/FFG", false);
  EXPECT_EQ(env->num_states(), 6);
  EXPECT_EQ(env->max_steps(), 100);  // FrozenLake-v1's limit
  EXPECT_EQ(env->layout(), (std::vector<std::string>{"SHF", "FFG"}));
  for (int32_t s = 0; s < 6; ++s) EXPECT_EQ(env->model()->is_terminal(s), s == 1 || s == 5) << s;
  xsq::Rng rng(3);
  EXPECT_EQ(env->reset(rng), 0);
  struct Case {
    int32_t state, action, next;
    double reward;
    bool terminated;
  };
  const std::vector<Case> cases = {
      {0, kRight, 1, 0, true},   // into the hole
      {0, kDown, 3, 0, false},   // frozen
      {0, kUp, 0, 0, false},     // wall: stay on the start
      {2, kDown, 5, 1, true},    // into the goal from above
      {2, kRight, 2, 0, false},  // wall
      {3, kRight, 4, 0, false},  // frozen
      {4, kRight, 5, 1, true},   // into the goal
      {4, kUp, 1, 0, true},      // into the hole from below
      {3, kUp, 0, 0, false},     // back onto the start
  };
  for (const auto& c : cases) {
    const xsq::StepResult r = env->step(c.state, c.action, rng);
    EXPECT_EQ(r.next_state, c.next) << c.state << " " << c.action;
    EXPECT_EQ(r.reward, c.reward) << c.state << " " << c.action;
    EXPECT_EQ(r.terminated, c.terminated) << c.state << " " << c.action;
  }
  // Features: the cell centre over the larger side (3).
  EXPECT_DOUBLE_EQ(env->state_features()(5, 0), 1.5 / 3);
  EXPECT_DOUBLE_EQ(env->state_features()(5, 1), 2.5 / 3);
  EXPECT_DOUBLE_EQ(env->state_features()(0, 0), 0.5 / 3);
  // Gymnasium's 4x4 map as a desc is the 4x4 environment.
  const auto same = custom("SFFF/FHFH/FFFH/HFFG", true);
  const auto four = make("4x4");
  std::vector<xsq::Outcome> a, b;
  for (int32_t s = 0; s < 16; ++s)
    for (int32_t act = 0; act < 4; ++act) {
      same->model()->outcomes(s, act, a);
      four->model()->outcomes(s, act, b);
      ASSERT_EQ(a.size(), b.size());
      for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].probability, b[i].probability);
        EXPECT_EQ(a[i].next_state, b[i].next_state);
        EXPECT_EQ(a[i].reward, b[i].reward);
        EXPECT_EQ(a[i].terminated, b[i].terminated);
      }
    }
  // desc replaces the map key (Gymnasium's rule), and max_steps still overrides the limit.
  Config cfg;
  cfg.set("env.frozenlake.map", std::string("8x8"));
  cfg.set("env.frozenlake.desc", std::string("SG"));
  cfg.set("env.frozenlake.max_steps", int64_t{7});
  const auto tiny = xsq::make_environment("frozenlake", cfg);
  EXPECT_EQ(tiny->num_states(), 2);
  EXPECT_EQ(tiny->max_steps(), 7);
  // Each step reaches the goal with 1/3 at best (right, up or down: one of the three moves).
  EXPECT_NEAR(xsq::finite_horizon_value(*tiny, 7), 1.0 - std::pow(2.0 / 3.0, 7), 1e-12);
}

TEST(FrozenLake, RewardScheduleByHand) {
  // Goal 2, hole -1, frozen (and start) -0.5.
  const auto env = custom("SHF/FFG", false, "2/-1/-0.5");
  xsq::Rng rng(3);
  struct Case {
    int32_t state, action, next;
    double reward;
    bool terminated;
  };
  const std::vector<Case> cases = {
      {0, kRight, 1, -1, true},    // hole
      {0, kDown, 3, -0.5, false},  // frozen
      {0, kLeft, 0, -0.5, false},  // stays on the start: the frozen reward
      {3, kUp, 0, -0.5, false},    // onto the start
      {4, kRight, 5, 2, true},     // goal
  };
  for (const auto& c : cases) {
    const xsq::StepResult r = env->step(c.state, c.action, rng);
    EXPECT_EQ(r.next_state, c.next) << c.state << " " << c.action;
    EXPECT_EQ(r.reward, c.reward) << c.state << " " << c.action;
    EXPECT_EQ(r.terminated, c.terminated) << c.state << " " << c.action;
  }
  // A step into a hole is a catastrophe whatever its reward; into the goal or onto ice, not.
  EXPECT_TRUE(env->step(0, kRight, rng).catastrophe);
  EXPECT_FALSE(env->step(4, kRight, rng).catastrophe);
  EXPECT_FALSE(env->step(0, kDown, rng).catastrophe);
  // Acting from a terminal cell: 0, whatever the schedule (Gymnasium's table).
  std::vector<xsq::Outcome> out;
  env->model()->outcomes(1, kDown, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reward, 0.0);
  EXPECT_EQ(out[0].next_state, 1);
  // Not slippery, the best return: down, right, right = -0.5 - 0.5 + 2 = 1.
  EXPECT_DOUBLE_EQ(xsq::finite_horizon_value(*env, 100), 1.0);
  // The failure return: the best episode that reaches no goal. Frozen steps cost, so it is the
  // hole at once (-1) or 100 frozen steps (-50): -1.
  EXPECT_EQ(env->failure_return(), -1.0);
  // Frozen steps that pay: 99 of them (0.25 each), then the hole (-1): 23.75 beats 100 x 0.25.
  EXPECT_EQ(custom("SHF/FFG", false, "1/-1/0.25")->failure_return(), 100 * 0.25);
  EXPECT_EQ(custom("SHF/FFG", false, "1/3/0.25")->failure_return(), 99 * 0.25 + 3);
  // The default schedule written out is the default.
  EXPECT_EQ(custom("SHF/FFG", true, "1/0/0")->failure_return(), 0.0);
}

TEST(FrozenLake, SuccessRateOutcomesByHand) {
  std::vector<xsq::Outcome> out;
  // 0.5: from (1,0) right: (a-1) = down -> wall, stays at 3 (1/4); right -> 4 (1/2); (a+1) = up
  // -> the start 0 (1/4).
  const auto half = custom("SHF/FFG", true, "", 0.5);
  half->model()->outcomes(3, kRight, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].next_state, 3);
  EXPECT_EQ(out[0].probability, 0.25);
  EXPECT_EQ(out[1].next_state, 4);
  EXPECT_EQ(out[1].probability, 0.5);
  EXPECT_EQ(out[2].next_state, 0);
  EXPECT_EQ(out[2].probability, 0.25);
  // The action features: the expected displacement, half of the move.
  EXPECT_EQ(half->action_features()(kRight, 1), 0.5);
  EXPECT_EQ(half->action_features()(kRight, 0), 0.0);
  EXPECT_EQ(half->action_features()(kUp, 0), -0.5);
  // 1: only the intended move (the perpendicular ones have probability 0 and are left out).
  const auto sure = custom("SHF/FFG", true, "", 1.0);
  sure->model()->outcomes(3, kRight, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].next_state, 4);
  EXPECT_EQ(out[0].probability, 1.0);
  xsq::Rng rng(9);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(sure->step(3, kRight, rng).next_state, 4);
  // 0: never the intended move; the two perpendicular ones, 1/2 each.
  const auto never = custom("SHF/FFG", true, "", 0.0);
  never->model()->outcomes(3, kRight, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].next_state, 3);
  EXPECT_EQ(out[0].probability, 0.5);
  EXPECT_EQ(out[1].next_state, 0);
  EXPECT_EQ(out[1].probability, 0.5);
  int32_t stayed = 0;
  for (int i = 0; i < 1000; ++i) {
    const int32_t next = never->step(3, kRight, rng).next_state;
    EXPECT_TRUE(next == 3 || next == 0) << next;
    stayed += next == 3 ? 1 : 0;
  }
  EXPECT_GT(stayed, 400);
  EXPECT_LT(stayed, 600);
  // Not slippery, success_rate plays no part.
  const auto firm = custom("SHF/FFG", false, "", 0.5);
  firm->model()->outcomes(3, kRight, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].next_state, 4);
  EXPECT_EQ(firm->action_features()(kRight, 1), 1.0);
}

// 10^6 draws at success_rate 0.6 of a pair with three distinct next states: (0.2, 0.6, 0.2), the
// chi-square (2 degrees of freedom) below 20.
TEST(FrozenLake, SuccessRateFrequencies) {
  Config cfg;
  cfg.set("env.frozenlake.success_rate", 0.6);
  const auto env = xsq::make_environment("frozenlake", cfg);
  // (1,2) on 4x4, action down: left -> hole 5, down -> 10, right -> hole 7.
  std::vector<xsq::Outcome> out;
  env->model()->outcomes(6, kDown, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].next_state, 5);
  EXPECT_EQ(out[1].next_state, 10);
  EXPECT_EQ(out[2].next_state, 7);
  EXPECT_DOUBLE_EQ(out[0].probability, 0.2);
  EXPECT_DOUBLE_EQ(out[1].probability, 0.6);
  EXPECT_DOUBLE_EQ(out[2].probability, 0.2);
  xsq::Rng rng(77);
  constexpr int64_t kDraws = 1000000;
  std::array<int64_t, 3> counts{};
  for (int64_t i = 0; i < kDraws; ++i) {
    const int32_t next = env->step(6, kDown, rng).next_state;
    counts[next == 5 ? 0 : (next == 10 ? 1 : 2)] += 1;
    if (next != 5 && next != 10 && next != 7) ADD_FAILURE() << next;
  }
  const double expected[3] = {0.2 * kDraws, 0.6 * kDraws, 0.2 * kDraws};
  double chi2 = 0.0;
  for (int k = 0; k < 3; ++k)
    chi2 += (counts[static_cast<size_t>(k)] - expected[k]) *
            (counts[static_cast<size_t>(k)] - expected[k]) / expected[k];
  EXPECT_LT(chi2, 20.0) << counts[0] << " " << counts[1] << " " << counts[2];
  // The default 1/3 given explicitly is the default: the same draws, step by step.
  Config third;
  third.set("env.frozenlake.success_rate", 1.0 / 3.0);
  const auto a = xsq::make_environment("frozenlake", third);
  const auto b = xsq::make_environment("frozenlake", Config());
  xsq::Rng ra(5), rb(5);
  for (int i = 0; i < 1000; ++i)
    EXPECT_EQ(a->step(6, i % 4, ra).next_state, b->step(6, i % 4, rb).next_state);
}

TEST(FrozenLake, SeveralStartCells) {
  // Gymnasium's start distribution: uniform over the S cells.
  const auto env = custom("SFS/HFG", false);
  const auto start = env->model()->start_distribution();
  ASSERT_EQ(start.size(), 2u);
  EXPECT_EQ(start[0].state, 0);
  EXPECT_EQ(start[1].state, 2);
  EXPECT_EQ(start[0].probability, 0.5);
  EXPECT_EQ(start[1].probability, 0.5);
  xsq::Rng rng(4);
  int32_t first = 0;
  for (int i = 0; i < 1000; ++i) {
    const int32_t s = env->reset(rng);
    ASSERT_TRUE(s == 0 || s == 2) << s;
    first += s == 0 ? 1 : 0;
  }
  EXPECT_GT(first, 400);
  EXPECT_LT(first, 600);
  // Stepping onto the other start cell gives the frozen reward and goes on.
  const xsq::StepResult r = env->step(1, kRight, rng);
  EXPECT_EQ(r.next_state, 2);
  EXPECT_FALSE(r.terminated);
}

TEST(FrozenLake, DescErrorsNameTheKeyAndTheFault) {
  const auto refused = [](const std::string& desc) {
    return refused_text("env.frozenlake.desc", desc);
  };
  std::string m = refused("FFFF/FHFH/FFFH/HFFG");
  EXPECT_CONTAINS(m, "environment 'frozenlake': configuration key 'env.frozenlake.desc'");
  EXPECT_CONTAINS(m, "no start cell 'S'");
  EXPECT_CONTAINS(refused("SFFF/FHFH/FFFH/HFFF"), "no goal cell 'G'");
  m = refused("SFFF/FHF/FFFH/HFFG");
  EXPECT_CONTAINS(m, "row 2 has 3 cells but row 1 has 4");
  m = refused("SFFF/FHXH/FFFH/HFFG");
  EXPECT_CONTAINS(m, "row 2, column 3: 'X' is not a cell letter");
  EXPECT_CONTAINS(refused("sfff/fhfh/fffh/hffg"), "row 1, column 1: 's' is not a cell letter");
  EXPECT_CONTAINS(refused("SFFF FHFH"), "row 1, column 5: character code 32");
  EXPECT_CONTAINS(refused("SFFF,FHFH,FFFH,HFFG"), "row 1, column 5: ','");
  EXPECT_CONTAINS(refused("SFFF//HFFG"), "row 2 is empty");
  EXPECT_CONTAINS(refused("SG/"), "row 2 is empty");
  EXPECT_CONTAINS(refused("/SG"), "row 1 is empty");
  std::string huge = "S" + std::string(2047, 'F');
  for (int r = 1; r < 1024; ++r) huge += "/" + std::string(2048, 'F');
  huge.back() = 'G';
  EXPECT_CONTAINS(refused(huge), "more than 1048576 cells");
  // Line breaks separate rows too (Gymnasium's list of rows joined into lines), one at the end
  // closes the last row; an empty line is an empty row.
  EXPECT_EQ(custom("SFF\nFHF\nFFG\n", false)->layout(),
            (std::vector<std::string>{"SFF", "FHF", "FFG"}));
  EXPECT_EQ(custom("SFF\nFHF/FFG", false)->layout(),
            (std::vector<std::string>{"SFF", "FHF", "FFG"}));
  EXPECT_CONTAINS(refused("SFF\n\nFFG"), "row 2 is empty");
  EXPECT_CONTAINS(refused("SFF\nFFG\n\n"), "row 3 is empty");
  EXPECT_CONTAINS(refused("SFF\r\nFFG"), "row 1, column 4: character code 13");
  // The runner's parameter syntax: '/' is no separator of it.
  const auto spec = xsq::parse_environment_spec("frozenlake:desc=SFF/FHF/FFG,slippery=false");
  ASSERT_EQ(spec.values.size(), 2u);
  EXPECT_EQ(spec.values[0].first, "env.frozenlake.desc");
  EXPECT_EQ(spec.values[0].second, "SFF/FHF/FFG");
  Config cfg;
  for (const auto& [k, v] : spec.values) cfg.set_from_string(k, v);
  EXPECT_EQ(xsq::make_environment("frozenlake", cfg)->layout(),
            (std::vector<std::string>{"SFF", "FHF", "FFG"}));
}

TEST(FrozenLake, ScheduleAndSuccessRateErrors) {
  const auto refused = [](const std::string& schedule) {
    return refused_text("env.frozenlake.reward_schedule", schedule);
  };
  std::string m = refused("1/0");
  EXPECT_CONTAINS(m, "configuration key 'env.frozenlake.reward_schedule': '1/0' has 2 rewards");
  EXPECT_CONTAINS(m, "expected 3: goal/hole/frozen");
  EXPECT_CONTAINS(refused("1"), "has 1 reward,");
  EXPECT_CONTAINS(refused("1/0/0/0"), "more than 3 rewards");
  EXPECT_CONTAINS(refused("1/x/0"), "has 'x', which is not a number");
  EXPECT_CONTAINS(refused("1//0"), "has '', which is not a number");
  EXPECT_CONTAINS(refused("1/0/ 0"), "has ' 0', which is not a number");
  EXPECT_CONTAINS(refused("1/0/0 "), "has '0 ', which is not a number");
  EXPECT_CONTAINS(refused("1,0,0"), "has '1,0,0', which is not a number (goal/hole/frozen");
  EXPECT_CONTAINS(refused("inf/0/0"), "has 'inf', which is not a finite number");
  EXPECT_CONTAINS(refused("1/nan/0"), "has 'nan', which is not a finite number");
  EXPECT_CONTAINS(refused("1e999/0/0"), "which is not a finite number");
  for (double bad : {-0.01, 1.5}) {
    Config cfg;
    EXPECT_CONTAINS(
        error_of([&] { cfg.set("env.frozenlake.success_rate", bad); }, ErrorCode::OutOfRange),
        "configuration key 'env.frozenlake.success_rate' must be in [0, 1]");
  }
  EXPECT_CONTAINS(error_of([] { xsq::parse_environment_spec("frozenlake:success_rate=2"); },
                           ErrorCode::OutOfRange),
                  "env.frozenlake.success_rate");
  EXPECT_CONTAINS(error_of([] { xsq::parse_environment_spec("frozenlake:success_rate=half"); },
                           ErrorCode::WrongType),
                  "env.frozenlake.success_rate");
}

}  // namespace

// layout(): Gymnasium's map, S where reset() starts, H and G exactly the terminal states, G the
// only cell whose entry pays 1.
TEST(FrozenLake, LayoutAgreesWithTheDynamics) {
  EXPECT_EQ(make("4x4")->layout(), (std::vector<std::string>{"SFFF", "FHFH", "FFFH", "HFFG"}));
  for (const std::string map : {"4x4", "8x8"}) {
    const auto env = make(map, false);
    const std::vector<std::string> layout = env->layout();
    const int32_t side = map == "4x4" ? 4 : 8;
    ASSERT_EQ(static_cast<int32_t>(layout.size()), side);
    xsq::Rng rng(0);
    const int32_t start = env->reset(rng);
    for (int32_t r = 0; r < side; ++r) {
      ASSERT_EQ(static_cast<int32_t>(layout[static_cast<size_t>(r)].size()), side);
      for (int32_t c = 0; c < side; ++c) {
        const int32_t s = r * side + c;
        const char ch = layout[static_cast<size_t>(r)][static_cast<size_t>(c)];
        EXPECT_EQ(ch == 'S', s == start) << map << " " << s;
        EXPECT_EQ(ch == 'H' || ch == 'G', env->model()->is_terminal(s)) << map << " " << s;
        // Step into s from a non-terminal neighbour (acting from a hole stays in it).
        const std::pair<int32_t, int32_t> froms[] = {{r - 1 >= 0 ? s - side : -1, kDown},
                                                     {r + 1 < side ? s + side : -1, kUp},
                                                     {c - 1 >= 0 ? s - 1 : -1, kRight},
                                                     {c + 1 < side ? s + 1 : -1, kLeft}};
        int32_t entered = 0;
        for (const auto& [from, action] : froms) {
          if (from < 0 || env->model()->is_terminal(from)) continue;
          const xsq::StepResult into = env->step(from, action, rng);
          ASSERT_EQ(into.next_state, s);
          EXPECT_EQ(ch == 'G', into.reward == 1.0) << map << " " << s;
          ++entered;
        }
        EXPECT_GT(entered, 0) << map << " " << s;
      }
    }
  }
}
