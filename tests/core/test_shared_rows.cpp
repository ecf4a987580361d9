// QS-Learning's table of similarity rows is shared by the agents of one similarity instance and
// features (SimilarityRows), across threads, and the experiment's factory gives its runs one
// instance per name and parameters (shared_similarity_factory).
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "test_agents_doubles.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/similarity_agents.hpp"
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
  EXPECT_EQ(b.get(7), a.get(7));  // the same stored row, not a copy
  EXPECT_EQ(f->calls, calls);     // b computed nothing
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
