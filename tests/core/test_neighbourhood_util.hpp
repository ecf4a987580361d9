// Shared by the neighbourhood index tests (test_stencil.cpp, test_lsh.cpp, test_minhash.cpp).
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "test_util.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/neighbourhood.hpp"

namespace xsq::test {

// XSQ's configuration with `similarity`, neighbours.index = `index`, xsq.delta = `delta` and a
// threshold that rises over 15,000 steps.
inline Config xsq_config(const std::string& similarity, const std::string& index, double delta) {
  Config c;
  c.set("similarity", similarity);
  c.set("neighbours.index", index);
  c.set("xsq.delta", delta);
  c.set("xsq.threshold.steps", int64_t{15000});
  return c;
}

// The neighbourhoods of an XSQ-Learning agent (Error(State) for another algorithm).
inline PairNeighbourhoods& neighbourhoods_of(Agent& a) {
  auto* x = dynamic_cast<XSQLearning*>(&a);
  if (x == nullptr) fail(ErrorCode::State, "not an XSQLearning agent");
  return x->neighbourhoods();
}

// found / exact neighbours over every pair at `level`; each approximate list must be the exact
// list with some entries left out (the same ids and bit-identical values, in the same order).
inline double recall_over_all_pairs(PairNeighbourhoods& approx, PairNeighbourhoods& exact,
                                    double level) {
  const int32_t n = exact.num_states() * exact.num_actions();
  size_t found = 0, total = 0;
  for (int32_t p = 0; p < n; ++p) {
    const NeighbourList e = exact.get(p, level);
    const std::vector<int32_t> eo(e.offsets, e.offsets + e.size);
    const std::vector<double> es(e.sims, e.sims + e.size);
    const NeighbourList a = approx.get(p, level);
    size_t j = 0;
    for (size_t i = 0; i < a.size; ++i) {
      while (j < eo.size() && eo[j] != a.offsets[i]) ++j;
      EXPECT_LT(j, eo.size()) << "pair " << p << ": entry " << i << " is not in the exact list";
      if (j >= eo.size()) return 0.0;
      EXPECT_EQ(std::memcmp(&a.sims[i], &es[j], sizeof(double)), 0) << "pair " << p;
      ++j;
    }
    found += a.size;
    total += eo.size();
  }
  return total == 0 ? 1.0 : static_cast<double>(found) / static_cast<double>(total);
}

// Two agents' Q-tables are equal bit for bit, and training moved them off zero.
inline void expect_same_trained_q(const Agent& a, const Agent& b) {
  const QTable& q1 = a.q();
  const QTable& q2 = b.q();
  ASSERT_EQ(q1.size(), q2.size());
  EXPECT_EQ(std::memcmp(q1.data(), q2.data(), static_cast<size_t>(q1.size()) * sizeof(double)), 0)
      << "Q-tables differ";
  bool moved = false;
  for (Eigen::Index i = 0; i < q1.size(); ++i) moved = moved || q1.data()[i] != 0.0;
  EXPECT_TRUE(moved);
}

// The message of the Error(InvalidArgument) that `fn` throws ("" and a failure when none).
inline std::string invalid_argument_of(const std::function<void()>& fn) {
  return error_of(fn, ErrorCode::InvalidArgument);
}

}  // namespace xsq::test
