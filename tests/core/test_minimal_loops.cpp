// The benchmarks' hand-written baselines (tests/bench/minimal_loops.hpp) compute the library's
// Q-table bit for bit, so that the benchmarks compare the same work.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <vector>

#include "algorithms/q_learning.hpp"
#include "algorithms/xsq_learning.hpp"
#include "minimal_loops.hpp"
#include "test_agents_doubles.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"

namespace {

bool same_bits(const double* a, const double* b, size_t n) {
  return std::memcmp(a, b, n * sizeof(double)) == 0;
}

TEST(MinimalLoops, QLearningLoopEqualsTheLibrarysTrainingBitForBit) {
  for (int32_t scenario : {1, 3}) {
    const xsq::GridWorld world = xsq::GridWorld::scenario(scenario);
    xsq::GridWorld env = world;
    const xsq::minimal::Tables tables = xsq::minimal::tables_of(world);
    for (uint64_t seed : {0u, 5u}) {
      for (bool constant : {false, true}) {
        xsq::minimal::Params p;
        if (constant) {
          p.epsilon.kind = xsq::EpsilonSchedule::Kind::Constant;
          p.epsilon.start = 0.3;
        } else {
          p.epsilon.steps = 20000;  // the schedule ends within the run
        }
        xsq::QLearning agent(world.num_states(), world.num_actions(), p.alpha, p.gamma, p.epsilon);
        xsq::TrainOptions o;
        o.steps = 30000;
        o.eval_every = 0;
        o.seed = seed;
        xsq::train(agent, env, o);
        std::vector<double> q(static_cast<size_t>(agent.q().size()), 0.0);
        xsq::minimal::q_learning(tables, p, o.steps, seed, q.data());
        EXPECT_TRUE(same_bits(q.data(), agent.q().data(), q.size()))
            << "scenario " << scenario << ", seed " << seed << ", constant " << constant;
        // The comparison is not vacuous: training moved the table.
        EXPECT_NE(agent.q().minCoeff(), 0.0);
      }
    }
  }
}

TEST(MinimalLoops, XsqKernelEqualsTheLibrarysUpdateBitForBit) {
  const xsq::GridWorld world = xsq::GridWorld::scenario(3);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  const double delta = 0.8;
  xsq::XsqParams params;
  params.threshold.kind = xsq::ThresholdKind::Constant;
  params.threshold.delta0 = delta;
  xsq::XSQLearning agent(world.state_features(), world.action_features(), 0.1, 0.99, {}, f, params);
  xsq::PairNeighbourhoods nb(world.state_features(), world.action_features(), f,
                             xsq::NeighbourMode::Index, delta, size_t{1} << 30);
  const xsq::minimal::Neighbours lists = xsq::minimal::neighbours_at(nb, delta);
  ASSERT_GT(lists.pair.size(), 10 * static_cast<size_t>(world.num_states()));

  // Random walks with uniformly drawn restarts.
  xsq::Rng rng(3);
  const auto ns = static_cast<uint64_t>(world.num_states());
  std::vector<double> q(static_cast<size_t>(agent.q().size()), 0.0);
  int32_t s = 0;
  size_t propagated = 0;
  for (int i = 0; i < 20000; ++i) {
    if (i % 200 == 0) s = static_cast<int32_t>(rng.bounded(ns));
    const auto a = static_cast<int32_t>(rng.bounded(8));
    const xsq::StepResult r = world.move(s, a);
    const xsq::Transition t{s, a, r.reward, r.next_state, r.terminated};
    agent.update(t);
    propagated += agent.last_propagated();
    xsq::minimal::xsq_update(lists, world.num_actions(), 0.1, 0.99, params.clip, params.iota, t,
                             q.data());
    s = r.terminated ? static_cast<int32_t>(rng.bounded(ns)) : r.next_state;
  }
  EXPECT_GT(propagated, 20000u * 10);
  EXPECT_TRUE(same_bits(q.data(), agent.q().data(), q.size()));
}

}  // namespace
