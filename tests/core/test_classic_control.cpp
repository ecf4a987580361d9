// The classic-control environments (docs/environments-control.md): their dynamics against values
// computed by hand from Gymnasium's equations (each step's arithmetic written out with plain
// Python floats, `/usr/bin/python3 -c` with the math module, in the order Gymnasium evaluates it),
// termination and truncation, the start distributions, the bins and their key, the features, the
// fixed start, stateful episodes in training and evaluation, and checkpoints mid-episode.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/checkpoint.hpp"
#include "xsq/core/control.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::error_of;

namespace {

constexpr double kPi = 3.141592653589793;

std::unique_ptr<Environment> make(const std::string& name,
                                  const std::vector<std::pair<std::string, std::string>>& kv = {}) {
  Config c;
  for (const auto& [k, v] : kv) c.set_from_string("env." + name + "." + k, v);
  return make_environment(name, c);
}

// One step from the fixed start `start`: the continuous state after it.
struct After {
  std::vector<double> state;
  StepResult r;
};
After one_step(const std::string& name, const std::string& start, int32_t action,
               const std::vector<std::pair<std::string, std::string>>& kv = {}) {
  auto all = kv;
  all.emplace_back("start", start);
  auto env = make(name, all);
  Rng rng(1);
  const int32_t s = env->reset(rng);
  After a;
  a.r = env->step(s, action, rng);
  a.state = env->save_state();
  return a;
}

int32_t id_of(const Environment& env, const std::vector<double>& values) {
  const auto& c = dynamic_cast<const ControlEnvironment&>(env);
  ControlState s{};
  for (size_t i = 0; i < values.size(); ++i) s[i] = values[i];
  return c.state_id(s);
}

bool same_bits(const Matrix& a, const Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
}

}  // namespace

// velocity += (a - 1) * 0.001 + cos(3 p) * -0.0025, clipped to +-0.07; p += velocity, clipped to
// [-1.2, 0.6]; at the left wall a negative velocity becomes 0.
TEST(MountainCar, Dynamics) {
  // From (-0.5, 0) pushing right: v = 0 + (0.001 + cos(-1.5) * -0.0025) = 0.0008231569958307428,
  // p = -0.5 + v = -0.49917684300416926.
  After a = one_step("mountaincar", "-0.5,0", 2);
  EXPECT_EQ(a.state[0], -0.49917684300416926);
  EXPECT_EQ(a.state[1], 0.0008231569958307428);
  EXPECT_EQ(a.r.reward, -1.0);
  EXPECT_FALSE(a.r.terminated);
  // The left wall: from (-1.19, -0.05) pushing left, p = -1.19 - 0.0511... < -1.2 is clipped to
  // -1.2 and the negative velocity is zeroed.
  a = one_step("mountaincar", "-1.19,-0.05", 0);
  EXPECT_EQ(a.state[0], -1.2);
  EXPECT_EQ(a.state[1], 0.0);
  // The speed limit: from (-0.9, 0.0695) pushing right, v = 0.0695 + 0.001 + cos(-2.7) * -0.0025
  // = 0.0728 is clipped to 0.07, p = -0.9 + 0.07 = -0.8300000000000001.
  a = one_step("mountaincar", "-0.9,0.0695", 2);
  EXPECT_EQ(a.state[1], 0.07);
  EXPECT_EQ(a.state[0], -0.8300000000000001);
  // The goal: from (0.49, 0.02) pushing right, p = 0.5107484356665326 >= 0.5 with v >= 0 ends it
  // (reward -1 on that step too).
  a = one_step("mountaincar", "0.49,0.02", 2);
  EXPECT_EQ(a.state[0], 0.5107484356665326);
  EXPECT_EQ(a.state[1], 0.020748435666532672);
  EXPECT_TRUE(a.r.terminated);
  EXPECT_EQ(a.r.reward, -1.0);
}

// Gymnasium's Euler step: temp = (F + 0.05 thd^2 sin th) / 1.1, thacc = (9.8 sin th - cos th temp)
// / (0.5 (4/3 - 0.1 cos^2 th / 1.1)), xacc = temp - 0.05 thacc cos th / 1.1; then positions with
// the old velocities, velocities with the accelerations, tau = 0.02.
TEST(CartPole, OneEulerStep) {
  // From (0.01, -0.02, 0.03, 0.04), push right (F = 10): temp = 9.090911272400014, thacc =
  // -14.153435898000405, xacc = 9.733959787377762.
  After a = one_step("cartpole", "0.01,-0.02,0.03,0.04", 1);
  EXPECT_EQ(a.state[0], 0.009600000000000001);  // 0.01 + 0.02 * -0.02
  EXPECT_EQ(a.state[1], 0.17467919574755525);   // -0.02 + 0.02 * xacc
  EXPECT_EQ(a.state[2], 0.030799999999999998);  // 0.03 + 0.02 * 0.04
  EXPECT_EQ(a.state[3], -0.2430687179600081);   // 0.04 + 0.02 * thacc
  EXPECT_EQ(a.r.reward, 1.0);
  EXPECT_FALSE(a.r.terminated);
  // Push left (F = -10): xacc = -9.776950855139468, thacc = 15.099761188801958.
  a = one_step("cartpole", "0.01,-0.02,0.03,0.04", 0);
  EXPECT_EQ(a.state[1], -0.21553901710278936);
  EXPECT_EQ(a.state[3], 0.34199522377603914);
}

TEST(CartPole, TerminatesBeyondTheThresholdsWithReward1) {
  // x = 2.39 + 0.02 * 1 = 2.41 > 2.4.
  After a = one_step("cartpole", "2.39,1,0,0", 1);
  EXPECT_TRUE(a.r.terminated);
  EXPECT_EQ(a.r.reward, 1.0);
  // theta = 0.2 + 0.02 * 0.5 = 0.21 > 12 degrees = 24 pi / 360 = 0.20943951023931953.
  a = one_step("cartpole", "0,0,0.2,0.5", 0);
  EXPECT_TRUE(a.r.terminated);
  a = one_step("cartpole", "0,0,-0.2,-0.5", 1);
  EXPECT_TRUE(a.r.terminated);
  // theta = 0.2 + 0.02 * 0.4 = 0.208 stays inside.
  a = one_step("cartpole", "0,0,0.2,0.4", 1);
  EXPECT_FALSE(a.r.terminated);
}

// One RK4 step of 0.2 s of the book's equations (d1, d2, phi1, phi2, ddtheta2 with the dtheta1^2
// term, ddtheta1 = -(d2 ddtheta2 + phi1) / d1), k2 and k3 at half steps of 0.1, the sum
// y0 + 0.2 / 6 (k1 + 2 k2 + 2 k3 + k4); then the angles wrapped into [-pi, pi] and the velocities
// clipped to 4 pi and 9 pi.
TEST(Acrobot, OneRk4Step) {
  // From (0.05, -0.03, 0.02, 0.01), torque +1; k1 = (0.02, 0.01, -1.0220322138930504,
  // 2.152271173290957).
  After a = one_step("acrobot", "0.05,-0.03,0.02,0.01", 2);
  EXPECT_EQ(a.state[0], 0.03396426807716706);
  EXPECT_EQ(a.state[1], 0.014028356136744108);
  EXPECT_EQ(a.state[2], -0.175464650251537);
  EXPECT_EQ(a.state[3], 0.4197156022652691);
  EXPECT_EQ(a.r.reward, -1.0);
  EXPECT_FALSE(a.r.terminated);
}

TEST(Acrobot, WrapsAnglesClipsVelocitiesAndTerminates) {
  // From (3.1, 0, 1, 0), no torque: theta1 = 3.302999400680751 > pi wraps to 3.3029... - 2 pi =
  // -2.980185906498835; the tip is up (-cos t1 - cos(t1 + t2) = 1.97 > 1): reward 0, terminated.
  After a = one_step("acrobot", "3.1,0,1,0", 1);
  EXPECT_EQ(a.state[0], -2.980185906498835);
  EXPECT_EQ(a.state[1], -0.002256028522360973);
  EXPECT_EQ(a.state[2], 1.0728764374281428);
  EXPECT_TRUE(a.r.terminated);
  EXPECT_EQ(a.r.reward, 0.0);
  // From (0, 0, 0, 28), torque +1: theta2 = 5.022677211890885 wraps to -1.2605080952887011 and
  // dtheta2 = 32.927918538205766 is clipped to 9 pi = 28.274333882308138.
  a = one_step("acrobot", "0,0,0,28", 2);
  EXPECT_EQ(a.state[0], 0.8773742003108939);
  EXPECT_EQ(a.state[1], -1.2605080952887011);
  EXPECT_EQ(a.state[2], 0.9044860307868854);
  EXPECT_EQ(a.state[3], 9 * kPi);
  EXPECT_FALSE(a.r.terminated);
  // From (0, 1, 12.5, 5), torque +1: dtheta1 = 14.137963150315759 is clipped to 4 pi.
  a = one_step("acrobot", "0,1,12.5,5", 2);
  EXPECT_EQ(a.state[2], 4 * kPi);
  EXPECT_EQ(a.state[3], -7.735642102094957);
}

// thdot' = thdot + (15 sin th + 3 u) * 0.05, clipped to +-8; th' = th + thdot' * 0.05; reward
// -(norm(th)^2 + 0.1 thdot^2 + 0.001 u^2) with norm(th) = ((th + pi) mod 2 pi) - pi.
TEST(Pendulum, DynamicsClippingAndNormalisedAngle) {
  // From (0.5, 7.9), u = +2 (action 4 of 5): 7.9 + (15 sin 0.5 + 6) * 0.05 = 8.56 is clipped to
  // 8, th = 0.5 + 8 * 0.05 = 0.9; cost 0.25 + 0.1 * 62.41 + 0.004 = 6.495.
  After a = one_step("pendulum", "0.5,7.9", 4);
  EXPECT_EQ(a.state[1], 8.0);
  EXPECT_EQ(a.state[0], 0.9);
  EXPECT_EQ(a.r.reward, -6.495);
  EXPECT_FALSE(a.r.terminated);
  // From (4, -1), u = -1 (action 1 of 5): norm(4) = 4 - 2 pi = -2.2831853071795862, cost
  // 5.21293...+0.1+0.001 = 5.313935146920741; thdot' = -1.7176018714809462, th' =
  // 3.914119906425953 (theta itself is not wrapped).
  a = one_step("pendulum", "4,-1", 1);
  EXPECT_EQ(a.r.reward, -5.313935146920741);
  EXPECT_EQ(a.state[1], -1.7176018714809462);
  EXPECT_EQ(a.state[0], 3.914119906425953);
  // From (-3.5, 0.5), u = 0.5 (action 5 of 9): norm(-3.5) = 2.7831853071795862; reward
  // -7.771370454100328, thdot' = 0.8380874207672149.
  a = one_step("pendulum", "-3.5,0.5", 5, {{"actions", "9"}});
  EXPECT_EQ(a.r.reward, -7.771370454100328);
  EXPECT_EQ(a.state[1], 0.8380874207672149);
  // The observed angle is the normalised one: theta = 3.9141... is in the bin of -2.369.
  auto env = make("pendulum", {{"bins", "20"}});
  EXPECT_EQ(id_of(*env, {3.914119906425953, 0.0}), id_of(*env, {3.914119906425953 - 2 * kPi, 0.0}));
  EXPECT_EQ(id_of(*env, {3.914119906425953, 0.0}) / 20, 2);  // (-2.369 + pi) / (2 pi) * 20 = 2.46
}

TEST(ClassicControl, TruncationAndNoTermination) {
  for (const auto& [name, limit] : std::vector<std::pair<std::string, int32_t>>{
           {"mountaincar", 200}, {"cartpole", 500}, {"acrobot", 500}, {"pendulum", 200}}) {
    auto env = make(name);
    EXPECT_EQ(env->max_steps(), limit) << name;
    EXPECT_EQ(env->model(), nullptr) << name;
    EXPECT_TRUE(env->stateful()) << name;
    EXPECT_FALSE(env->deterministic()) << name;
  }
  // The pendulum never terminates: 200 steps of no torque from hanging down, truncated by Episode;
  // each step at (pi, 0) costs pi^2 (norm(pi) = -pi).
  auto env = make("pendulum", {{"start", "3.141592653589793,0"}});
  Episode ep(*env);
  Rng rng(3);
  ep.reset(rng);
  Episode::Outcome o{};
  int32_t steps = 0;
  double first = 0.0;
  while (ep.active()) {
    o = ep.step(2, rng);
    if (steps++ == 0) first = o.reward;
    EXPECT_FALSE(o.terminated);
  }
  EXPECT_EQ(steps, 200);
  EXPECT_TRUE(o.truncated);
  EXPECT_EQ(first, -kPi * kPi);
  // max_steps is a key.
  EXPECT_EQ(make("mountaincar", {{"max_steps", "50"}})->max_steps(), 50);
  EXPECT_EQ(*make("mountaincar", {{"max_steps", "50"}})->failure_return(), -50.0);
}

TEST(ClassicControl, FailureAndReferenceReturns) {
  EXPECT_EQ(*make("mountaincar")->failure_return(), -200.0);
  EXPECT_EQ(*make("mountaincar")->reference_return(), -110.0);
  EXPECT_EQ(*make("acrobot")->failure_return(), -500.0);
  EXPECT_EQ(*make("acrobot")->reference_return(), -100.0);
  EXPECT_EQ(*make("cartpole")->failure_return(), 50.0);  // a tenth of the 500 steps
  EXPECT_EQ(*make("cartpole")->reference_return(), 475.0);
  EXPECT_EQ(*make("pendulum")->failure_return(), -kPi * kPi * 200);  // hanging still
  EXPECT_EQ(*make("pendulum")->reference_return(), -200.0);
  // The stateless environments have no reference return.
  EXPECT_FALSE(make_environment("grid", Config())->reference_return().has_value());
}

// 10,000 resets of each: the ranges and the means of the uniform starts.
TEST(ClassicControl, ResetDistributions) {
  struct Want {
    std::string name;
    std::vector<double> lo, hi;
  };
  const std::vector<Want> wants = {
      {"mountaincar", {-0.6, 0.0}, {-0.4, 0.0}},
      {"cartpole", {-0.05, -0.05, -0.05, -0.05}, {0.05, 0.05, 0.05, 0.05}},
      {"acrobot", {-0.1, -0.1, -0.1, -0.1}, {0.1, 0.1, 0.1, 0.1}},
      {"pendulum", {-kPi, -1.0}, {kPi, 1.0}},
  };
  constexpr int kResets = 10000;
  for (const Want& w : wants) {
    auto env = make(w.name);
    Rng rng(42);
    const size_t n = w.lo.size();
    std::vector<double> sum(n, 0.0), lo(n, 1e9), hi(n, -1e9);
    for (int i = 0; i < kResets; ++i) {
      const int32_t id = env->reset(rng);
      const std::vector<double> s = env->save_state();
      ASSERT_EQ(s.size(), n);
      EXPECT_EQ(id, id_of(*env, s));
      for (size_t k = 0; k < n; ++k) {
        sum[k] += s[k];
        lo[k] = std::min(lo[k], s[k]);
        hi[k] = std::max(hi[k], s[k]);
      }
    }
    for (size_t k = 0; k < n; ++k) {
      const double width = w.hi[k] - w.lo[k];
      const double mean = sum[k] / kResets;
      // The mean of a uniform: its sd over 10,000 draws is width / sqrt(12 * 10,000) = 0.0029
      // width; 5 sd.
      EXPECT_NEAR(mean, (w.lo[k] + w.hi[k]) / 2, 0.015 * width + 1e-12) << w.name << " " << k;
      EXPECT_GE(lo[k], w.lo[k]) << w.name << " " << k;
      EXPECT_LE(hi[k], w.hi[k]) << w.name << " " << k;
      if (width > 0) {  // the draws fill the range
        EXPECT_LT(lo[k], w.lo[k] + 0.01 * width) << w.name << " " << k;
        EXPECT_GT(hi[k], w.hi[k] - 0.01 * width) << w.name << " " << k;
      }
    }
  }
}

TEST(ClassicControl, BinBoundaries) {
  // 4 bins over [-1, 1]: [-1, -0.5), [-0.5, 0), [0, 0.5), [0.5, 1].
  EXPECT_EQ(control_bin(-1.0, -1.0, 1.0, 4), 0);
  EXPECT_EQ(control_bin(-0.5, -1.0, 1.0, 4), 1);  // a lower edge belongs to its bin
  EXPECT_EQ(control_bin(std::nextafter(-0.5, -1.0), -1.0, 1.0, 4), 0);
  EXPECT_EQ(control_bin(0.0, -1.0, 1.0, 4), 2);
  EXPECT_EQ(control_bin(0.75, -1.0, 1.0, 4), 3);
  EXPECT_EQ(control_bin(1.0, -1.0, 1.0, 4), 3);  // v == high: the last bin
  EXPECT_EQ(control_bin(5.0, -1.0, 1.0, 4), 3);  // outside: the edge bins
  EXPECT_EQ(control_bin(-5.0, -1.0, 1.0, 4), 0);
  EXPECT_EQ(control_bin(std::nan(""), -1.0, 1.0, 4), 0);
  EXPECT_EQ(control_bin(0.3, -1.0, 1.0, 1), 0);
  // The computation order: (v - low) / (high - low) * n. For mountaincar's velocity with 20 bins,
  // v = 0.0 is (0.07) / 0.14 * 20 = 10 exactly.
  EXPECT_EQ(control_bin(0.0, -0.07, 0.07, 20), 10);
  // The state id: the first dimension most significant. Mountaincar 20 x 10: position -1.2 is bin
  // 0, 0.6 bin 19; velocity 0.07 bin 9, -0.07 bin 0.
  auto env = make("mountaincar", {{"bins", "20x10"}});
  EXPECT_EQ(env->num_states(), 200);
  EXPECT_EQ(id_of(*env, {-1.2, -0.07}), 0);
  EXPECT_EQ(id_of(*env, {-1.2, 0.07}), 9);
  EXPECT_EQ(id_of(*env, {0.6, -0.07}), 190);
  EXPECT_EQ(id_of(*env, {0.6, 0.07}), 199);
  // (-0.5 + 1.2) / 1.8 * 20 = 7.78 -> 7; (0 + 0.07) / 0.14 * 10 = 5 -> 5.
  EXPECT_EQ(id_of(*env, {-0.5, 0.0}), 75);
  // Cartpole: out-of-range velocities land in the edge bins; 10^4 states.
  auto cp = make("cartpole");
  EXPECT_EQ(cp->num_states(), 10000);
  EXPECT_EQ(id_of(*cp, {0.0, 100.0, 0.0, -100.0}), 5 * 1000 + 9 * 100 + 5 * 10 + 0);
}

TEST(ClassicControl, BinsKey) {
  EXPECT_EQ(make("acrobot", {{"bins", "3x4x5x6"}})->num_states(), 360);
  EXPECT_EQ(make("acrobot", {{"bins", "7"}})->num_states(), 2401);
  EXPECT_EQ(make("pendulum")->num_states(), 400);     // default 20
  EXPECT_EQ(make("mountaincar")->num_states(), 400);  // default 20
  EXPECT_EQ(make("acrobot")->num_states(), 10000);    // default 10
  EXPECT_EQ(make("mountaincar", {{"bins", "1"}})->num_states(), 1);
  const auto refused = [](const std::string& name, const std::string& bins, const char* why) {
    const std::string m = error_of(
        [&] {
          make(name, {{"bins", bins}});
        },
        ErrorCode::InvalidArgument);
    EXPECT_CONTAINS(m, "env." + name + ".bins");
    EXPECT_CONTAINS(m, why);
  };
  refused("mountaincar", "10x10x10", "gives 3 bin counts; expected 1 (every dimension) or 2");
  refused("cartpole", "10x10", "expected 1 (every dimension) or 4");
  refused("mountaincar", "0", "each must be >= 1");
  refused("mountaincar", "10x0", "each must be >= 1");
  refused("mountaincar", "", "not a bin count");
  refused("mountaincar", "ten", "not a bin count");
  refused("mountaincar", "10x", "not a bin count");
  refused("mountaincar", "-3", "not a bin count");
  refused("mountaincar", "2.5", "not a bin count");
  refused("acrobot", "100", "more than 2^26");  // 10^8 states
  refused("mountaincar", "8193x8193", "more than 2^26");
  // 2^26 itself is allowed (parsed only: its features would take 1 GiB).
  EXPECT_EQ(parse_control_bins("8192x8192", 2, "k"), (std::vector<int32_t>{8192, 8192}));
}

TEST(ClassicControl, Features) {
  auto env = make("acrobot", {{"bins", "2x3x4x5"}});
  const Matrix& xs = env->state_features();
  ASSERT_EQ(xs.rows(), 120);
  ASSERT_EQ(xs.cols(), 4);
  EXPECT_GT(xs.minCoeff(), 0.0);
  EXPECT_LT(xs.maxCoeff(), 1.0);
  // State 0: every bin 0, centres 0.5/n; the last state: (n - 0.5)/n; state 1: the last
  // dimension's bin 1 (it varies fastest).
  EXPECT_EQ(xs(0, 0), 0.25);
  EXPECT_EQ(xs(0, 3), 0.1);
  EXPECT_EQ(xs(119, 0), 0.75);
  EXPECT_EQ(xs(119, 1), 2.5 / 3);
  EXPECT_EQ(xs(119, 3), 0.9);
  EXPECT_EQ(xs(1, 3), 0.3);
  EXPECT_EQ(xs(1, 2), 0.125);
  // State 2 * 60 - 1 - 59 = 60: theta1 bin 1, the rest 0.
  EXPECT_EQ(xs(60, 0), 0.75);
  EXPECT_EQ(xs(60, 1), 0.5 / 3);
  const auto actions = [](const std::string& name,
                          const std::vector<std::pair<std::string, std::string>>& kv) {
    const Matrix m = make(name, kv)->action_features();
    std::vector<double> v;
    for (Eigen::Index i = 0; i < m.rows(); ++i) v.push_back(m(i, 0));
    EXPECT_EQ(m.cols(), 1);
    return v;
  };
  EXPECT_EQ(actions("mountaincar", {}), (std::vector<double>{-1.0, 0.0, 1.0}));
  EXPECT_EQ(actions("cartpole", {}), (std::vector<double>{-1.0, 1.0}));
  EXPECT_EQ(actions("acrobot", {}), (std::vector<double>{-1.0, 0.0, 1.0}));
  EXPECT_EQ(actions("pendulum", {}), (std::vector<double>{-1.0, -0.5, 0.0, 0.5, 1.0}));
  EXPECT_EQ(actions("pendulum", {{"actions", "2"}}), (std::vector<double>{-1.0, 1.0}));
  // linspace(-2, 2, 4) = -2, -2/3, 2/3, 2: over 2.
  const std::vector<double> four = actions("pendulum", {{"actions", "4"}});
  ASSERT_EQ(four.size(), 4u);
  EXPECT_DOUBLE_EQ(four[1], -1.0 / 3);
  EXPECT_DOUBLE_EQ(four[2], 1.0 / 3);
  EXPECT_EQ(four[3], 1.0);
  const std::string m = error_of(
      [&] {
        make("pendulum", {{"actions", "1"}});
      },
      ErrorCode::OutOfRange);
  EXPECT_CONTAINS(m, "env.pendulum.actions");
}

TEST(ClassicControl, FixedStartKey) {
  auto env = make("cartpole", {{"start", "0.01, -0.02,0.03 ,4e-2"}});
  Rng rng(7);
  const auto before = rng.state();
  const int32_t s = env->reset(rng);
  EXPECT_EQ(rng.state(), before) << "a fixed start draws nothing";
  EXPECT_EQ(env->save_state(), (std::vector<double>{0.01, -0.02, 0.03, 0.04}));
  EXPECT_EQ(s, id_of(*env, {0.01, -0.02, 0.03, 0.04}));
  const auto refused = [](const std::string& name, const std::string& start, const char* why) {
    const std::string m = error_of(
        [&] {
          make(name, {{"start", start}});
        },
        ErrorCode::InvalidArgument);
    EXPECT_CONTAINS(m, "env." + name + ".start");
    EXPECT_CONTAINS(m, why);
  };
  refused("mountaincar", "-0.5", "gives 1 values; the start state has 2");
  refused("acrobot", "0,0,0", "the start state has 4");
  refused("mountaincar", "-0.5,abc", "'abc', which is not a number");
  refused("mountaincar", "-0.5,", "which is not a number");
  refused("mountaincar", "nan,0", "not a finite number");
  refused("mountaincar", "-0.5,inf", "not a finite number");
  refused("mountaincar", "1e999,0", "not a finite number");
  refused("mountaincar", "0.5x,0", "not a number");
}

TEST(ClassicControl, StatefulEpisodeChecksAndClones) {
  auto env = make("mountaincar", {{"start", "-0.5,0"}});
  Rng rng(1);
  std::string m = error_of([&] { env->step(0, 1, rng); }, ErrorCode::State);
  EXPECT_CONTAINS(m, "before the first reset");
  const int32_t s = env->reset(rng);
  m = error_of([&] { env->step(s + 1, 1, rng); }, ErrorCode::State);
  EXPECT_CONTAINS(m, "step from state " + std::to_string(s + 1));
  error_of([&] { env->step(s, 3, rng); }, ErrorCode::OutOfRange);
  // A clone goes on from the same state, independently.
  env->step(s, 2, rng);
  const std::vector<double> here = env->save_state();
  auto copy = env->clone();
  EXPECT_EQ(copy->save_state(), here);
  copy->reset(rng);
  copy->step(copy->reset(rng), 0, rng);
  EXPECT_EQ(env->save_state(), here);
  // load_state: the count, finite values, the id.
  const int32_t id = id_of(*env, here);
  copy->load_state(id, here);
  EXPECT_EQ(copy->save_state(), here);
  m = error_of([&] { copy->load_state(id, {0.0}); }, ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(m, "mountaincar state: 1 values, expected 2");
  m = error_of([&] { copy->load_state(id, {std::nan(""), 0.0}); }, ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(m, "value 0 is not finite");
  m = error_of([&] { copy->load_state(id + 1, here); }, ErrorCode::InvalidArgument);
  EXPECT_CONTAINS(m, "not the episode's state " + std::to_string(id + 1));
  // The stateless environments are shared, not cloned.
  auto grid = make_environment("grid", Config());
  EXPECT_FALSE(grid->stateful());
  error_of([&] { grid->clone(); }, ErrorCode::State);
}

// train() steps its training episode on its own clone and every evaluation on another: training
// with evaluations every 10 steps learns exactly what training without evaluations learns (the
// evaluations draw from their own streams), and the caller's object is never stepped. Sharing one
// stateful object would reset the training episode at each evaluation (or refuse its next step).
TEST(ClassicControl, EvaluationsDoNotDisturbTheTrainingEpisode) {
  for (const char* name : {"mountaincar", "cartpole", "acrobot", "pendulum"}) {
    auto env = make(name, {{"bins", "6"}});
    Rng mine(9);
    const int32_t s = env->reset(mine);
    const std::vector<double> before = env->save_state();
    TrainOptions o;
    o.steps = 3000;
    o.seed = 4;
    o.eval_episodes = 2;
    o.eval_every = 10;
    auto with = make_agent("q", *env, Config());
    const auto curve = train(*with, *env, o);
    EXPECT_EQ(curve.size(), 301u);
    o.eval_every = 0;
    auto without = make_agent("q", *env, Config());
    train(*without, *env, o);
    EXPECT_TRUE(same_bits(with->q(), without->q())) << name;
    EXPECT_NE(with->q().cwiseAbs().sum(), 0.0) << name;
    // evaluate_greedy leaves the caller's episode too.
    Rng eval(5);
    evaluate_greedy(*with, *env, 3, eval);
    EXPECT_EQ(env->save_state(), before) << name;
    env->step(s, 0, mine);  // still its own episode
  }
}

// A checkpoint mid-episode saves the continuous state (format version 2): train(1500) + save +
// load + train_resume(1500) = train(3000), bit for bit, with the same streams.
TEST(ClassicControl, CheckpointMidEpisodeResumesExactly) {
  auto env = make("cartpole", {{"bins", "6"}});
  const std::string desc = describe_environment(*env);
  const SimilarityFactory none;
  TrainOptions o;
  o.seed = 8;
  o.eval_every = 500;
  o.eval_episodes = 2;
  o.steps = 3000;
  auto whole = make_agent("q", *env, Config());
  const auto whole_curve = train(*whole, *env, o);

  o.steps = 1500;
  auto first = make_agent("q", *env, Config());
  TrainSession session;
  auto curve = train(*first, *env, o, {}, {}, &session);
  ASSERT_EQ(session.env_state.size(), 4u);
  ASSERT_GT(session.episode_steps, 0) << "the checkpoint should fall mid-episode";
  CheckpointExtras extras;
  extras.session = session;
  const std::string bytes = encode_checkpoint(*first, desc, extras);
  EXPECT_EQ(bytes[8], 2) << "format version 2";
  LoadedCheckpoint loaded = decode_checkpoint(bytes, "ckpt", *env, none);
  ASSERT_TRUE(loaded.extras.session.has_value());
  EXPECT_EQ(loaded.extras.session->env_state, session.env_state);
  const auto rest = train_resume(*loaded.agent, *env, *loaded.extras.session, 1500);
  curve.insert(curve.end(), rest.begin(), rest.end());
  EXPECT_TRUE(same_bits(loaded.agent->q(), whole->q()));
  ASSERT_EQ(curve.size(), whole_curve.size());
  for (size_t i = 0; i < curve.size(); ++i)
    EXPECT_EQ(curve[i].mean_return, whole_curve[i].mean_return) << i;

  // Without the continuous state (another environment's episode state) it is refused, naming it.
  TrainSession wrong = session;
  wrong.env_state[0] = 2.0;  // x in another bin
  extras.session = wrong;
  std::string m =
      error_of([&] { decode_checkpoint(encode_checkpoint(*first, desc, extras), "c", *env, none); },
               ErrorCode::Parse);
  EXPECT_CONTAINS(m, "field 'training environment state'");
  EXPECT_CONTAINS(m, "not the episode's state");
  // A stateless environment's checkpoint stays version 1.
  auto grid = make_environment("grid", Config());
  auto q = make_agent("q", *grid, Config());
  TrainSession gs;
  o.steps = 10;
  train(*q, *grid, o, {}, {}, &gs);
  EXPECT_TRUE(gs.env_state.empty());
  CheckpointExtras ge;
  ge.session = gs;
  EXPECT_EQ(encode_checkpoint(*q, describe_environment(*grid), ge)[8], 1);
}

// Many steps: the arithmetic stays Gymnasium's over a trajectory (the same equations iterated in
// plain Python floats from the same start with the same actions give these final states).
TEST(ClassicControl, TrajectoriesMatchStepForStep) {
  struct Case {
    std::string name, start;
    int32_t steps, period;
    std::vector<double> want;
  };
  const std::vector<Case> cases = {
      // action t % 3, 30 steps
      {"mountaincar", "-0.5,0", 30, 3, {-0.5476942381310536, 0.00018286698026425546}},
      // action t % 2, 12 steps (the pole still up: theta 0.092)
      {"cartpole",
       "0.01,-0.02,0.03,0.04",
       12,
       2,
       {-0.019014482755174523, -0.0291208244435808, 0.09246282543310572, 0.24216419563095742}},
      // torque index t % 3, 30 steps
      {"acrobot",
       "0.05,-0.03,0.02,0.01",
       30,
       3,
       {-0.0476827307092359, 0.11634654104810574, -0.028733709745259524, 0.22348636160209434}},
      // torque index t % 5 of 5 (-2, -1, 0, 1, 2), 30 steps
      {"pendulum", "2,0.5", 30, 5, {2.3385457049600804, -2.905064299904937}},
  };
  for (const Case& c : cases) {
    auto env = make(c.name, {{"start", c.start}});
    Rng rng(1);
    int32_t s = env->reset(rng);
    for (int32_t t = 0; t < c.steps; ++t) {
      const StepResult r = env->step(s, t % c.period, rng);
      ASSERT_FALSE(r.terminated) << c.name << " step " << t;
      s = r.next_state;
    }
    EXPECT_EQ(env->save_state(), c.want) << c.name;
    EXPECT_EQ(s, id_of(*env, c.want)) << c.name;
  }
}

// A cancellation between two steps keeps the episode's continuous state in the session: resuming
// after it gives the Q-table of one uninterrupted run.
TEST(ClassicControl, CancelledRunResumesExactly) {
  auto env = make("acrobot", {{"bins", "5"}});
  TrainOptions o;
  o.seed = 3;
  o.eval_every = 250;
  o.eval_episodes = 1;
  o.steps = 2000;
  auto whole = make_agent("q", *env, Config());
  train(*whole, *env, o);
  auto cut = make_agent("q", *env, Config());
  TrainSession s;
  Progress stop_at;
  stop_at.every = 777;
  stop_at.fn = [](int64_t done) { return done < 777; };
  error_of([&] { train(*cut, *env, o, {}, stop_at, &s); }, ErrorCode::Cancelled);
  EXPECT_EQ(s.done, 777);
  EXPECT_FALSE(s.broken);
  ASSERT_EQ(s.env_state.size(), 4u);
  train_resume(*cut, *env, s, 2000 - 777);
  EXPECT_TRUE(same_bits(cut->q(), whole->q()));
}
