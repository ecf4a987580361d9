// The invariants of docs/algorithms.md on the built-in scenarios:
//   1. XSQ with delta = 1, QL-Smooth with thresholds below the smallest distance and QS with a
//      diagonal similarity give Q-learning's table bit for bit (20,000 steps, scenario 3);
//   2. every propagated XSQ update of a 10,000-step run obeys |dQ| <= c |y - Q| and
//      |dQ| <= alpha f |td|;
//   3. training through the index gives the brute-force table bit for bit;
//   4. the same seed gives the same table, also with runs on several threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "test_agents_doubles.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;

namespace {

struct Trained {
  QTable q;
  std::vector<EvalPoint> curve;
};

// Trains `algorithm` on scenario k for `steps` steps with seed 7 and the given assignments.
Trained run(const std::string& algorithm, int k, int64_t steps, const std::vector<std::string>& cfg,
            const SimilarityFactory& factory = xsq_test::test_factory(),
            const PropagationObserver& observer = {}) {
  GridWorld env = GridWorld::scenario(k);
  Config c;
  c.set("similarity", std::string("test_inverse_distance"));
  for (const auto& a : cfg) c.set_assignment(a);
  auto agent = make_agent(algorithm, env, c, factory);
  if (observer) dynamic_cast<PropagatingAgent&>(*agent).set_observer(observer);
  TrainOptions o;
  o.steps = steps;
  o.eval_every = 2000;
  o.eval_episodes = 3;
  o.seed = 7;
  Trained r;
  r.curve = train(*agent, env, o);
  r.q = agent->q();
  return r;
}

bool bit_identical(const QTable& a, const QTable& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
}

void expect_same_run(const Trained& a, const Trained& b) {
  EXPECT_TRUE(bit_identical(a.q, b.q));
  ASSERT_EQ(a.curve.size(), b.curve.size());
  for (size_t i = 0; i < a.curve.size(); ++i)
    EXPECT_EQ(a.curve[i].mean_return, b.curve[i].mean_return);
}

const Trained& q_reference() {
  static const Trained r = run("q", 3, 20000, {});
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Invariant 1

TEST(Invariant1, XsqWithDeltaOneIsQLearning) {
  expect_same_run(run("xsq", 3, 20000, {"xsq.threshold=constant", "xsq.delta=1"}), q_reference());
  expect_same_run(run("xsq", 3, 20000, {"xsq.delta=1"}), q_reference());  // linear 1 -> 1
  expect_same_run(
      run("xsq", 3, 20000, {"xsq.threshold=constant", "xsq.delta=1", "neighbours.mode=brute"}),
      q_reference());
  // Not vacuous: at 0.8 XSQ propagates and its table differs.
  EXPECT_FALSE(bit_identical(run("xsq", 3, 20000, {"xsq.threshold=constant"}).q, q_reference().q));
}

TEST(Invariant1, XsqWithDeltaOneIsQLearningThroughThePlugin) {
  PluginRegistry* reg = xsq_test::built_plugins();
  if (reg == nullptr) GTEST_SKIP() << "the shipped plugins are not built";
  expect_same_run(
      run("xsq", 3, 20000, {"similarity=inverse_distance", "xsq.threshold=constant", "xsq.delta=1"},
          reg->factory()),
      q_reference());
}

TEST(Invariant1, QlSmoothBelowTheSmallestDistanceIsQLearning) {
  // Scenario 3: distinct states are >= 1/21 apart (unit features), distinct 8-move actions >= 1.
  expect_same_run(run("qlsmooth_obs", 3, 20000, {"smooth.delta_s=0.04"}), q_reference());
  expect_same_run(run("qlsmooth_obs", 3, 20000, {"smooth.delta_s=0.04", "neighbours.mode=brute"}),
                  q_reference());
  expect_same_run(run("qlsmooth_act", 3, 20000, {"smooth.delta_a=0.99"}), q_reference());
  EXPECT_FALSE(
      bit_identical(run("qlsmooth_obs", 3, 20000, {"smooth.delta_s=0.05"}).q, q_reference().q));
  EXPECT_FALSE(
      bit_identical(run("qlsmooth_act", 3, 20000, {"smooth.delta_a=1.0"}).q, q_reference().q));
}

TEST(Invariant1, QsWithADiagonalSimilarityIsQLearning) {
  expect_same_run(run("qs", 3, 20000, {"similarity=test_diagonal"}), q_reference());
  expect_same_run(run("qs", 3, 20000, {"similarity=test_diagonal", "neighbours.cache_mb=0"}),
                  q_reference());
}

// ---------------------------------------------------------------------------------------------
// Invariant 2

TEST(Invariant2, PropagationBoundsHoldOnEveryUpdate) {
  for (const std::string threshold : {"constant", "linear", "knn", "td"}) {
    int64_t events = 0, clipped = 0;
    double alpha = 0.1, c = 0.4;
    const auto check = [&](const PropagationEvent& e) {
      ++events;
      const double dq = std::abs(e.new_q - e.old_q);
      const double slack = 1e-12 * (std::abs(e.old_q) + std::abs(e.y) + 1.0);
      ASSERT_LE(dq, c * std::abs(e.y - e.old_q) + slack)
          << threshold << ": (" << e.neighbour_state << "," << e.neighbour_action << ")";
      ASSERT_LE(dq, alpha * e.weight * std::abs(e.td) + slack)
          << threshold << ": (" << e.neighbour_state << "," << e.neighbour_action << ")";
      ASSERT_GE(e.weight, 0.0);
      ASSERT_LE(e.weight, 1.0);
      if (dq >= c * std::abs(e.y - e.old_q) - slack && dq > 0) ++clipped;
    };
    run("xsq", 3, 10000,
        {"xsq.threshold=" + threshold, "xsq.threshold.steps=10000", "xsq.threshold.k=12",
         "xsq.threshold.delta_floor=0.8", "xsq.threshold.delta_min=0.8"},
        xsq_test::test_factory(), check);
    EXPECT_GT(events, 10000) << threshold;
    EXPECT_GT(clipped, 0) << threshold;  // both sides of min(beta, c) are exercised
    EXPECT_LT(clipped, events) << threshold;
  }
}

// ---------------------------------------------------------------------------------------------
// Invariant 3

TEST(Invariant3, TrainingThroughTheIndexEqualsBruteForce) {
  struct Case {
    std::string algorithm;
    std::vector<std::string> cfg;
  };
  const std::vector<Case> cases = {
      {"xsq", {"xsq.threshold=constant"}},
      {"xsq", {}},  // the protocol: linear 0.8 -> 1.0 over 10,000 steps
      {"xsq", {"xsq.threshold=knn", "xsq.threshold.k=5", "xsq.threshold.delta_floor=0.7"}},
      {"xsq", {"xsq.threshold=td", "xsq.threshold.delta_min=0.8"}},
      {"xsq", {"xsq.threshold=exponential", "xsq.threshold.delta_end=0.85"}},
      {"xsq", {"xsq.threshold=constant", "xsq.propagation=td"}},
      {"xsq", {"similarity=test_gaussian", "xsq.threshold=constant", "xsq.delta=0.5"}},
      {"qs", {}},
      {"qs", {"similarity=test_gaussian"}},
      {"qlsmooth_obs", {"smooth.delta_s=0.2"}},
  };
  const Trained q = run("q", 3, 6000, {});
  for (const auto& c : cases) {
    std::vector<std::string> brute = c.cfg;
    brute.push_back("neighbours.mode=brute");
    const Trained a = run(c.algorithm, 3, 6000, c.cfg);
    const Trained b = run(c.algorithm, 3, 6000, brute);
    std::string what = c.algorithm;
    for (const auto& s : c.cfg) what += " " + s;
    EXPECT_TRUE(bit_identical(a.q, b.q)) << what;
    EXPECT_FALSE(bit_identical(a.q, q.q)) << what;  // the case propagates
  }
}

TEST(Invariant3, TrainingThroughTheIndexEqualsBruteForceThroughThePlugins) {
  PluginRegistry* reg = xsq_test::built_plugins();
  if (reg == nullptr) GTEST_SKIP() << "the shipped plugins are not built";
  for (const std::vector<std::string>& cfg :
       {std::vector<std::string>{"similarity=inverse_distance", "xsq.threshold=constant"},
        std::vector<std::string>{"similarity=gaussian", "similarity.params=sigma_s=0.1;sigma_a=1",
                                 "xsq.threshold=constant", "xsq.delta=0.5"}}) {
    std::vector<std::string> brute = cfg;
    brute.push_back("neighbours.mode=brute");
    EXPECT_TRUE(bit_identical(run("xsq", 3, 6000, cfg, reg->factory()).q,
                              run("xsq", 3, 6000, brute, reg->factory()).q))
        << cfg[0];
  }
}

// ---------------------------------------------------------------------------------------------
// Invariant 4

TEST(Invariant4, SameSeedSameTableOnAnyThread) {
  const Trained ref = run("xsq", 2, 8000, {});
  expect_same_run(run("xsq", 2, 8000, {}), ref);
  std::vector<Trained> out(3);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < out.size(); ++i)
    threads.emplace_back([&out, i] { out[i] = run("xsq", 2, 8000, {}); });
  for (auto& t : threads) t.join();
  for (const auto& r : out) expect_same_run(r, ref);
}

// ---------------------------------------------------------------------------------------------
// Invariant 1 for the xsq_* variants: a setting that propagates nothing gives the base bit for
// bit. knn with k = 0 fetches no neighbourhood at all, whatever the features (provably nothing);
// constant delta = 1 propagates only to pairs with f = 1, which the observer shows there are none
// of on scenario 3.

TEST(Invariant1, XsqVariantsThatPropagateNothingAreTheirBases) {
  for (const std::string base : {"sarsa", "expected_sarsa", "double_q"}) {
    const Trained reference = run(base, 3, 20000, {});
    expect_same_run(run("xsq_" + base, 3, 20000, {"xsq.threshold=knn", "xsq.threshold.k=0"}),
                    reference);
    size_t events = 0;
    expect_same_run(run("xsq_" + base, 3, 20000, {"xsq.threshold=constant", "xsq.delta=1"},
                        xsq_test::test_factory(), [&](const PropagationEvent&) { ++events; }),
                    reference);
    EXPECT_EQ(events, 0u) << base;
    // Not vacuous: at 0.8 the variant propagates and its table differs.
    EXPECT_FALSE(
        bit_identical(run("xsq_" + base, 3, 20000, {"xsq.threshold=constant"}).q, reference.q))
        << base;
    // And the bases differ from one another and from Q-learning.
    EXPECT_FALSE(bit_identical(reference.q, q_reference().q)) << base;
  }
}

TEST(Invariant1, VisitsWithEqualEndsOrAHugeNConfIsConstant) {
  const Trained constant = run("xsq", 3, 20000, {"xsq.threshold=constant", "xsq.delta=0.8"});
  expect_same_run(run("xsq", 3, 20000,
                      {"xsq.threshold=visits", "xsq.delta=0.8", "xsq.threshold.delta_end=0.8"}),
                  constant);
  // n_conf = 10^15: delta(s,a) <= 0.8 + 0.2 * 20000 / 10^15, below the next similarity above 0.8.
  expect_same_run(
      run("xsq", 3, 20000,
          {"xsq.threshold=visits", "xsq.delta=0.8", "xsq.threshold.n_conf=1000000000000000"}),
      constant);
  // Not vacuous: with the default n_conf the thresholds rise and the table differs.
  EXPECT_FALSE(
      bit_identical(run("xsq", 3, 20000, {"xsq.threshold=visits", "xsq.delta=0.8"}).q, constant.q));
  // The variants take the policy too.
  expect_same_run(run("xsq_sarsa", 3, 20000,
                      {"xsq.threshold=visits", "xsq.delta=0.8", "xsq.threshold.delta_end=0.8"}),
                  run("xsq_sarsa", 3, 20000, {"xsq.threshold=constant", "xsq.delta=0.8"}));
}
