// Value iteration on the exact model of any finite MDP (Environment::model()), the exact expected
// return of its greedy policy over one episode, and finite-horizon value iteration.
#pragma once

#include <cstdint>
#include <vector>

#include "xsq/core/environment.hpp"

namespace xsq {

struct Solution {
  Matrix q;  // Q*, |S| x |A|
  // Expected undiscounted return of the greedy policy of Q* over one episode of at most max_steps
  // steps from the start distribution (exact, by propagating the state distribution; finite-horizon
  // when max_steps > 0, else over at most 100000 steps).
  double optimal_return = 0.0;
  int32_t iterations = 0;  // sweeps done
  // The greedy policy of Q* used for optimal_return: per state the action of largest Q*, the lowest
  // action id among exactly equal values (terminal states: 0).
  std::vector<int32_t> policy;
};

// Discounted value iteration (gamma in [0, 1]) to tolerance `tol` on the sup norm, at most
// `max_iter` synchronous sweeps. Terminal states and terminating outcomes bootstrap 0. gamma = 1
// needs a proper problem, checked first: no action that a policy can repeat for ever without
// ending the episode pays a positive reward, and from every state where no policy can end the
// episode every reward is 0 (Error(InvalidArgument) naming the state, action and reward
// otherwise). Throws Error(InvalidArgument) for an environment without a model, Error(OutOfRange)
// for a bad argument, Error(Numeric) when it does not converge, and Error(Callback) for a model
// whose probabilities are not positive or do not sum to 1.
Solution solve(const Environment& env, double gamma, double tol = 1e-12, int32_t max_iter = 100000);

// The optimal expected undiscounted return from the start distribution within `horizon` steps:
// finite-horizon value iteration, V_0 = 0 and V_k(s) = max_a sum over outcomes p * (r +
// (terminated ? 0 : V_{k-1}(s'))) (terminal states 0), returning sum over start states of
// probability * V_horizon(s). The best policy may depend on the steps left, so this can exceed
// solve()'s optimal_return, which follows one stationary policy. horizon = 0 gives 0. Throws
// Error(InvalidArgument) for an environment without a model, Error(OutOfRange) for a negative
// horizon, and Error(Callback) for a bad model (as solve()).
double finite_horizon_value(const Environment& env, int32_t horizon);

}  // namespace xsq
