// Value iteration on a grid world's MDP, and the exact expected return of its greedy policy.
//
// Q*(s,a) = sum over outcomes p * (r + gamma * (terminated ? 0 : V(s'))), V(s) = max_a Q*(s,a).
// With slip, the chosen move happens with probability 1 - slip and each other action with
// slip / (|A| - 1). Goal states are terminal: their rows stay 0 and every step into one
// terminates, so their values are never bootstrapped. The sweeps are synchronous (Jacobi) and stop
// at the first sweep that changes no entry by more than `tol`.
//
// The greedy policy picks, in every state, the action of largest Q* (exact comparison; among equal
// values the lowest action id). Its expected undiscounted return over one episode of at most
// max_steps steps from the start is computed exactly by propagating the state distribution.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"

namespace xsq {

namespace {

struct Outcomes {
  int32_t na = 0;
  std::vector<int32_t> next;
  std::vector<double> reward;
  std::vector<uint8_t> terminated;
  size_t at(int32_t s, int32_t a) const { return static_cast<size_t>(s) * na + a; }
};

Outcomes tabulate(const GridWorld& world) {
  Outcomes o;
  const int32_t ns = world.num_states();
  o.na = world.num_actions();
  const size_t n = static_cast<size_t>(ns) * o.na;
  o.next.resize(n);
  o.reward.resize(n);
  o.terminated.resize(n);
  for (int32_t s = 0; s < ns; ++s) {
    for (int32_t a = 0; a < o.na; ++a) {
      const StepResult r = world.move(s, a);
      o.next[o.at(s, a)] = r.next_state;
      o.reward[o.at(s, a)] = r.reward;
      o.terminated[o.at(s, a)] = r.terminated ? 1 : 0;
    }
  }
  return o;
}

}  // namespace

Solution solve(const GridWorld& world, double gamma, double tol, int32_t max_iter) {
  if (!std::isfinite(gamma) || gamma < 0.0 || gamma > 1.0) {
    std::ostringstream os;
    os << "solve: gamma must be a finite number in [0, 1], got " << gamma;
    fail(ErrorCode::OutOfRange, os.str());
  }
  if (!std::isfinite(tol) || tol <= 0.0) {
    std::ostringstream os;
    os << "solve: tol must be a finite number > 0, got " << tol;
    fail(ErrorCode::OutOfRange, os.str());
  }
  if (max_iter < 1) {
    fail(ErrorCode::OutOfRange, "solve: max_iter must be >= 1, got " + std::to_string(max_iter));
  }

  const int32_t ns = world.num_states();
  const int32_t na = world.num_actions();
  const double slip = world.options().slip;
  const double p_chosen = 1.0 - slip;
  const double p_other = slip / (na - 1);
  const Outcomes out = tabulate(world);

  std::vector<uint8_t> goal(static_cast<size_t>(ns));
  for (int32_t s = 0; s < ns; ++s) goal[static_cast<size_t>(s)] = world.is_goal(s) ? 1 : 0;

  Solution sol;
  sol.q = Matrix::Zero(ns, na);
  std::vector<double> v(static_cast<size_t>(ns), 0.0);
  std::vector<double> backup(static_cast<size_t>(na));
  bool converged = false;
  double residual = 0.0;
  for (int32_t it = 1; it <= max_iter; ++it) {
    residual = 0.0;
    for (int32_t s = 0; s < ns; ++s) {
      if (goal[static_cast<size_t>(s)]) continue;
      for (int32_t b = 0; b < na; ++b) {
        const size_t k = out.at(s, b);
        backup[static_cast<size_t>(b)] =
            out.reward[k] + (out.terminated[k] ? 0.0 : gamma * v[static_cast<size_t>(out.next[k])]);
      }
      for (int32_t a = 0; a < na; ++a) {
        double q = backup[static_cast<size_t>(a)];
        if (slip > 0.0) {
          double others = 0.0;
          for (int32_t b = 0; b < na; ++b) {
            if (b != a) others += backup[static_cast<size_t>(b)];
          }
          q = p_chosen * q + p_other * others;
        }
        const double d = std::fabs(q - sol.q(s, a));
        if (d > residual) residual = d;
        sol.q(s, a) = q;
      }
    }
    for (int32_t s = 0; s < ns; ++s) {
      if (!goal[static_cast<size_t>(s)]) v[static_cast<size_t>(s)] = sol.q.row(s).maxCoeff();
    }
    if (!std::isfinite(residual)) break;
    if (residual <= tol) {
      sol.iterations = it;
      converged = true;
      break;
    }
  }
  if (!converged) {
    std::ostringstream os;
    os << "solve: value iteration did not converge within max_iter = " << max_iter
       << " sweeps (last change " << residual << ", tol " << tol << ", gamma " << gamma << ")";
    fail(ErrorCode::Numeric, os.str());
  }

  // Greedy policy: largest Q*, lowest action id among exactly equal values.
  std::vector<int32_t> policy(static_cast<size_t>(ns), 0);
  for (int32_t s = 0; s < ns; ++s) {
    int32_t best = 0;
    for (int32_t a = 1; a < na; ++a) {
      if (sol.q(s, a) > sol.q(s, best)) best = a;
    }
    policy[static_cast<size_t>(s)] = best;
  }

  // Exact expected undiscounted return over one episode of at most max_steps steps.
  std::vector<double> p(static_cast<size_t>(ns), 0.0), p_next(static_cast<size_t>(ns), 0.0);
  p[static_cast<size_t>(world.start_state())] = 1.0;
  double ret = 0.0;
  for (int32_t t = 0; t < world.max_steps(); ++t) {
    std::fill(p_next.begin(), p_next.end(), 0.0);
    bool any = false;
    for (int32_t s = 0; s < ns; ++s) {
      const double mass = p[static_cast<size_t>(s)];
      if (mass == 0.0) continue;
      any = true;
      const int32_t chosen = policy[static_cast<size_t>(s)];
      for (int32_t b = 0; b < na; ++b) {
        double prob = b == chosen ? p_chosen : p_other;
        if (slip == 0.0) prob = b == chosen ? 1.0 : 0.0;
        if (prob == 0.0) continue;
        const size_t k = out.at(s, b);
        ret += mass * prob * out.reward[k];
        if (!out.terminated[k]) p_next[static_cast<size_t>(out.next[k])] += mass * prob;
      }
    }
    if (!any) break;
    p.swap(p_next);
  }
  sol.optimal_return = ret;
  sol.policy = std::move(policy);
  return sol;
}

}  // namespace xsq
