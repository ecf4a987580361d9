// Hand-written minimal baselines for the benchmarks (tests/bench) and their equality tests
// (tests/core/test_minimal_loops.cpp): a single-function Q-learning training loop and a minimal
// XSQ kernel, with the same random generator (xsq::Rng, inline, and argmax_random_tie's draws) and
// the same arithmetic as the library, everything inline, over plain arrays. They are what "the
// library against a hand-written loop" is measured against (docs/performance.md); the tests
// check that they compute the library's Q-table bit for bit, so that the comparison is fair.
//
// Both entry points are kept out of line (noinline), as the library's are, so that callgrind can
// count them (--toggle-collect='xsq::minimal::*').
//
// Scope: a deterministic environment given by tables (the grid world with slip = 0, whose reset
// draws nothing), the linear or constant epsilon schedule, XSQ with a constant threshold and the
// `target` propagation rule over neighbour lists precomputed at that threshold.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/rng.hpp"

namespace xsq::minimal {

// A deterministic environment as tables indexed by pair id s * |A| + a.
struct Tables {
  int32_t num_states = 0, num_actions = 0, start = 0, max_steps = 0;
  std::vector<int32_t> next;
  std::vector<double> reward;
  std::vector<uint8_t> terminal;
};

// The tables of a grid world without slip (GridWorld::move of every pair).
inline Tables tables_of(const GridWorld& w) {
  Tables t;
  t.num_states = w.num_states();
  t.num_actions = w.num_actions();
  t.start = w.start_state();
  t.max_steps = w.max_steps();
  for (int32_t s = 0; s < t.num_states; ++s)
    for (int32_t a = 0; a < t.num_actions; ++a) {
      const StepResult r = w.move(s, a);
      t.next.push_back(r.next_state);
      t.reward.push_back(r.reward);
      t.terminal.push_back(r.terminated ? 1 : 0);
    }
  return t;
}

struct Params {
  double alpha = 0.1, gamma = 0.99;
  EpsilonSchedule epsilon;  // linear or constant
};

// Q-learning training, `steps` steps with no evaluation, as xsq::train does it for seed `seed`
// (exploration stream 1; the dynamics stream draws nothing here). q: |S||A| values, row-major.
[[gnu::noinline]] inline void q_learning(const Tables& w, const Params& p, int64_t steps,
                                         uint64_t seed, double* q) {
  Rng explore(derive_seed(seed, 1));
  const int32_t na = w.num_actions;
  int32_t s = w.start, len = 0;
  for (int64_t t = 0; t < steps; ++t) {
    const double eps = p.epsilon.at(t);
    const double* row = q + static_cast<int64_t>(s) * na;
    int32_t a;
    if (eps > 0.0 && explore.uniform() < eps)
      a = static_cast<int32_t>(explore.bounded(static_cast<uint64_t>(na)));
    else
      a = argmax_random_tie(row, na, explore);
    const int32_t i = s * na + a;
    const int32_t ns = w.next[static_cast<size_t>(i)];
    const double r = w.reward[static_cast<size_t>(i)];
    const bool term = w.terminal[static_cast<size_t>(i)] != 0;
    const double y = term ? r : r + p.gamma * max_value(q + static_cast<int64_t>(ns) * na, na);
    q[i] += p.alpha * (y - q[i]);
    if (term || ++len >= w.max_steps) {
      s = w.start;
      len = 0;
    } else {
      s = ns;
    }
  }
}

// Neighbour lists at one threshold, compressed rows: the neighbours of pair p are
// begin[p] .. begin[p + 1] of `pair` (absolute ids) and `sim` (descending).
struct Neighbours {
  std::vector<uint32_t> begin;
  std::vector<int32_t> pair;
  std::vector<double> sim;
};

// The prefix with f >= delta of every pair's neighbourhood (computed by `nb`).
inline Neighbours neighbours_at(PairNeighbourhoods& nb, double delta) {
  Neighbours out;
  const int32_t n = nb.num_states() * nb.num_actions();
  out.begin.push_back(0);
  for (int32_t p = 0; p < n; ++p) {
    const NeighbourList l = nb.get(p, delta);
    for (size_t i = 0; i < l.size && l.sims[i] >= delta; ++i) {
      out.pair.push_back(l.id(i));
      out.sim.push_back(l.sims[i]);
    }
    out.begin.push_back(static_cast<uint32_t>(out.pair.size()));
  }
  return out;
}

// One XSQ-Learning update (constant threshold, target rule) of transition `t`: the Q-learning
// update of (s, a), then every listed neighbour moves toward y by min(alpha f |td| / (|y - Q| +
// iota), clip); two neighbours at a time (GCC vector extensions, 2 doubles: SSE2 on x86-64),
// as the library does, then the last one alone.
[[gnu::noinline]] inline void xsq_update(const Neighbours& nb, int32_t na, double alpha,
                                         double gamma, double clip, double iota,
                                         const Transition& t, double* q) {
  const int32_t p = t.state * na + t.action;
  const double y =
      t.terminated ? t.reward
                   : t.reward + gamma * max_value(q + static_cast<int64_t>(t.next_state) * na, na);
  const double td = y - q[p];
  q[p] += alpha * td;
  const double abs_td = std::abs(td);
  const uint32_t end = nb.begin[static_cast<size_t>(p) + 1];
  uint32_t i = nb.begin[static_cast<size_t>(p)];
  typedef double D2 __attribute__((vector_size(16)));
  typedef int64_t I2 __attribute__((vector_size(16)));
  const D2 va = {alpha, alpha}, vy = {y, y}, vabs = {abs_td, abs_td}, vc = {clip, clip};
  const D2 viota = {iota, iota};
  const I2 no_sign = {INT64_MAX, INT64_MAX};
  for (; i + 2 <= end; i += 2) {
    double& q0 = q[nb.pair[i]];
    double& q1 = q[nb.pair[i + 1]];
    const D2 old = {q0, q1};
    const D2 f = {nb.sim[i], nb.sim[i + 1]};
    const D2 diff = vy - old;
    const D2 abs_diff = reinterpret_cast<D2>(reinterpret_cast<I2>(diff) & no_sign);
    const D2 beta = va * f * vabs / (abs_diff + viota);
    const D2 r = old + (vc < beta ? vc : beta) * diff;
    q0 = r[0];
    q1 = r[1];
  }
  for (; i < end; ++i) {
    double& qu = q[nb.pair[i]];
    const double diff = y - qu;
    const double beta = alpha * nb.sim[i] * abs_td / (std::abs(diff) + iota);
    qu += std::min(beta, clip) * diff;
  }
}

}  // namespace xsq::minimal
