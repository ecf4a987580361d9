// Environment "acrobot" (docs/environments-control.md): Gymnasium's Acrobot-v1 (the book's
// dynamics, one RK4 step of 0.2 s) in double precision, (theta1, theta2, dtheta1, dtheta2) kept
// exactly and observed through bins (the two angles and the two velocities, not cos/sin).
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "xsq/core/control.hpp"
#include "xsq/core/environment_registry.hpp"

namespace xsq {
namespace {

constexpr double kPi = kControlPi;
constexpr double kDt = 0.2;
constexpr double kLength1 = 1.0, kMass1 = 1.0, kMass2 = 1.0;  // link 1's length, the masses
constexpr double kCom1 = 0.5, kCom2 = 0.5;                    // centres of mass along the links
constexpr double kInertia = 1.0;                              // moment of inertia of each link
constexpr double kGravity = 9.8;
constexpr double kMaxVel1 = 4 * kPi, kMaxVel2 = 9 * kPi;

using Vec = std::array<double, 4>;

// d/dt of (theta1, theta2, dtheta1, dtheta2) under `torque` on the second joint (Sutton and Barto's
// equations, "book", with the term in dtheta1^2 the NIPS paper left out).
Vec derivative(const Vec& y, double torque) {
  const double t1 = y[0], t2 = y[1], dt1 = y[2], dt2 = y[3];
  const double d1 =
      kMass1 * (kCom1 * kCom1) +
      kMass2 * (kLength1 * kLength1 + kCom2 * kCom2 + 2 * kLength1 * kCom2 * std::cos(t2)) +
      kInertia + kInertia;
  const double d2 = kMass2 * (kCom2 * kCom2 + kLength1 * kCom2 * std::cos(t2)) + kInertia;
  const double phi2 = kMass2 * kCom2 * kGravity * std::cos(t1 + t2 - kPi / 2.0);
  const double phi1 = -kMass2 * kLength1 * kCom2 * (dt2 * dt2) * std::sin(t2) -
                      2 * kMass2 * kLength1 * kCom2 * dt2 * dt1 * std::sin(t2) +
                      (kMass1 * kCom1 + kMass2 * kLength1) * kGravity * std::cos(t1 - kPi / 2) +
                      phi2;
  const double ddt2 =
      (torque + d2 / d1 * phi1 - kMass2 * kLength1 * kCom2 * (dt1 * dt1) * std::sin(t2) - phi2) /
      (kMass2 * (kCom2 * kCom2) + kInertia - (d2 * d2) / d1);
  const double ddt1 = -(d2 * ddt2 + phi1) / d1;
  return {dt1, dt2, ddt1, ddt2};
}

// Into [lo, hi] by whole turns (hi - lo), as Gymnasium's wrap: hi itself stays hi.
double wrap(double x, double lo, double hi) {
  const double turn = hi - lo;
  while (x > hi) x = x - turn;
  while (x < lo) x = x + turn;
  return x;
}

class Acrobot final : public ControlEnvironment {
 public:
  using ControlEnvironment::ControlEnvironment;
  std::unique_ptr<Environment> clone() const override { return std::make_unique<Acrobot>(*this); }

 protected:
  void draw_start(Rng& rng, ControlState& s) const override {
    for (size_t i = 0; i < 4; ++i) s[i] = -0.1 + 0.2 * rng.uniform();  // each in [-0.1, 0.1)
  }
  double advance(ControlState& s, int32_t action, bool& terminated) const override {
    const double torque = task().action_values[static_cast<size_t>(action)];
    // One classical Runge-Kutta step over [0, dt].
    const Vec y0 = {s[0], s[1], s[2], s[3]};
    const double half = kDt / 2.0;
    const auto along = [&](const Vec& k, double h) {
      Vec y;
      for (size_t i = 0; i < 4; ++i) y[i] = y0[i] + h * k[i];
      return y;
    };
    const Vec k1 = derivative(y0, torque);
    const Vec k2 = derivative(along(k1, half), torque);
    const Vec k3 = derivative(along(k2, half), torque);
    const Vec k4 = derivative(along(k3, kDt), torque);
    const double sixth = kDt / 6.0;
    for (size_t i = 0; i < 4; ++i) s[i] = y0[i] + sixth * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    s[0] = wrap(s[0], -kPi, kPi);
    s[1] = wrap(s[1], -kPi, kPi);
    s[2] = std::min(std::max(s[2], -kMaxVel1), kMaxVel1);
    s[3] = std::min(std::max(s[3], -kMaxVel2), kMaxVel2);
    // The tip above the bar: one link length above the pivot.
    terminated = -std::cos(s[0]) - std::cos(s[1] + s[0]) > 1.0;
    return terminated ? 0.0 : -1.0;
  }
  void observe(const ControlState& s, double* obs) const override {
    for (size_t i = 0; i < 4; ++i) obs[i] = s[i];
  }
};

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "acrobot",
    "Gymnasium's Acrobot-v1 (RK4, book dynamics; continuous state, observed through bins), -1 a "
    "step, 500 steps",
    "env.acrobot.",
    control_keys(
        "acrobot", "10",
        "bins over theta1, theta2 [-pi, pi], dtheta1 [-4 pi, 4 pi], dtheta2 [-9 pi, 9 pi]: "
        "\"10\" or \"10x10x10x10\"",
        "fixed start \"theta1,theta2,dtheta1,dtheta2\" (empty: each uniform in [-0.1, "
        "0.1])",
        500),
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      ControlTask t = control_task_from_config(cfg, "acrobot", 4,
                                               {{"theta1", -kPi, kPi},
                                                {"theta2", -kPi, kPi},
                                                {"dtheta1", -kMaxVel1, kMaxVel1},
                                                {"dtheta2", -kMaxVel2, kMaxVel2}});
      t.action_values = {-1.0, 0.0, 1.0};  // torque on the second joint
      t.failure = -1.0 * t.max_steps;      // never swings the tip up
      t.reference = -100.0;                // Gymnasium's reward threshold
      build_control_features(t);
      return std::make_unique<Acrobot>(std::make_shared<const ControlTask>(std::move(t)));
    }})

}  // namespace xsq
