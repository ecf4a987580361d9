// Environment "pendulum" (docs/environments-control.md): Gymnasium's Pendulum-v1 in double
// precision with its torque in [-2, 2] offered as K evenly spaced actions, (theta, thetadot) kept
// exactly and observed through bins.
#include <algorithm>
#include <cmath>
#include <memory>

#include "xsq/core/control.hpp"
#include "xsq/core/environment_registry.hpp"

namespace xsq {
namespace {

constexpr double kPi = kControlPi;
constexpr double kMaxSpeed = 8.0, kMaxTorque = 2.0, kDt = 0.05;
constexpr double kGravity = 10.0, kMass = 1.0, kLength = 1.0;

// Theta into [-pi, pi): ((x + pi) mod 2 pi) - pi, the remainder taking the divisor's sign.
double normalise_angle(double x) {
  const double turn = 2 * kPi;
  double r = std::fmod(x + kPi, turn);
  if (r != 0.0 && r < 0.0) r += turn;
  return r - kPi;
}

class Pendulum final : public ControlEnvironment {
 public:
  using ControlEnvironment::ControlEnvironment;
  std::unique_ptr<Environment> clone() const override { return std::make_unique<Pendulum>(*this); }

 protected:
  void draw_start(Rng& rng, ControlState& s) const override {
    s = ControlState{};
    s[0] = -kPi + 2 * kPi * rng.uniform();  // theta in [-pi, pi)
    s[1] = -1.0 + 2.0 * rng.uniform();      // thetadot in [-1, 1)
  }
  double advance(ControlState& s, int32_t action, bool& terminated) const override {
    const double th = s[0], thdot = s[1];
    const double u = std::min(
        std::max(task().action_values[static_cast<size_t>(action)], -kMaxTorque), kMaxTorque);
    const double theta = normalise_angle(th);
    const double cost = theta * theta + 0.1 * (thdot * thdot) + 0.001 * (u * u);
    double newthdot = thdot + (3 * kGravity / (2 * kLength) * std::sin(th) +
                               3.0 / (kMass * (kLength * kLength)) * u) *
                                  kDt;
    newthdot = std::min(std::max(newthdot, -kMaxSpeed), kMaxSpeed);
    s[0] = th + newthdot * kDt;  // theta itself is never wrapped
    s[1] = newthdot;
    terminated = false;
    return -cost;
  }
  void observe(const ControlState& s, double* obs) const override {
    obs[0] = normalise_angle(s[0]);
    obs[1] = s[1];
  }
};

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "pendulum",
    "Gymnasium's Pendulum-v1 (continuous state, observed through bins; K torques in [-2, 2]), "
    "200 steps",
    "env.pendulum.",
    [] {
      std::vector<KeySpec> keys = control_keys(
          "pendulum", "20",
          "bins over theta [-pi, pi) (normalised) and thetadot [-8, 8]: \"20\" or \"20x20\"",
          "fixed start \"theta,thetadot\" (empty: theta uniform in [-pi, pi], thetadot in [-1, "
          "1])",
          200);
      keys.push_back({"env.pendulum.actions", ValueType::Int, int64_t{5},
                      "torques offered, evenly spaced over [-2, 2], >= 2", Range::closed(2, 1000)});
      return keys;
    }(),
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      ControlTask t = control_task_from_config(
          cfg, "pendulum", 2, {{"theta", -kPi, kPi}, {"thetadot", -kMaxSpeed, kMaxSpeed}});
      const auto k = static_cast<int32_t>(cfg.checked_int("env.pendulum.actions"));
      // numpy's linspace(-2, 2, k): start + i * step, the last exactly the stop.
      const double step = (kMaxTorque - -kMaxTorque) / (k - 1);
      for (int32_t i = 0; i < k; ++i)
        t.action_values.push_back(i == k - 1 ? kMaxTorque : i * step + -kMaxTorque);
      // Hanging at rest at the bottom (theta = pi) costs pi^2 a step: a failed run does no better.
      t.failure = -kPi * kPi * t.max_steps;
      // Swinging up from a typical start and then holding the pendulum upright (see the docs).
      t.reference = -200.0;
      build_control_features(t);
      return std::make_unique<Pendulum>(std::make_shared<const ControlTask>(std::move(t)));
    }})

}  // namespace xsq
