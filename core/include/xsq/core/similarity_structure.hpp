// The similarity structure of an environment (docs/similarity.md, "Similarity structure"): over
// the pairs a similarity puts above a threshold, how far their optimal values and their states'
// optimal actions agree, and how large the neighbourhoods are. Computed from the exact model
// (value iteration) and every similarity between two pairs of non-terminal states.
#pragma once

#include <cstdint>
#include <optional>

#include "xsq/core/environment.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

struct SimilarityStructure {
  double threshold = 0.0;     // delta: a pair q is a neighbour of p != q when f(p, q) >= delta
  double value_range = 0.0;   // max - min of Q* over the pairs of non-terminal states
  int64_t pairs = 0;          // (state, action) pairs of non-terminal states
  int64_t similar_pairs = 0;  // ordered (p, q), p != q, with f(p, q) >= delta
  // sum f(p,q) |Q*(p) - Q*(q)| / (value_range * sum f(p,q)) over the similar pairs: 0 when every
  // neighbour has the same optimal value, 1 at most (none without similar pairs; a range of 0
  // gives 0).
  std::optional<double> value_gap;
  // Ordered state pairs (s, u), s != u, both non-terminal, with max_a f((s,a), (u,a)) >= delta.
  int64_t similar_states = 0;
  // Among them, the fraction whose optimal action sets (the actions within 1e-9 x value_range of
  // max_a Q*) share an action: 1 when similar states always share an optimal action, 0 when they
  // never do (none without similar states).
  std::optional<double> action_agreement;
  // Neighbours (f >= delta) of a pair, over the pairs: mean, least and most, and the pairs with
  // none.
  double mean_neighbours = 0.0;
  int64_t min_neighbours = 0, max_neighbours = 0, isolated_pairs = 0;
};

// The structure of `env` (which needs an exact model: else Error(InvalidArgument)) under
// `similarity` at `threshold` (in (0, 1], else Error(OutOfRange) naming it), with Q* from
// solve(env, gamma) (gamma in [0, 1), else Error(OutOfRange)). Similarity errors keep their code.
SimilarityStructure similarity_structure(const Environment& env, const Similarity& similarity,
                                         double threshold, double gamma);

}  // namespace xsq
