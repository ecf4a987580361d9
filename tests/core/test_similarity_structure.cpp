// The similarity structure (docs/similarity.md, "Similarity structure") on MDPs whose score is
// known by construction: identical neighbours agree perfectly, neighbours with opposite optimal
// actions not at all; the neighbourhood sizes; the errors.
#include "xsq/core/similarity_structure.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/mdp_file.hpp"

namespace {
using namespace xsq;
using xsq::test::error_of;

// Four states (feature = id), two actions, one step to the terminal state 4: from 0 and 1
// action 0 pays `r0` and action 1 pays `r1`, from 2 and 3 the other way round when `mirrored`.
TabularMdp four(double r0, double r1, bool mirrored) {
  std::string t = "xsq-mdp 1\nstates 5 1\nactions 2 1\nmax_steps 5\n";
  for (int s = 0; s < 5; ++s) t += "state " + std::to_string(s) + " " + std::to_string(s) + "\n";
  t += "action 0 0\naction 1 1\nterminal 4\nstart 0 1\n";
  for (int s = 0; s < 4; ++s) {
    const bool swap = mirrored && s >= 2;
    t += "t " + std::to_string(s) + " 0 1 4 " + std::to_string(swap ? r1 : r0) + " 1\n";
    t += "t " + std::to_string(s) + " 1 1 4 " + std::to_string(swap ? r0 : r1) + " 1\n";
  }
  return parse_mdp(t, "four.mdp");
}

// f = 1 on the diagonal; `w` between the same action of states `a` and `b` (both ways); 0
// otherwise. Pair id = state * 2 + action (state feature 0 is the id, action feature 0 too).
std::shared_ptr<xsq_test::Table> linking(const std::vector<std::pair<int, int>>& links, double w) {
  std::vector<std::vector<double>> f(10, std::vector<double>(10, 0.0));
  for (int p = 0; p < 10; ++p) f[static_cast<size_t>(p)][static_cast<size_t>(p)] = 1.0;
  for (const auto& [a, b] : links)
    for (int act = 0; act < 2; ++act) {
      f[static_cast<size_t>(a * 2 + act)][static_cast<size_t>(b * 2 + act)] = w;
      f[static_cast<size_t>(b * 2 + act)][static_cast<size_t>(a * 2 + act)] = w;
    }
  return std::make_shared<xsq_test::Table>(2, f);
}

TEST(SimilarityStructure, IdenticalNeighboursAgreePerfectly) {
  // 0 ~ 1 and 2 ~ 3 have the same dynamics: the same Q* and the same optimal action.
  const TabularMdp m = four(1.0, 0.0, true);
  const SimilarityStructure r = similarity_structure(m, *linking({{0, 1}, {2, 3}}, 0.9), 0.5, 0.9);
  EXPECT_EQ(r.pairs, 8);
  EXPECT_EQ(r.value_range, 1.0);
  EXPECT_EQ(r.similar_pairs, 8);  // each pair has its one neighbour
  ASSERT_TRUE(r.value_gap.has_value());
  EXPECT_EQ(*r.value_gap, 0.0);
  EXPECT_EQ(r.similar_states, 4);  // (0,1), (1,0), (2,3), (3,2)
  ASSERT_TRUE(r.action_agreement.has_value());
  EXPECT_EQ(*r.action_agreement, 1.0);
  EXPECT_EQ(r.mean_neighbours, 1.0);
  EXPECT_EQ(r.min_neighbours, 1);
  EXPECT_EQ(r.max_neighbours, 1);
  EXPECT_EQ(r.isolated_pairs, 0);
}

TEST(SimilarityStructure, NeighboursWithOppositeOptimalActionsAgreeNever) {
  // 1 ~ 2 only: state 1's best action is 0 (Q* 1 vs 0), state 2's is 1.
  const TabularMdp m = four(1.0, 0.0, true);
  const SimilarityStructure r = similarity_structure(m, *linking({{1, 2}}, 0.7), 0.5, 0.9);
  EXPECT_EQ(r.similar_pairs, 4);  // (1,a) <-> (2,a), a = 0, 1
  // Every similar pair's values differ by the whole range: |1 - 0| / 1.
  EXPECT_EQ(*r.value_gap, 1.0);
  EXPECT_EQ(r.similar_states, 2);
  EXPECT_EQ(*r.action_agreement, 0.0);
  EXPECT_EQ(r.isolated_pairs, 4);  // states 0 and 3
  EXPECT_EQ(r.min_neighbours, 0);
  EXPECT_EQ(r.mean_neighbours, 0.5);
}

TEST(SimilarityStructure, AHalfwayMixIsWeightedBySimilarity) {
  // 0 ~ 1 at 0.9 (identical), 1 ~ 2 at 0.6 (opposite): gap = (4 x 0.6 x 1) / (4 x 0.9 + 4 x 0.6)
  // = 0.4; two of the four similar state pairs agree.
  const TabularMdp m = four(1.0, 0.0, true);
  std::vector<std::vector<double>> t(10, std::vector<double>(10, 0.0));
  for (int p = 0; p < 10; ++p) t[static_cast<size_t>(p)][static_cast<size_t>(p)] = 1.0;
  for (int act = 0; act < 2; ++act) {
    const auto a = static_cast<size_t>(act);
    t[0 + a][2 + a] = t[2 + a][0 + a] = 0.9;
    t[2 + a][4 + a] = t[4 + a][2 + a] = 0.6;
  }
  const SimilarityStructure r = similarity_structure(m, xsq_test::Table(2, t), 0.5, 0.9);
  EXPECT_NEAR(*r.value_gap, 0.4, 1e-15);
  EXPECT_EQ(r.similar_states, 4);
  EXPECT_EQ(*r.action_agreement, 0.5);
  // Above 0.7 only the identical pairs remain.
  const SimilarityStructure high = similarity_structure(m, xsq_test::Table(2, t), 0.7, 0.9);
  EXPECT_EQ(*high.value_gap, 0.0);
  EXPECT_EQ(*high.action_agreement, 1.0);
  // Above 0.95 none: no score.
  const SimilarityStructure none = similarity_structure(m, xsq_test::Table(2, t), 0.95, 0.9);
  EXPECT_FALSE(none.value_gap.has_value());
  EXPECT_FALSE(none.action_agreement.has_value());
  EXPECT_EQ(none.isolated_pairs, 8);
}

TEST(SimilarityStructure, Errors) {
  const TabularMdp m = four(1.0, 0.0, false);
  const auto f = linking({}, 0.0);
  EXPECT_EQ(error_of([&] { similarity_structure(m, *f, 0.0, 0.9); }, ErrorCode::OutOfRange),
            "similarity structure: threshold 0.000000 is outside (0, 1]");
  EXPECT_CONTAINS(error_of([&] { similarity_structure(m, *f, 0.5, 1.0); }, ErrorCode::OutOfRange),
                  "gamma");
  Matrix xs(1, 1), ms(1, 1);
  xs << 0;
  ms << 0;
  CallbackEnvironment cb(
      xs, ms, 5, [](Rng&) { return 0; },
      [](int32_t, int32_t, Rng&) {
        return StepResult{0, 0.0, true};
      });
  EXPECT_CONTAINS(
      error_of([&] { similarity_structure(cb, *f, 0.5, 0.9); }, ErrorCode::InvalidArgument),
      "no exact model");
}

TEST(SimilarityStructure, TheGridWorldIsSmoothUnderItsDefaultSimilarity) {
  // A real environment, as the runner's --characterise computes it: most similar pairs of the open
  // grid share their optimal action.
  const auto grid = make_environment("grid", Config());
  const SimilarityStructure r = similarity_structure(*grid, xsq_test::InverseDistance(), 0.5, 0.99);
  EXPECT_GT(r.similar_pairs, 0);
  EXPECT_GT(*r.action_agreement, 0.5);
  EXPECT_LT(*r.value_gap, 0.5);
}

}  // namespace
