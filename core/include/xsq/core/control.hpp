// What the classic-control environments share (docs/environments-control.md): a continuous state
// kept for the current episode (a stateful Environment), observed through equal-width bins per
// dimension, the state id the mixed-radix number of the bin indices (the first dimension most
// significant), and the keys env.<name>.bins, env.<name>.start and env.<name>.max_steps.
// Each task (mountaincar.cpp, cartpole.cpp, acrobot.cpp, pendulum.cpp) gives its dynamics.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/rng.hpp"

namespace xsq {

// The largest number of discretised states (2^26): the product of the bins.
inline constexpr int64_t kMaxControlStates = int64_t{1} << 26;
// The largest continuous state (acrobot's four values).
inline constexpr size_t kMaxControlDims = 4;
// The double nearest pi (Python's math.pi, numpy's np.pi).
inline constexpr double kControlPi = 3.141592653589793;

// The bin of `v` among `n` equal intervals over [low, high]: floor((v - low) / (high - low) * n),
// computed in that order, clamped to [0, n - 1] (v == high is bin n - 1; values outside go to the
// edge bins; NaN to bin 0).
int32_t control_bin(double v, double low, double high, int32_t n);

// The value of a bins key: one count for every dimension ("20") or one per dimension separated by
// 'x' ("20x20x10x10"), each >= 1, their product at most kMaxControlStates. Error(InvalidArgument)
// naming `key` otherwise.
std::vector<int32_t> parse_control_bins(const std::string& text, size_t dims,
                                        const std::string& key);

// The value of a start key: empty (none: the task's random start) or `count` finite numbers
// separated by commas. Error(InvalidArgument) naming `key` otherwise.
std::optional<std::vector<double>> parse_control_start(const std::string& text, size_t count,
                                                       const std::string& key);

// One observed dimension: its name and the range its bins cover.
struct ControlDimension {
  const char* name;
  double low, high;
};

// The fixed description of a task, shared (not copied) by the clones of an environment.
struct ControlTask {
  std::string name;                    // "mountaincar"
  size_t state_size = 0;               // continuous values kept (<= kMaxControlDims)
  std::vector<ControlDimension> dims;  // the observed dimensions, in state-id order
  std::vector<int32_t> bins;           // per observed dimension
  std::vector<double> action_values;   // the physical value of each action (force, torque)
  int32_t max_steps = 0;
  std::optional<std::vector<double>> start;  // a fixed start state, else the random one
  std::optional<double> failure;             // Environment::failure_return
  // Every termination is a failure (CartPole's pole falls or the cart leaves the track): a
  // catastrophe (StepResult::catastrophe). False when a termination is the goal (or none).
  bool termination_is_catastrophe = false;
  std::optional<double> reference;  // Environment::reference_return
  Matrix state_features, action_features;
};

// Fills `task`'s features: per state the bin centres (k + 0.5) / n of its dimensions, per action
// its value over the largest magnitude.
void build_control_features(ControlTask& task);

using ControlState = std::array<double, kMaxControlDims>;

class ControlEnvironment : public Environment {
 public:
  explicit ControlEnvironment(std::shared_ptr<const ControlTask> task) : task_(std::move(task)) {}
  int32_t num_states() const override { return static_cast<int32_t>(task_->state_features.rows()); }
  int32_t num_actions() const override {
    return static_cast<int32_t>(task_->action_features.rows());
  }
  const Matrix& state_features() const override { return task_->state_features; }
  const Matrix& action_features() const override { return task_->action_features; }
  int32_t max_steps() const override { return task_->max_steps; }
  std::optional<double> failure_return() const override { return task_->failure; }
  std::optional<double> reference_return() const override { return task_->reference; }
  // The bins: the state id is their mixed-radix number.
  std::optional<Lattice> lattice() const override { return Lattice{task_->bins, {}}; }
  bool stateful() const override { return true; }
  // The start key's state, or one drawn from `rng`.
  int32_t reset(Rng& rng) override;
  // Error(State) before the first reset or when `state` is not the episode's current id.
  StepResult step(int32_t state, int32_t action, Rng& rng) override;
  std::vector<double> save_state() const override;
  void load_state(int32_t state, const std::vector<double>& values) override;

  // The state id of a continuous state (its observation's bins).
  int32_t state_id(const ControlState& s) const;
  // The continuous state (the first state_size values); valid after a reset.
  const ControlState& continuous_state() const { return s_; }
  const ControlTask& task() const { return *task_; }

 protected:
  // Draws a start state into `s`.
  virtual void draw_start(Rng& rng, ControlState& s) const = 0;
  // Advances `s` by `action`: the reward; sets `terminated`.
  virtual double advance(ControlState& s, int32_t action, bool& terminated) const = 0;
  // The observed values of `s`, one per observed dimension (task().dims).
  virtual void observe(const ControlState& s, double* obs) const = 0;

 private:
  std::shared_ptr<const ControlTask> task_;
  ControlState s_{};
  int32_t id_ = -1;  // -1 before the first reset
};

// The common keys of a task "env.<name>.": bins (its default), start, max_steps (its default).
std::vector<KeySpec> control_keys(const std::string& name, const std::string& bins_default,
                                  const std::string& bins_doc, const std::string& start_doc,
                                  int64_t max_steps_default);
// A task with the common keys of `cfg` read (bins, start, max_steps), its features not yet built.
ControlTask control_task_from_config(const Config& cfg, const std::string& name, size_t state_size,
                                     std::vector<ControlDimension> dims);

}  // namespace xsq
