// Environment "cartpole" (docs/environments-control.md): Gymnasium's CartPole-v1 (Euler
// integration) in double precision, (x, x_dot, theta, theta_dot) kept exactly, observed through
// bins.
#include <cmath>
#include <memory>

#include "xsq/core/control.hpp"
#include "xsq/core/environment_registry.hpp"

namespace xsq {
namespace {

constexpr double kGravity = 9.8, kMassCart = 1.0, kMassPole = 0.1;
constexpr double kTotalMass = kMassPole + kMassCart;
constexpr double kHalfLength = 0.5;  // half the pole's length
constexpr double kPoleMassLength = kMassPole * kHalfLength;
constexpr double kForceMag = 10.0, kTau = 0.02;
constexpr double kXThreshold = 2.4;
// 12 degrees in radians, computed as 12 * 2 * pi / 360.
constexpr double kThetaThreshold = 12 * 2 * kControlPi / 360;

class CartPole final : public ControlEnvironment {
 public:
  using ControlEnvironment::ControlEnvironment;
  std::unique_ptr<Environment> clone() const override { return std::make_unique<CartPole>(*this); }

 protected:
  void draw_start(Rng& rng, ControlState& s) const override {
    for (size_t i = 0; i < 4; ++i) s[i] = -0.05 + 0.1 * rng.uniform();  // each in [-0.05, 0.05)
  }
  double advance(ControlState& s, int32_t action, bool& terminated) const override {
    const double x = s[0], x_dot = s[1], theta = s[2], theta_dot = s[3];
    const double force = action == 1 ? kForceMag : -kForceMag;
    const double cos_theta = std::cos(theta), sin_theta = std::sin(theta);
    // The pole's angular and the cart's linear acceleration (Florian's corrected equations).
    const double temp =
        (force + kPoleMassLength * (theta_dot * theta_dot) * sin_theta) / kTotalMass;
    const double theta_acc =
        (kGravity * sin_theta - cos_theta * temp) /
        (kHalfLength * (4.0 / 3.0 - kMassPole * (cos_theta * cos_theta) / kTotalMass));
    const double x_acc = temp - kPoleMassLength * theta_acc * cos_theta / kTotalMass;
    // One explicit Euler step of tau: positions with the old velocities.
    s[0] = x + kTau * x_dot;
    s[1] = x_dot + kTau * x_acc;
    s[2] = theta + kTau * theta_dot;
    s[3] = theta_dot + kTau * theta_acc;
    terminated = s[0] < -kXThreshold || s[0] > kXThreshold || s[2] < -kThetaThreshold ||
                 s[2] > kThetaThreshold;
    return 1.0;  // also for the step that ends it
  }
  void observe(const ControlState& s, double* obs) const override {
    for (size_t i = 0; i < 4; ++i) obs[i] = s[i];
  }
};

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "cartpole",
    "Gymnasium's CartPole-v1 (Euler; continuous state, observed through bins), +1 a step, 500 "
    "steps",
    "env.cartpole.",
    control_keys("cartpole", "10",
                 "bins over x [-2.4, 2.4], x_dot [-3, 3], theta [-12, 12] degrees, theta_dot "
                 "[-3.5, 3.5]: \"10\" or \"10x10x10x10\"",
                 "fixed start \"x,x_dot,theta,theta_dot\" (empty: each uniform in [-0.05, 0.05])",
                 500),
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      ControlTask t = control_task_from_config(cfg, "cartpole", 4,
                                               {{"x", -kXThreshold, kXThreshold},
                                                {"x_dot", -3.0, 3.0},
                                                {"theta", -kThetaThreshold, kThetaThreshold},
                                                {"theta_dot", -3.5, 3.5}});
      t.action_values = {-kForceMag, kForceMag};  // push left, right
      // A failed run never balances the pole for a tenth of the step limit (50 of 500 steps):
      // pushing one way all along falls after 8 to 11 steps, random pushes after about 22.
      t.failure = t.max_steps / 10.0;
      t.reference = 475.0;                  // Gymnasium's reward threshold
      t.termination_is_catastrophe = true;  // the pole fell or the cart left the track
      build_control_features(t);
      return std::make_unique<CartPole>(std::make_shared<const ControlTask>(std::move(t)));
    }})

}  // namespace xsq
