// Environment "mountaincar" (docs/environments-control.md): Gymnasium's MountainCar-v0 in double
// precision, its (position, velocity) kept exactly and observed through bins.
#include <algorithm>
#include <cmath>
#include <memory>

#include "xsq/core/control.hpp"
#include "xsq/core/environment_registry.hpp"

namespace xsq {
namespace {

constexpr double kMinPosition = -1.2, kMaxPosition = 0.6, kMaxSpeed = 0.07;
constexpr double kGoalPosition = 0.5, kForce = 0.001, kGravity = 0.0025;

class MountainCar final : public ControlEnvironment {
 public:
  using ControlEnvironment::ControlEnvironment;
  std::unique_ptr<Environment> clone() const override {
    return std::make_unique<MountainCar>(*this);
  }

 protected:
  void draw_start(Rng& rng, ControlState& s) const override {
    s = ControlState{};
    s[0] = -0.6 + 0.2 * rng.uniform();  // uniform in [-0.6, -0.4), at rest
  }
  double advance(ControlState& s, int32_t action, bool& terminated) const override {
    // The push (action - 1) times the force, gravity along the slope of height sin(3 x).
    double velocity = s[1] + ((action - 1) * kForce + std::cos(3 * s[0]) * -kGravity);
    velocity = std::min(std::max(velocity, -kMaxSpeed), kMaxSpeed);
    double position = std::min(std::max(s[0] + velocity, kMinPosition), kMaxPosition);
    if (position == kMinPosition && velocity < 0) velocity = 0.0;  // the left wall stops the car
    s[0] = position;
    s[1] = velocity;
    terminated = position >= kGoalPosition && velocity >= 0.0;
    return -1.0;
  }
  void observe(const ControlState& s, double* obs) const override {
    obs[0] = s[0];
    obs[1] = s[1];
  }
};

}  // namespace

XSQ_REGISTER_ENVIRONMENT(EnvironmentType{
    "mountaincar",
    "Gymnasium's MountainCar-v0 (continuous state, observed through bins), -1 a step, 200 steps",
    "env.mountaincar.",
    control_keys("mountaincar", "20",
                 "bins over position [-1.2, 0.6] and velocity [-0.07, 0.07]: \"20\" or \"20x20\"",
                 "fixed start \"position,velocity\" (empty: position uniform in [-0.6, -0.4], "
                 "velocity 0)",
                 200),
    [](const Config& cfg) -> std::unique_ptr<Environment> {
      ControlTask t = control_task_from_config(
          cfg, "mountaincar", 2,
          {{"position", kMinPosition, kMaxPosition}, {"velocity", -kMaxSpeed, kMaxSpeed}});
      t.action_values = {-1.0, 0.0, 1.0};  // push left, none, right
      t.failure = -1.0 * t.max_steps;      // never reaches the goal
      t.reference = -110.0;                // Gymnasium's reward threshold
      build_control_features(t);
      return std::make_unique<MountainCar>(std::make_shared<const ControlTask>(std::move(t)));
    }})

}  // namespace xsq
