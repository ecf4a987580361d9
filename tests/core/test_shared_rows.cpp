// QS-Learning's table of similarity rows is shared by the agents of one similarity instance and
// features (SimilarityRows), across threads, and the experiment's factory gives its runs one
// instance per name and parameters (shared_similarity_factory).
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "algorithms/qs_learning.hpp"
#include "test_agents_doubles.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"
#include "xsq/experiment/experiment.hpp"

using namespace xsq;

namespace {

// Inverse distance without a call counter (evaluated from two threads at once).
class Stateless final : public Similarity {
 public:
  std::string name() const override { return "stateless_inverse_distance"; }
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i)
      out[i] = 1.0 / (xsq_test::norm_of_difference(p.state, batch[i].state, p.state_len) +
                      xsq_test::norm_of_difference(p.action, batch[i].action, p.action_len) + 1.0);
  }
};

EpsilonSchedule quick_epsilon() {
  EpsilonSchedule e;
  e.steps = 2000;
  return e;
}

std::vector<double> trained_qs(const GridWorld& world, std::shared_ptr<const Similarity> f,
                               uint64_t seed) {
  QSLearning agent(world.state_features(), world.action_features(), 0.1, 0.99, quick_epsilon(),
                   std::move(f));
  GridWorld env = world;
  TrainOptions o;
  o.steps = 3000;
  o.eval_every = 1000;
  o.seed = seed;
  train(agent, env, o);
  return std::vector<double>(agent.q().data(), agent.q().data() + agent.q().size());
}

TEST(SharedRows, AgentsOfOneSimilarityAndFeaturesShareTheRows) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  const size_t budget = size_t{1} << 30;
  SimilarityRows a(w.state_features(), w.action_features(), f, NeighbourMode::Index, budget);
  SimilarityRows b(w.state_features(), w.action_features(), f, NeighbourMode::Index, budget);
  const std::vector<double> first(a.get(7), a.get(7) + a.num_pairs());
  const int64_t calls = f->calls;
  EXPECT_EQ(b.cached_rows(), 1u);
  ASSERT_NE(a.row(7).blocks, nullptr);          // stored packed
  EXPECT_EQ(b.row(7).blocks, a.row(7).blocks);  // the same stored row, not a copy
  EXPECT_EQ(f->calls, calls);                   // b computed nothing
  EXPECT_EQ(std::vector<double>(b.get(7), b.get(7) + b.num_pairs()), first);

  // Another instance, other features or another budget: a table of its own.
  auto g = std::make_shared<xsq_test::InverseDistance>();
  SimilarityRows other_f(w.state_features(), w.action_features(), g, NeighbourMode::Index, budget);
  EXPECT_EQ(other_f.cached_rows(), 0u);
  Matrix xs = w.state_features();
  xs(0, 0) += 1.0;
  SimilarityRows other_x(xs, w.action_features(), f, NeighbourMode::Index, budget);
  EXPECT_EQ(other_x.cached_rows(), 0u);
  const auto other_state = static_cast<size_t>(w.num_actions());  // pair (1, 0)
  EXPECT_NE(other_x.get(0)[other_state], a.get(0)[other_state]);
  SimilarityRows other_budget(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                              budget / 2);
  EXPECT_EQ(other_budget.cached_rows(), 0u);
}

TEST(SharedRows, TheTableOutlivesItsAgentsWhileTheSimilarityLives) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  const size_t budget = size_t{1} << 30;
  {
    SimilarityRows first(w.state_features(), w.action_features(), f, NeighbourMode::Index, budget);
    first.get(3);
    first.get(4);
  }
  // Runs one after the other (an experiment on one thread) still share the rows.
  SimilarityRows later(w.state_features(), w.action_features(), f, NeighbourMode::Index, budget);
  EXPECT_EQ(later.cached_rows(), 2u);
  const int64_t calls = f->calls;
  later.get(3);
  EXPECT_EQ(f->calls, calls);
}

TEST(SharedRows, TheBudgetBoundsTheSharedTable) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  const size_t pairs = static_cast<size_t>(w.num_states() * w.num_actions());
  SimilarityRows a(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                   2 * pairs * sizeof(double));
  SimilarityRows b(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                   2 * pairs * sizeof(double));
  a.get(0);
  b.get(1);
  const std::vector<double> past(b.get(2), b.get(2) + pairs);  // over budget: computed, not kept
  EXPECT_EQ(a.cached_rows(), 2u);
  SimilarityRows brute(w.state_features(), w.action_features(), f, NeighbourMode::Brute, 0);
  EXPECT_EQ(past, std::vector<double>(brute.get(2), brute.get(2) + pairs));
}

TEST(SharedRows, SharingAndThreadsChangeNoResult) {
  const GridWorld w = GridWorld::scenario(1);
  // Separate instances: nothing shared; the reference.
  std::vector<std::vector<double>> alone;
  for (uint64_t seed = 0; seed < 4; ++seed)
    alone.push_back(trained_qs(w, std::make_shared<Stateless>(), seed));
  // One instance for four runs on two threads at once.
  auto f = std::make_shared<Stateless>();
  std::vector<std::vector<double>> shared(4);
  std::thread t1([&] {
    for (uint64_t seed : {0u, 2u}) shared[seed] = trained_qs(w, f, seed);
  });
  std::thread t2([&] {
    for (uint64_t seed : {1u, 3u}) shared[seed] = trained_qs(w, f, seed);
  });
  t1.join();
  t2.join();
  for (size_t k = 0; k < 4; ++k) {
    ASSERT_EQ(shared[k].size(), alone[k].size());
    EXPECT_EQ(std::memcmp(shared[k].data(), alone[k].data(), alone[k].size() * sizeof(double)), 0)
        << "seed " << k;
  }
}

bool same_bits(const double* a, const double* b, size_t n) {
  return std::memcmp(a, b, n * sizeof(double)) == 0;
}

TEST(SharedRows, PackedRowsHoldTheValuesBitForBit) {
  const GridWorld w = GridWorld::scenario(2);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  SimilarityRows packed(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                        size_t{1} << 30);
  SimilarityRows brute(w.state_features(), w.action_features(), f, NeighbourMode::Brute, 0);
  packed.build_all();
  const size_t pairs = packed.num_pairs(), states = static_cast<size_t>(w.num_states());
  const size_t actions = static_cast<size_t>(w.num_actions());
  EXPECT_EQ(packed.cached_rows(), pairs);
  EXPECT_EQ(packed.packed_rows(), pairs);  // a grid: every row packs
  EXPECT_GT(packed.distinct_blocks(), 0u);
  EXPECT_LT(packed.distinct_blocks(), pairs * states / 10);
  for (int32_t p = 0; p < static_cast<int32_t>(pairs); ++p) {
    const SimilarityRows::Row r = packed.row(p);
    ASSERT_NE(r.blocks, nullptr);
    EXPECT_EQ(r.values, nullptr);
    const double* expected = brute.get(p);
    for (size_t u = 0; u < states; ++u) {
      ASSERT_LT(r.blocks[u], packed.distinct_blocks());
      ASSERT_TRUE(same_bits(packed.block(r.blocks[u]), expected + u * actions, actions))
          << "pair " << p << ", state " << u;
    }
    ASSERT_TRUE(same_bits(packed.get(p), expected, pairs)) << "pair " << p;  // unpacked
  }
  // The scaled copy: one multiplication per value.
  const double* scaled = packed.scaled_blocks(0.1);
  for (size_t k = 0; k < packed.distinct_blocks(); ++k)
    for (size_t b = 0; b < actions; ++b)
      ASSERT_EQ(scaled[k * actions + b], 0.1 * packed.block(k)[b]);
  EXPECT_EQ(packed.scaled_blocks(0.5)[3], 0.5 * packed.block(0)[3]);  // a new factor: recomputed
  // Memory: the rows as uint16 indices, the blocks once; far below the doubles.
  EXPECT_LT(packed.table_bytes(), pairs * pairs * sizeof(double) / 8);
  EXPECT_GE(packed.table_bytes(), pairs * states * sizeof(uint16_t) +
                                      packed.distinct_blocks() * actions * sizeof(double));
  EXPECT_GT(packed.memory_bytes(), packed.table_bytes());
}

TEST(SharedRows, TheBudgetBoundsPackedRows) {
  const GridWorld w = GridWorld::scenario(2);
  auto f = std::make_shared<xsq_test::InverseDistance>();
  const size_t budget = 256 * 1024;
  SimilarityRows rows(w.state_features(), w.action_features(), f, NeighbourMode::Index, budget);
  SimilarityRows brute(w.state_features(), w.action_features(), f, NeighbourMode::Brute, 0);
  rows.build_all();
  const size_t pairs = rows.num_pairs();
  EXPECT_LE(rows.table_bytes(), budget);
  EXPECT_GT(rows.cached_rows(), 4 * budget / (pairs * sizeof(double)));  // 4x the doubles
  EXPECT_LT(rows.cached_rows(), pairs);
  EXPECT_GT(rows.packed_rows(), 0u);
  const size_t kept = rows.cached_rows();
  for (int32_t p = 0; p < static_cast<int32_t>(pairs); p += 7)
    ASSERT_TRUE(same_bits(rows.get(p), brute.get(p), pairs)) << "pair " << p;
  EXPECT_LE(rows.table_bytes(), budget);
  EXPECT_GE(rows.cached_rows(), kept);
}

// Values unique to their row for the first kUnique states (so every row brings kUnique new blocks),
// shared (by the state distance) for the others: rows pack until the table holds kMaxBlocks
// blocks, then the rows with new blocks are stored as doubles. Features: state s = (s), action b =
// (b).
class ManyBlocks final : public Similarity {
 public:
  static constexpr int32_t kStates = 1000, kActions = 4, kUnique = 200;
  std::string name() const override { return "many_blocks"; }
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    const auto s = static_cast<int64_t>(p.state[0]), a = static_cast<int64_t>(p.action[0]);
    for (size_t i = 0; i < n; ++i) {
      const auto u = static_cast<int64_t>(batch[i].state[0]);
      const auto b = static_cast<int64_t>(batch[i].action[0]);
      if (u < kUnique) {
        const uint64_t key =
            static_cast<uint64_t>(((s * kActions + a) * kUnique + u) * kActions + b);
        out[i] = static_cast<double>((key * 2654435761u) % 1000003u + 1) / 1000005.0;
      } else {
        out[i] =
            1.0 / (1.0 + static_cast<double>(s > u ? s - u : u - s) + 0.5 * static_cast<double>(b));
      }
    }
  }
};

TEST(SharedRows, PackedAndDenseRowsGiveTheSameTable) {
  struct Case {
    Matrix xs, ms;
    std::shared_ptr<const Similarity> f;
  };
  const GridWorld w = GridWorld::scenario(3);  // 8 actions: the fixed-width kernel
  Matrix xs(ManyBlocks::kStates, 1), ms(ManyBlocks::kActions, 1);
  for (int32_t s = 0; s < ManyBlocks::kStates; ++s) xs(s, 0) = s;
  for (int32_t b = 0; b < ManyBlocks::kActions; ++b) ms(b, 0) = b;
  Matrix xs3(40, 1), ms3(3, 1);  // 3 actions: the generic kernel
  for (int32_t s = 0; s < 40; ++s) xs3(s, 0) = 0.25 * s;
  ms3 << 0.0, 1.0, 3.0;
  const std::vector<Case> cases = {
      {w.state_features(), w.action_features(), std::make_shared<xsq_test::InverseDistance>()},
      {xs, ms, std::make_shared<ManyBlocks>()},
      {xs3, ms3, std::make_shared<xsq_test::InverseDistance>()}};
  for (size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    NeighbourOptions index, brute;
    brute.mode = NeighbourMode::Brute;  // every row computed as doubles: the dense path
    QSLearning packed(k.xs, k.ms, 0.1, 0.9, quick_epsilon(), k.f, index);
    QSLearning dense(k.xs, k.ms, 0.1, 0.9, quick_epsilon(), k.f, brute);
    const auto ns = static_cast<uint64_t>(k.xs.rows()), na = static_cast<uint64_t>(k.ms.rows());
    Rng rng(7 + c);
    for (int i = 0; i < 600; ++i) {
      const Transition t{static_cast<int32_t>(rng.bounded(ns)),
                         static_cast<int32_t>(rng.bounded(na)), rng.uniform() - 0.5,
                         static_cast<int32_t>(rng.bounded(ns)), rng.bounded(10) == 0};
      packed.update(t);
      dense.update(t);
    }
    ASSERT_EQ(packed.q().size(), dense.q().size());
    EXPECT_TRUE(
        same_bits(packed.q().data(), dense.q().data(), static_cast<size_t>(dense.q().size())))
        << "case " << c;
    EXPECT_GT(packed.rows().packed_rows(), 0u) << "case " << c;
    if (c == 1) {  // past the block limit: the later rows are doubles
      EXPECT_GT(packed.rows().distinct_blocks(), SimilarityRows::kMaxBlocks - ManyBlocks::kUnique);
      EXPECT_LE(packed.rows().distinct_blocks(), SimilarityRows::kMaxBlocks);
      EXPECT_GT(packed.rows().cached_rows(), packed.rows().packed_rows());
    } else if (c == 0) {  // a large grid: every row packs
      EXPECT_EQ(packed.rows().cached_rows(), packed.rows().packed_rows());
    }
  }
}

TEST(SharedSimilarityFactory, OneInstancePerNameAndParameters) {
  int made = 0;
  const SimilarityFactory inner =
      [&made](const std::string& name, const std::string& params) -> std::shared_ptr<Similarity> {
    if (name == "bad") fail(ErrorCode::UnknownName, "unknown similarity 'bad'");
    ++made;
    (void)params;
    return std::make_shared<xsq_test::InverseDistance>();
  };
  const SimilarityFactory shared = shared_similarity_factory(inner);
  const auto a = shared("inverse_distance", "");
  EXPECT_EQ(shared("inverse_distance", ""), a);
  EXPECT_NE(shared("inverse_distance", "p=1"), a);
  EXPECT_NE(shared("gaussian", ""), a);
  EXPECT_EQ(made, 3);
  EXPECT_THROW(shared("bad", ""), Error);
  EXPECT_THROW(shared("bad", ""), Error);  // an error is not remembered as an instance
  EXPECT_EQ(made, 3);
}

}  // namespace
