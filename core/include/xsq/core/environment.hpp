// Finite MDPs. An environment is a pure function of (state, action, random stream): it keeps no
// episode state, so the training loop and the greedy evaluation can share one environment object.
// The episode bookkeeping (current state, step count, truncation) lives in Episode.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>

#include "xsq/core/rng.hpp"

namespace xsq {

using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct StepResult {
  int32_t next_state = 0;
  double reward = 0.0;
  bool terminated = false;
};

class Environment {
 public:
  virtual ~Environment() = default;
  virtual int32_t num_states() const = 0;
  virtual int32_t num_actions() const = 0;
  // |S| x d_s and |A| x d_a, row-major.
  virtual const Matrix& state_features() const = 0;
  virtual const Matrix& action_features() const = 0;
  // Episodes are truncated after this many steps; 0 means never.
  virtual int32_t max_steps() const = 0;
  virtual int32_t reset(Rng& rng) = 0;
  virtual StepResult step(int32_t state, int32_t action, Rng& rng) = 0;
};

// An MDP given by callbacks. The callbacks may throw xsq::Error; results are validated (a state
// id out of range or a non-finite reward is Error(Callback)).
class CallbackEnvironment final : public Environment {
 public:
  using ResetFn = std::function<int32_t(Rng&)>;
  using StepFn = std::function<StepResult(int32_t, int32_t, Rng&)>;
  CallbackEnvironment(Matrix state_features, Matrix action_features, int32_t max_steps,
                      ResetFn reset, StepFn step);
  int32_t num_states() const override { return static_cast<int32_t>(xs_.rows()); }
  int32_t num_actions() const override { return static_cast<int32_t>(ms_.rows()); }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return max_steps_; }
  int32_t reset(Rng& rng) override;
  StepResult step(int32_t state, int32_t action, Rng& rng) override;

 private:
  Matrix xs_, ms_;
  int32_t max_steps_;
  ResetFn reset_;
  StepFn step_;
};

// A running episode over an environment: what a Gymnasium-style reset()/step() needs.
class Episode {
 public:
  struct Outcome {
    int32_t state;
    double reward;
    bool terminated;
    bool truncated;
  };
  explicit Episode(Environment& env) : env_(&env) {}
  int32_t reset(Rng& rng);
  // Throws Error(State) before the first reset or after the episode ended, Error(OutOfRange) for an
  // action id outside [0, |A|).
  Outcome step(int32_t action, Rng& rng);
  bool active() const { return active_; }
  int32_t state() const { return state_; }
  int32_t steps() const { return steps_; }

 private:
  Environment* env_;
  int32_t state_ = -1;
  int32_t steps_ = 0;
  bool active_ = false;
};

}  // namespace xsq
