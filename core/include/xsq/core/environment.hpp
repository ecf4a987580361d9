// Finite MDPs. An environment is a pure function of (state, action, random stream): it keeps no
// episode state, so the training loop and the greedy evaluation can share one environment object.
// The episode bookkeeping (current state, step count, truncation) lives in Episode.
//
// The one exception is a stateful environment (stateful() true: the classic-control tasks of
// docs/environments-control.md, and taxi with fickle_passenger, docs/environments-taxi.md), whose
// observed state id does not hold all of the state it keeps for its current episode (a
// discretised continuous state; the passenger's change of destination still to come): reset() sets
// that state, step() advances it (and refuses a state id that is not its episode's). Whoever runs
// an episode beside another one gives each its own clone() (train() and evaluate_greedy() do: they
// never step the caller's object), and save_state()/load_state() carry the continuous state across
// (a checkpointed training loop).
//
// An environment may also expose its exact model (FiniteModel: the outcome distribution of every
// (state, action) and the start distribution), which value iteration (value_iteration.hpp) solves.
// Environments are created by name from a configuration through the registry
// (environment_registry.hpp); docs/adding-an-environment.md shows how to add one.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/rng.hpp"

namespace xsq {

using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// `catastrophe`: the step was a catastrophic outcome of the environment's own (docs/algorithms.md,
// "Catastrophes"): cliffwalking's cliff, a frozenlake hole, a grid world's cliff cell, CartPole's
// failure. It changes nothing in the dynamics or the reward; the training loop counts it and the
// safe propagation rule (xsq.propagation.safe) reads it.
struct StepResult {
  int32_t next_state = 0;
  double reward = 0.0;
  bool terminated = false;
  bool catastrophe = false;
};

// One outcome of an action: with `probability` (> 0), the step ends in `next_state` with `reward`,
// terminating the episode when `terminated`, a catastrophe when `catastrophe` (StepResult).
struct Outcome {
  double probability = 1.0;
  int32_t next_state = 0;
  double reward = 0.0;
  bool terminated = false;
  bool catastrophe = false;
};

// A start state and its probability (> 0).
struct StartState {
  int32_t state = 0;
  double probability = 1.0;
};

// The exact model of a finite MDP with the states and actions of its environment. Environment::step
// must sample from it: step(s, a) ends in t.next_state with t.reward and t.terminated with
// probability t.probability. Value iteration adds equal-probability outcomes before weighting them,
// in the order they are listed.
class FiniteModel {
 public:
  virtual ~FiniteModel() = default;
  // The outcomes of `action` in `state`, written into `out` (cleared first): probabilities > 0
  // that sum to 1. Called with valid ids only.
  virtual void outcomes(int32_t state, int32_t action, std::vector<Outcome>& out) const = 0;
  // The distribution of Environment::reset: probabilities > 0 that sum to 1.
  virtual std::vector<StartState> start_distribution() const = 0;
  // A terminal state is never acted from (every step into it terminates): its values are 0.
  virtual bool is_terminal(int32_t /*state*/) const { return false; }
};

// The regular lattice an environment's states lie on (Environment::lattice): cells indexed by the
// mixed-radix number of their coordinates (the first dimension most significant), shape[k] cells
// along dimension k. `cells` gives each state's cell (distinct, in [0, product of shape)); empty
// when the state id is the cell index (every cell a state). A stencil neighbourhood index
// (neighbourhood.hpp, neighbours.index) uses it; the similarity's translation invariance over the
// lattice is verified, not assumed.
struct Lattice {
  std::vector<int32_t> shape;
  std::vector<int32_t> cells;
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
  // The exact model, or nullptr when there is none (the default). Borrowed: valid as long as the
  // environment.
  virtual const FiniteModel* model() const { return nullptr; }
  // Whether the environment is deterministic and says so: reset() and step() draw nothing from
  // their Rng and follow model() exactly, with one start state and one outcome (of probability 1)
  // for every (state, action). train() then steps through tables of the model (the same episodes
  // and results, faster). False by default.
  virtual bool deterministic() const { return false; }
  // The return of an episode that never succeeds: what the experiment protocol counts as a failed
  // run (docs/protocol.md), a run whose first stable maximum is <= this value. The default is
  // max_steps() times the model's lowest reward over non-terminal states (0 when no reward is
  // negative): the grid world's 200 x -1 = -200. None without a model or without truncation (then
  // no run counts as failed). An environment whose lowest reward is a rare penalty rather than
  // the per-step cost (cliffwalking, taxi) overrides it with the return of a truncated episode
  // that only paid that cost.
  virtual std::optional<double> failure_return() const;
  // A picture of the environment's 2-D layout, one string per row (equal lengths), in the
  // characters its docs give: the grid world its fine map (. open, # obstacle, ~ cliff, G goal,
  // S start), cliffwalking and frozenlake their cells (S start, G goal, C cliff, F frozen,
  // H hole, . open), taxi Gymnasium's wall map ('+', '-', '|' walls, ':' no wall, R G Y B the
  // four locations). Empty (the default) when the environment has no 2-D layout.
  virtual std::vector<std::string> layout() const { return {}; }
  // The (row, column) of `state` in layout() (the taxi's cell for taxi), or nothing when the
  // environment has no layout or the state has no cell. Errors: a state id out of range.
  virtual std::optional<std::pair<int32_t, int32_t>> layout_cell(int32_t state) const;
  // layout() drawn for `state` (a rendering): by default its rows with the cell of `state`
  // (layout_cell) shown as '@'; taxi adds one line below the map naming the passenger's place and
  // the destination ("passenger at Y, destination R", "passenger in the taxi, destination R",
  // "passenger delivered at R"). Empty when there is no layout. Errors: a state id out of range.
  virtual std::vector<std::string> layout_of(int32_t state) const;
  // Whether every state has a cell of layout() of its own (layout_cell is one-to-one and
  // layout_state its inverse): the grid world. False by default (no layout, or several states per
  // cell, as the taxi's).
  virtual bool one_state_per_cell() const { return false; }
  // The state whose cell is (row, col) of layout(), -1 when that cell holds none (an obstacle).
  // The default searches layout_cell(); none when one_state_per_cell() is false. Errors: a cell
  // outside the layout (Error(OutOfRange) naming it).
  virtual std::optional<int32_t> layout_state(int32_t row, int32_t col) const;
  // The picture layout() is drawn from at a scale: layout() is this with every character repeated
  // k x k times (k = its rows over these rows), the start marked once. The grid world gives its
  // base map; empty (the default) when layout() is drawn as it is.
  virtual std::vector<std::string> base_layout() const { return {}; }
  // A documented "solved" return of the task (Gymnasium's reward threshold: MountainCar -110,
  // CartPole 475, ...), which the runner shows as its reference row when there is no exact model
  // to solve. None (the default) when the environment has none.
  virtual std::optional<double> reference_return() const { return std::nullopt; }
  // The lattice the states lie on, when they do: the grid world's fine cells, the bins of a
  // discretised control task. None by default.
  virtual std::optional<Lattice> lattice() const { return std::nullopt; }

  // Stateful environments (see the top of this file). False by default: the environment keeps no
  // episode state and one object serves every episode.
  virtual bool stateful() const { return false; }
  // A copy with the same configuration and the same current episode state, independent from then
  // on. Every stateful environment provides it; the default is Error(State) "this environment
  // cannot be cloned" (a stateless one needs none).
  virtual std::unique_ptr<Environment> clone() const;
  // The continuous state of the current episode (empty for a stateless environment or before the
  // first reset), bit-exact: load_state(id, save_state()) on a clone resumes the same episode.
  virtual std::vector<double> save_state() const { return {}; }
  // Makes `values` (a save_state()) the current episode's state, whose observed id must be
  // `state`. Errors name what is wrong: the count, a value that is not finite, an id that does not
  // match (Error(InvalidArgument)). The default accepts only an empty `values`.
  virtual void load_state(int32_t state, const std::vector<double>& values);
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
    bool catastrophe = false;  // StepResult::catastrophe
  };
  explicit Episode(Environment& env) : env_(&env) {}
  int32_t reset(Rng& rng);
  // Throws Error(State) before the first reset or after the episode ended, Error(OutOfRange) for an
  // action id outside [0, |A|).
  Outcome step(int32_t action, Rng& rng);
  bool active() const { return active_; }
  int32_t state() const { return state_; }
  int32_t steps() const { return steps_; }
  // Makes this a running episode in `state` after `steps` steps (a checkpointed training loop,
  // checkpoint.hpp). Error(OutOfRange) naming `what` for a state outside [0, |S|) or a step count
  // outside [0, max_steps) (any count >= 0 when the environment never truncates).
  void resume(int32_t state, int32_t steps, const std::string& what);

 private:
  Environment* env_;
  int32_t state_ = -1;
  int32_t steps_ = 0;
  bool active_ = false;
};

}  // namespace xsq
