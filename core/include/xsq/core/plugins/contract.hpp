// The contract check of docs/similarity.md on sampled pairs of an environment's features, for any
// xsq::Similarity (one from outside the core, a plugin or a user callback, on its raw values).
#pragma once

#include <cstdint>

#include "xsq/core/environment.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

struct CheckOptions {
  int32_t samples = 1000;    // sampled pairs (p, q)
  uint64_t seed = 0;         // of the sampling stream
  double tolerance = 1e-12;  // for f(p,p) = 1, symmetry and batch independence
};

// Samples pairs p = (x(s), m(a)), q = (x(u), m(b)) from `state_features` (|S| x d_s) and
// `action_features` (|A| x d_a) and verifies, for each: every value finite and in [0, 1] (range),
// f(p,p) = 1 (identity), f(p,q) = f(q,p) (symmetry), and that repeating a call gives the same bits
// and reordering a batch the same values (determinism), and, for a similarity that declares a
// Jaccard bound, that f(p, q) = v > 0 implies J(Z(s), Z(u)) >= J(v) (Jaccard bound). Throws
// Error(PluginContract) on the first violation, naming the property, the function, the pairs (by
// state and action id) and the values; errors of the evaluation itself pass through. Throws
// Error(InvalidArgument) for empty features or samples < 1.
void check_similarity(const Similarity& f, const Matrix& state_features,
                      const Matrix& action_features, const CheckOptions& options = {});

}  // namespace xsq
