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

// Mean return of `episodes` greedy episodes (ties broken at random, with `rng`).
double evaluate_greedy(const Agent& agent, Environment& env, int32_t episodes, Rng& rng);

// Trains `agent` for options.steps learning steps on `env`. Random streams, all derived from
// options.seed: exploration (stream 1), environment dynamics in training (stream 2), evaluation k
// (stream 3, index k: greedy tie-breaks and the test episodes' dynamics). Evaluation does not
// disturb the training episode. Returns the evaluation curve. For an agent that needs the next
// action (Agent::needs_next_action, from its AlgorithmSpec) the next action is chosen before the
// update, passed in the Transition and taken as the next step's action (SARSA order); for the
// others each step chooses its action first and the transition carries no next action.
std::vector<EvalPoint> train(Agent& agent, Environment& env, const TrainOptions& options,
                             const EvalCallback& on_eval = {}, const Progress& progress = {});

}  // namespace xsq
