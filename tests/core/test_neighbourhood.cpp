// Exact similarity neighbourhoods (docs/algorithms.md invariant 3, 3): the grid radius
// search, the sorted neighbourhood lists, index == brute force on every pair of scenario 3, the
// cache and its budget, value checks, and QSLearning's dense rows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "test_agents_doubles.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/rng.hpp"

using namespace xsq;
using xsq_test::Gaussian;
using xsq_test::InverseDistance;

namespace {

Matrix column(std::initializer_list<double> v) {
  Matrix m(static_cast<Eigen::Index>(v.size()), 1);
  Eigen::Index i = 0;
  for (const double x : v) m(i++, 0) = x;
  return m;
}

std::vector<int32_t> absolute(const NeighbourList& l) {
  std::vector<int32_t> out;
  for (size_t i = 0; i < l.size; ++i) out.push_back(l.id(i));
  return out;
}

size_t prefix(const NeighbourList& l, double level) {
  size_t n = 0;
  while (n < l.size && l.sims[n] >= level) ++n;
  return n;
}

std::vector<int32_t> brute_ball(const Matrix& x, int32_t row, double r) {
  std::vector<int32_t> out;
  for (int32_t u = 0; u < x.rows(); ++u)
    if (euclidean_distance(x.row(u).data(), x.row(row).data(), static_cast<size_t>(x.cols())) <= r)
      out.push_back(u);
  return out;
}

// Index and brute force agree on every pair at `level`: same ids, bit-identical similarities.
void expect_index_equals_brute(const Matrix& xs, const Matrix& ms,
                               std::shared_ptr<const Similarity> f, double level,
                               bool expect_fewer_evaluations, size_t* total_neighbours = nullptr) {
  PairNeighbourhoods index(xs, ms, f, NeighbourMode::Index, level, size_t{1} << 30);
  PairNeighbourhoods brute(xs, ms, f, NeighbourMode::Brute, level, 0);
  ASSERT_TRUE(index.uses_radius());
  std::vector<int32_t> bi;
  std::vector<double> bs;
  size_t total = 0;
  const int32_t pairs = index.num_states() * index.num_actions();
  for (int32_t p = 0; p < pairs; ++p) {
    const NeighbourList got = index.get(p, level);
    brute.scan(p, level, bi, bs);
    ASSERT_EQ(got.size, bi.size()) << "pair " << p;
    for (size_t i = 0; i < got.size; ++i) {
      ASSERT_EQ(got.id(i), bi[i]) << "pair " << p << " entry " << i;
      ASSERT_EQ(got.sims[i], bs[i]) << "pair " << p << " entry " << i;  // bit for bit
    }
    total += got.size;
  }
  EXPECT_EQ(index.cached_pairs(), static_cast<size_t>(pairs));
  // The radius search evaluates far fewer pairs than the scan.
  if (expect_fewer_evaluations) {
    EXPECT_LT(index.evaluations() * 4, brute.evaluations());
  }
  if (total_neighbours != nullptr) *total_neighbours = total;
}

}  // namespace

TEST(Neighbourhood, EuclideanDistance) {
  const double a[2] = {0.0, 0.0}, b[2] = {3.0, 4.0};
  EXPECT_EQ(euclidean_distance(a, b, 2), 5.0);
  EXPECT_EQ(euclidean_distance(a, a, 2), 0.0);
  EXPECT_EQ(euclidean_distance(a, b, 0), 0.0);
}

TEST(Neighbourhood, ModeNames) {
  EXPECT_EQ(parse_neighbour_mode("index", "neighbours.mode"), NeighbourMode::Index);
  EXPECT_EQ(parse_neighbour_mode("brute", "neighbours.mode"), NeighbourMode::Brute);
  try {
    parse_neighbour_mode("kdtree", "neighbours.mode");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("neighbours.mode"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("kdtree"), std::string::npos);
  }
}

TEST(StateGrid, QueriesContainTheExactBallInAnyDimension) {
  Rng rng(3);
  for (const int d : {1, 2, 3, 5}) {
    Matrix x(300, d);
    for (int i = 0; i < 300; ++i)
      for (int j = 0; j < d; ++j) x(i, j) = j == 1 ? 0.25 : std::floor(rng.uniform() * 40) / 40;
    x.row(7) = x.row(8);  // a duplicate
    for (const double cell : {0.05, 0.3, 1e-12, 5.0}) {
      StateGrid grid(x, cell);
      // Shared features, cells raised to hold about 4 rows: the same rows (PairNeighbourhoods').
      const StateGrid coarse(std::make_shared<const Matrix>(x), cell, 4.0);
      for (const double r : {0.0, 1e-3, 0.05, 0.3, 2.0}) {
        for (int32_t row = 0; row < 300; row += 13) {
          std::vector<int32_t> got, got_coarse;
          grid.query(row, r, got);
          coarse.query(row, r, got_coarse);
          std::sort(got.begin(), got.end());
          std::sort(got_coarse.begin(), got_coarse.end());
          EXPECT_EQ(got_coarse, got) << "d=" << d << " cell=" << cell << " r=" << r;
          EXPECT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end());
          const std::vector<int32_t> want = brute_ball(x, row, r);
          EXPECT_TRUE(std::includes(got.begin(), got.end(), want.begin(), want.end()))
              << "d=" << d << " cell=" << cell << " r=" << r << " row=" << row;
          // Extra rows only within the documented slack.
          EXPECT_EQ(got, brute_ball(x, row, r * (1 + 1e-9) + 1e-12)) << "d=" << d << " r=" << r;
        }
      }
      std::vector<int32_t> all;
      grid.query(0, std::numeric_limits<double>::infinity(), all);
      EXPECT_EQ(all.size(), 300u);
    }
  }
}

TEST(StateGrid, DegenerateFeatures) {
  Matrix same = Matrix::Constant(5, 2, 0.5);
  StateGrid g(same, 0.1);
  std::vector<int32_t> out;
  g.query(2, 0.0, out);
  EXPECT_EQ(out.size(), 5u);  // identical features are all at distance 0
  EXPECT_THROW(StateGrid(std::shared_ptr<const Matrix>(), 0.1), Error);
  Matrix empty_cols(4, 0);
  StateGrid g0(empty_cols, 0.1);
  out.clear();
  g0.query(1, 0.0, out);
  EXPECT_EQ(out.size(), 4u);
}

TEST(Neighbourhood, HandExampleIsSortedWithTiesByPairId) {
  // States at x = 0, 1, 3 and actions at m = 0, 1; f = 1 / (dx + dm + 1).
  // From (0,0) = pair 0: (0,1) = pair 1: 1/2; (1,0) = pair 2: 1/2; (1,1): 1/3; (2,0): 1/4;
  // (2,1): 1/5.
  const Matrix xs = column({0.0, 1.0, 3.0});
  const Matrix ms = column({0.0, 1.0});
  auto f = std::make_shared<InverseDistance>();
  for (const auto mode : {NeighbourMode::Index, NeighbourMode::Brute}) {
    PairNeighbourhoods n(xs, ms, f, mode, 0.1, 1 << 20);
    const NeighbourList all = n.get(0, 0.1);
    ASSERT_EQ(all.size, 5u);
    const int32_t ids[5] = {1, 2, 3, 4, 5};
    const double sims[5] = {0.5, 0.5, 1.0 / 3.0, 0.25, 0.2};
    for (size_t i = 0; i < 5; ++i) {
      EXPECT_EQ(all.id(i), ids[i]);
      EXPECT_DOUBLE_EQ(all.sims[i], sims[i]);
    }
    // A list may cover a lower level than asked (the cached one at 0.1 here): a step walks the
    // prefix at or above its threshold.
    const NeighbourList some = n.get(0, 0.3);
    EXPECT_EQ(some.size, mode == NeighbourMode::Index ? 5u : 3u);
    EXPECT_EQ(prefix(some, 0.3), 3u);
    EXPECT_EQ(some.id(2), 3);
    // From (1,1) = pair 3: (0,1) = 1 and (1,0) = 2 at 1/2; (0,0) = 0 and (2,1) = 5 at 1/3;
    // (2,0) = 4 at 1/4.
    const NeighbourList mid = n.get(3, 0.3);
    ASSERT_EQ(prefix(mid, 0.3), 4u);
    EXPECT_EQ(mid.id(0), 1);  // 1/2, ties by lower id
    EXPECT_EQ(mid.id(1), 2);
    EXPECT_EQ(mid.id(2), 0);  // 1/3
    EXPECT_EQ(mid.id(3), 5);  // 1/3
    EXPECT_EQ(prefix(n.get(0, 0.6), 0.6), 0u);
  }
}

TEST(Neighbourhood, IndexEqualsBruteOnScenario3InverseDistance) {
  const GridWorld w = GridWorld::scenario(3);
  size_t total = 0;
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            std::make_shared<InverseDistance>(), 0.8, true, &total);
  EXPECT_GT(total, 0u);
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            std::make_shared<InverseDistance>(), 0.45, false);
}

TEST(Neighbourhood, IndexEqualsBruteOnScenario3Gaussian) {
  const GridWorld w = GridWorld::scenario(3);
  size_t total = 0;
  // sigma_s = 0.1 state units (about 2 fine cells), sigma_a = 1 fine cell.
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            std::make_shared<Gaussian>(0.1, 1.0), 0.5, true, &total);
  EXPECT_GT(total, 0u);
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            std::make_shared<Gaussian>(0.1, 1.0), 0.05, false);
}

TEST(Neighbourhood, IndexEqualsBruteThroughThePlugins) {
  PluginRegistry* reg = xsq_test::built_plugins();
  if (reg == nullptr) GTEST_SKIP() << "the shipped plugins are not built in " XSQ_TEST_PLUGIN_DIR;
  const GridWorld w = GridWorld::scenario(3);
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            reg->create("inverse_distance", ""), 0.8, true);
  expect_index_equals_brute(w.state_features(), w.action_features(),
                            reg->create("gaussian", "sigma_s=0.1;sigma_a=1"), 0.5, true);
}

TEST(Neighbourhood, WithoutARadiusTheIndexScans) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<InverseDistance>(false);
  PairNeighbourhoods n(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.6,
                       1 << 20);
  EXPECT_FALSE(n.uses_radius());
  std::vector<int32_t> si, ii;
  std::vector<double> ss, is;
  for (int32_t p = 0; p < n.num_states() * n.num_actions(); p += 7) {
    n.scan(p, 0.6, si, ss);
    n.search(p, 0.6, ii, is);
    EXPECT_EQ(si, ii);
    EXPECT_EQ(ss, is);
  }
  // One batch call per search, each over every pair.
  const int64_t before = f->calls;
  n.search(3, 0.6, ii, is);
  EXPECT_EQ(f->calls, before + 1);
}

TEST(Neighbourhood, CacheServesHigherLevelsAndRecomputesLowerOnes) {
  const GridWorld w = GridWorld::scenario(2);
  auto f = std::make_shared<InverseDistance>();
  PairNeighbourhoods n(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.5,
                       1 << 20);
  const NeighbourList a = n.get(40, 0.7);
  const size_t size07 = a.size;
  const int32_t* first = a.offsets;
  EXPECT_EQ(n.cached_pairs(), 1u);
  const NeighbourList b = n.get(40, 0.9);  // cached list, walked to its 0.9 prefix by the agent
  EXPECT_EQ(b.offsets, first);
  EXPECT_EQ(b.size, size07);
  const uint64_t evals = n.evaluations();
  n.get(40, 0.8);
  EXPECT_EQ(n.evaluations(), evals);        // no new evaluation
  const NeighbourList c = n.get(40, 0.55);  // below the cached level: recomputed
  EXPECT_GT(c.size, size07);
  EXPECT_GT(n.evaluations(), evals);
  EXPECT_EQ(n.cached_pairs(), 1u);
  std::vector<int32_t> ids;
  std::vector<double> sims;
  n.scan(40, 0.55, ids, sims);
  EXPECT_EQ(absolute(c), ids);
}

TEST(Neighbourhood, BudgetBoundsTheCacheButNotTheResults) {
  const GridWorld w = GridWorld::scenario(3);
  auto f = std::make_shared<InverseDistance>();
  const size_t budget = 20000;  // bytes: room for about 1,666 entries
  PairNeighbourhoods small(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.8,
                           budget);
  PairNeighbourhoods none(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.8, 0);
  small.build_all(0.8);
  EXPECT_GT(small.cached_pairs(), 0u);
  EXPECT_LT(small.cached_pairs(), static_cast<size_t>(small.num_states() * small.num_actions()));
  EXPECT_LE(small.cached_entries() * 12, budget);
  std::vector<int32_t> ids;
  std::vector<double> sims;
  for (int32_t p = 0; p < small.num_states() * small.num_actions(); p += 5) {
    const NeighbourList a = small.get(p, 0.8);
    small.scan(p, 0.8, ids, sims);
    ASSERT_EQ(absolute(a), ids);
    const NeighbourList b = none.get(p, 0.8);
    ASSERT_EQ(std::vector<double>(b.sims, b.sims + b.size), sims);
  }
  EXPECT_EQ(none.cached_pairs(), 0u);
}

TEST(Neighbourhood, NonFiniteSimilarityIsNumericAndLeavesTheCacheAlone) {
  // States at x = 0..4; NaN for any pair whose other state has x >= 3.
  const Matrix xs = column({0, 1, 2, 3, 4});
  const Matrix ms = column({0});
  auto f = std::make_shared<xsq_test::NanFrom>(3.0);
  PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.2, 1 << 20);
  EXPECT_EQ(n.get(0, 0.6).size, 0u);  // radius 2/3: state 0 only (one action), no NaN seen
  EXPECT_EQ(n.cached_pairs(), 1u);
  try {
    n.get(2, 0.2);  // radius 4: meets state 3
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Numeric);
    const std::string m = e.what();
    EXPECT_NE(m.find("test_nan"), std::string::npos) << m;
    EXPECT_NE(m.find("nan"), std::string::npos) << m;
    EXPECT_NE(m.find("(state 2, action 0)"), std::string::npos) << m;
    EXPECT_NE(m.find("(state 3, action 0)"), std::string::npos) << m;
  }
  EXPECT_EQ(n.cached_pairs(), 1u);
  EXPECT_EQ(n.cached_entries(), 0u);
  PairNeighbourhoods brute(xs, ms, f, NeighbourMode::Brute, 0.2, 0);
  EXPECT_THROW(brute.get(0, 0.6), Error);  // the scan meets every pair
}

TEST(SimilarityRows, DenseRowsMatchTheScanAndRespectTheBudget) {
  const GridWorld w = GridWorld::scenario(1);
  auto f = std::make_shared<InverseDistance>();
  const size_t pairs = static_cast<size_t>(w.num_states() * w.num_actions());
  SimilarityRows cached(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                        3 * pairs * sizeof(double));
  SimilarityRows brute(w.state_features(), w.action_features(), f, NeighbourMode::Brute, 0);
  PairNeighbourhoods scan(w.state_features(), w.action_features(), f, NeighbourMode::Brute, 0.0, 0);
  std::vector<int32_t> ids;
  std::vector<double> sims;
  for (int32_t p = 0; p < static_cast<int32_t>(pairs); p += 11) {
    const std::vector<double> a(cached.get(p), cached.get(p) + pairs);
    const std::vector<double> b(brute.get(p), brute.get(p) + pairs);
    EXPECT_EQ(a, b);
    EXPECT_EQ(a[static_cast<size_t>(p)], 1.0);
    scan.scan(p, 0.0, ids, sims);  // every other pair, sorted
    ASSERT_EQ(ids.size(), pairs - 1);
    for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(a[static_cast<size_t>(ids[i])], sims[i]);
  }
  EXPECT_EQ(cached.cached_rows(), 3u);
}

TEST(Neighbourhood, SizesOfXsqOnTheScenarios) {
  // The paper's settings: inverse distance, lowest reachable threshold 0.8 (docs/protocol.md).
  // With 8 moves any two actions differ by >= 1 > 1/0.8 - 1 = 0.25, so every neighbour has the
  // same action, and its state lies within 0.25 state units (5.25 fine cells in scenario 3).
  PluginRegistry* reg = xsq_test::built_plugins();
  for (int k = 1; k <= 3; ++k) {
    const GridWorld w = GridWorld::scenario(k);
    std::shared_ptr<const Similarity> f =
        reg != nullptr ? std::shared_ptr<const Similarity>(reg->create("inverse_distance", ""))
                       : std::make_shared<InverseDistance>();
    PairNeighbourhoods n(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.8,
                         size_t{1} << 30);
    const int32_t na = n.num_actions();
    size_t total = 0, max = 0;
    for (int32_t p = 0; p < n.num_states() * na; ++p) {
      const NeighbourList l = n.get(p, 0.8);
      total += l.size;
      max = std::max(max, l.size);
      for (size_t i = 0; i < l.size; ++i) {
        ASSERT_EQ(l.id(i) % na, p % na);
        const double d = euclidean_distance(w.state_features().row(l.id(i) / na).data(),
                                            w.state_features().row(p / na).data(), 2);
        ASSERT_LE(d, 0.25 + 1e-12);
      }
    }
    const double mean = static_cast<double>(total) / (n.num_states() * na);
    std::cout << "[ sizes    ] scenario " << k << " (" << f->name() << ", delta 0.8): mean " << mean
              << ", max " << max << ", cache " << n.memory_bytes() << " bytes\n";
    RecordProperty("scenario" + std::to_string(k) + "_mean", std::to_string(mean));
    RecordProperty("scenario" + std::to_string(k) + "_max", std::to_string(max));
    EXPECT_GT(mean, 0.0);
  }
}

TEST(Neighbourhood, RegularMapsShareTheirListsAndStayExact) {
  // An open 20 x 20 map with `cells` features: feature differences are exact, so interior pairs of
  // one action have the same relative neighbourhood, stored once.
  std::string text;
  for (int r = 0; r < 20; ++r)
    text += std::string(r == 0 ? "S" : ".") + std::string(18, '.') + (r == 19 ? "G" : ".") + "\n";
  GridOptions o;
  o.features = StateFeatures::Cells;
  const GridWorld w(GridMap::parse(text), o);
  auto f = std::make_shared<InverseDistance>();
  size_t total = 0;
  expect_index_equals_brute(w.state_features(), w.action_features(), f, 0.3, true, &total);
  PairNeighbourhoods n(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.3,
                       size_t{1} << 30);
  n.build_all(0.3);
  EXPECT_EQ(n.cached_pairs(), 400u * 8u);
  EXPECT_LT(n.distinct_lists() * 4, n.cached_pairs());
  EXPECT_LT(n.cached_entries() * 4, total);
  std::cout << "[ sharing  ] 20 x 20 cells, delta 0.3: " << n.cached_pairs() << " pairs, "
            << n.distinct_lists() << " distinct lists, " << total << " neighbours, "
            << n.cached_entries() << " stored\n";
}
