// The in-library training loop and greedy evaluation (docs/protocol.md).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"

namespace xsq {

struct EvalPoint {
  int64_t step;        // learning steps taken when evaluated
  double mean_return;  // mean undiscounted return of the greedy test episodes
  // Catastrophes (StepResult::catastrophe) among the loop's learning steps up to `step`: the
  // cumulative count of the run (the greedy test episodes count none).
  int64_t catastrophes = 0;
};

// Defaults: the train.* keys' (80,000 steps, every 500, 21 episodes, at start, seed 0).
struct TrainOptions {
  int64_t steps = key_default_int("train.steps");
  int64_t eval_every = key_default_int("train.eval_every");  // 0: no evaluation
  int32_t eval_episodes = static_cast<int32_t>(key_default_int("train.eval_episodes"));
  bool eval_at_start = key_default_bool("train.eval_at_start");  // a point before the first step
  uint64_t seed = static_cast<uint64_t>(key_default_int("train.seed"));
};

// The train.* keys of `cfg` (train.steps, train.eval_every, train.eval_episodes, in [1, 1000000],
// train.eval_at_start, train.seed); errors name the key.
TrainOptions train_options_from_config(const Config& cfg);

// Called after each evaluation; return false to stop training (train() then returns normally).
using EvalCallback = std::function<bool(const EvalPoint&)>;

// Called every `every` learning steps with the steps taken so far; return false to cancel:
// train() then throws Error(Cancelled) between two steps, leaving the agent as it was after the
// last completed step (usable: act, update and train again).
struct Progress {
  int64_t every = 0;  // > 0 when `fn` is set
  std::function<bool(int64_t)> fn;
};

// Mean return of `episodes` greedy episodes (ties broken at random, with `rng`); on a clone of a
// stateful environment (Environment::stateful), whose own episode it leaves as it was. Throws
// Error(InvalidArgument) naming both shapes, before any episode, when the agent's table is not
// the environment's states x actions (as train() does).
double evaluate_greedy(const Agent& agent, Environment& env, int32_t episodes, Rng& rng);

// The state of the training loop between two of its steps: what train_resume() needs to go on
// exactly where a train() or train_resume() call stopped (its return, an on_eval stop or a
// cancellation), and what an agent checkpoint stores besides the agent (checkpoint.hpp). Between
// steps the loop always has a running episode (a finished one is reset at once).
struct TrainSession {
  TrainOptions options;  // of the train() call that started it (steps: that call's budget)
  Rng explore{0};        // stream 1: exploration (act)
  Rng dynamics{0};       // stream 2: the training episodes' dynamics and resets
  int64_t done = 0;      // loop steps taken, over every call (the curve's step)
  // Catastrophes among those steps (StepResult::catastrophe). A checkpoint does not carry it: a
  // run resumed from a loaded checkpoint counts from 0 again.
  int64_t catastrophes = 0;
  uint64_t evaluations = 0;  // evaluations run: the next one's stream index
  int32_t state = -1;        // the running episode: its state and steps
  int32_t episode_steps = 0;
  // On-policy (SARSA order): the action already chosen for the next step, -1 when none.
  int32_t next_action = -1;
  // A stateful environment's continuous state of the running episode (Environment::save_state);
  // empty for the others. The loop steps a clone of the environment holding it, so the caller's
  // environment object is never stepped by train() or train_resume().
  std::vector<double> env_state;
  // A step failed midway (an error of the environment, the similarity or an id): the streams may
  // have moved without the agent learning, so train_resume refuses to go on.
  bool broken = false;
};

// Trains `agent` for options.steps learning steps on `env`. Random streams, all derived from
// options.seed: exploration (stream 1), environment dynamics in training (stream 2), evaluation k
// (stream 3, index k: greedy tie-breaks and the test episodes' dynamics). Evaluation does not
// disturb the training episode. Returns the evaluation curve. For an agent that needs the next
// action (Agent::needs_next_action, from its AlgorithmSpec) the next action is chosen before the
// update, passed in the Transition and taken as the next step's action (SARSA order); for the
// others each step chooses its action first and the transition carries no next action. Every call
// starts a new loop from options.seed (a new episode, evaluation at step 0 when eval_at_start);
// `session`, when given, receives the loop's state when the call ends, also when it ends by an
// error (then marked broken unless it was a cancellation between two steps).
std::vector<EvalPoint> train(Agent& agent, Environment& env, const TrainOptions& options,
                             const EvalCallback& on_eval = {}, const Progress& progress = {},
                             TrainSession* session = nullptr);

// Goes on with the loop of `session` for `steps` more learning steps, as if the call that started
// it had been given the sum of the budgets: train(n) then train_resume(m) gives the Q-table of
// train(n + m) bit for bit, and the two curves put together are its curve (the evaluations at
// session.done + k * eval_every, no evaluation at the start). `env` must be the environment of
// the session (the caller checks; the episode's state and step count are validated against it).
// Error(State) when the session is broken; Error(OutOfRange) for steps < 0.
std::vector<EvalPoint> train_resume(Agent& agent, Environment& env, TrainSession& session,
                                    int64_t steps, const EvalCallback& on_eval = {},
                                    const Progress& progress = {});

}  // namespace xsq
