// MinHash candidates (neighbours.index = lsh with a similarity that declares a Jaccard bound,
// neighbourhood.hpp): the exact index's Jaccard prefilter gives the brute-force lists bit for bit;
// every hashed list is the exact list minus the pairs of missed states; the default parameters
// meet their recall promise on a fixed sample; a parameter set too weak for min_recall is refused
// naming the keys; the same seed gives the same lists; the per-state queries and the join agree;
// the automatic rows follow their formula; with enough tables XSQ trains the exact Q-table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_neighbourhood_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;

using xsq::test::expect_same_trained_q;
using xsq::test::invalid_argument_of;
using xsq::test::neighbourhoods_of;
using xsq::test::recall_over_all_pairs;

namespace {

// The Jaccard index of the states' non-zero sets (the jaccard plugin with parts=state), declaring
// J(delta) = delta; `declare` false hides the bound (the exact index then scans every pair).
class JaccardState final : public Similarity {
 public:
  explicit JaccardState(bool declare = true) : declare_(declare) {}
  std::string name() const override { return "test_jaccard_state"; }
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i)
      out[i] = nonzero_jaccard(p.state, p.state_len, batch[i].state, batch[i].state_len);
  }
  bool has_jaccard_bound() const override { return declare_; }
  double jaccard_bound(double delta) const override { return delta; }

 private:
  bool declare_;
};

// n states over d = 24 columns in 300 clusters: each cluster a random set of 6 columns, each state
// its cluster's set with every column swapped for a random one with chance 0.2 (seed 9), so that
// states of one cluster mostly have Jaccard indexes from 0.4 to 1 and others near 0.
Matrix clustered_sets(int64_t n) {
  const int64_t d = 24, clusters = 300, size = 6;
  Rng rng(9);
  std::vector<std::vector<int64_t>> sets(static_cast<size_t>(clusters));
  for (auto& s : sets)
    while (static_cast<int64_t>(s.size()) < size) {
      const auto c = static_cast<int64_t>(rng.bounded(d));
      if (std::find(s.begin(), s.end(), c) == s.end()) s.push_back(c);
    }
  Matrix x = Matrix::Zero(n, d);
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t c : sets[static_cast<size_t>(rng.bounded(clusters))]) {
      if (rng.uniform() < 0.2) c = static_cast<int64_t>(rng.bounded(d));
      x(i, c) = 1.0;
    }
  }
  x.row(0).setZero();  // two empty sets: Jaccard 1 between them
  x.row(1).setZero();
  return x;
}

Matrix two_actions() {
  Matrix m(2, 1);
  m << 0.0, 1.0;
  return m;
}

std::vector<int32_t> ids_of(const NeighbourList& l) {
  std::vector<int32_t> v;
  for (size_t i = 0; i < l.size; ++i) v.push_back(l.id(i));
  return v;
}

// The entries of `l` with a similarity >= level (a list is sorted by descending similarity).
std::vector<std::pair<int32_t, double>> prefix(const NeighbourList& l, double level) {
  std::vector<std::pair<int32_t, double>> v;
  for (size_t i = 0; i < l.size && l.sims[i] >= level; ++i) v.emplace_back(l.id(i), l.sims[i]);
  return v;
}

constexpr size_t kBig = size_t{1} << 30;

TEST(NeighbourMinHash, TheExactJaccardPrefilterGivesTheBruteForceLists) {
  const Matrix xs = clustered_sets(400);
  const Matrix ms = two_actions();
  auto f = std::make_shared<JaccardState>();
  PairNeighbourhoods index(xs, ms, f, NeighbourMode::Index, 0.4, kBig);
  PairNeighbourhoods brute(xs, ms, f, NeighbourMode::Brute, 0.4, kBig);
  EXPECT_TRUE(index.uses_jaccard());
  EXPECT_FALSE(index.uses_radius());
  size_t entries = 0;
  for (int32_t p = 0; p < 800; ++p) {
    for (const double level : {0.4, 0.75}) {
      // A cached list built at a lower level serves this one by its prefix with f >= level.
      const std::vector<std::pair<int32_t, double>> a = prefix(index.get(p, level), level);
      const std::vector<std::pair<int32_t, double>> b = prefix(brute.get(p, level), level);
      ASSERT_EQ(a.size(), b.size()) << "pair " << p << " level " << level;
      for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].first, b[i].first) << "pair " << p << " entry " << i;
        ASSERT_EQ(std::memcmp(&a[i].second, &b[i].second, sizeof(double)), 0) << "pair " << p;
      }
      entries += a.size();
    }
  }
  EXPECT_GT(entries, 800u * 3u);  // other states' pairs, not only the state's other action
  // The two empty sets are each other's neighbours (Jaccard 1).
  const std::vector<int32_t> empty = ids_of(brute.get(0, 0.99));
  EXPECT_NE(std::find(empty.begin(), empty.end(), 2), empty.end());
}

TEST(NeighbourMinHash, BruteModeSearchesScan) {
  // search() of a brute-force object has no sets to read: it scans (the same lists).
  const Matrix xs = clustered_sets(100);
  PairNeighbourhoods brute(xs, two_actions(), std::make_shared<JaccardState>(),
                           NeighbourMode::Brute, 0.4, kBig);
  EXPECT_FALSE(brute.uses_jaccard());
  std::vector<int32_t> a, b;
  std::vector<double> sa, sb;
  brute.search(7, 0.4, a, sa);
  brute.scan(7, 0.4, b, sb);
  EXPECT_EQ(a, b);
  EXPECT_EQ(sa, sb);
}

TEST(NeighbourMinHash, BitSetsGiveTheJaccardIndexOfTheFeatures) {
  // 130 columns (three words a row), a few non-zero entries each, negative and tiny ones too.
  Matrix x = Matrix::Zero(60, 130);
  Rng rng(4);
  for (Eigen::Index i = 2; i < x.rows(); ++i)
    for (int k = 0; k < 12; ++k)
      x(i, static_cast<Eigen::Index>(rng.bounded(130))) = k % 3 == 0 ? -1e-300 : rng.uniform() + 1;
  const NonzeroSets sets(x);
  EXPECT_EQ(sets.words(), 3u);
  for (int32_t u = 0; u < 60; ++u)
    for (int32_t v = 0; v < 60; ++v) {
      const double want = nonzero_jaccard(x.row(u).data(), 130, x.row(v).data(), 130);
      const double got = sets.jaccard(u, v);
      ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0) << u << " " << v << ": " << got;
    }
  EXPECT_EQ(sets.jaccard(0, 1), 1.0);  // two empty sets
  EXPECT_EQ(sets.jaccard(0, 5), 0.0);
}

TEST(NeighbourMinHash, DefaultParametersMeetTheirRecallPromise) {
  const Matrix xs = clustered_sets(3000);
  const Matrix ms = two_actions();
  auto f = std::make_shared<JaccardState>();
  const double level = 0.4;
  PairNeighbourhoods exact(xs, ms, f, NeighbourMode::Index, level, kBig);
  PairNeighbourhoods lsh(xs, ms, f, NeighbourMode::Index, level, kBig, NeighbourIndex::Lsh);
  ASSERT_TRUE(lsh.lsh());
  EXPECT_TRUE(lsh.uses_jaccard());
  // 40 tables at J >= 0.4 - 1e-9 ... here the bound is exactly 0.4: r = 2 (1 - (1 - 0.16)^40 =
  // 0.9990; r = 3: 1 - (1 - 0.064)^40 = 0.929).
  EXPECT_NE(lsh.lsh_note().find("lsh: minhash, 40 tables of 2 values (Jaccard >= 0.4)"),
            std::string::npos)
      << lsh.lsh_note();
  EXPECT_GE(lsh.lsh_recall(), 0.99) << lsh.lsh_note();
  const double all = recall_over_all_pairs(lsh, exact, level);
  EXPECT_GE(all, 0.99) << lsh.lsh_note();
  EXPECT_LT(all, 1.0 + 1e-12);
  // At a higher level the lists are sub-lists too.
  recall_over_all_pairs(lsh, exact, 0.8);
}

TEST(NeighbourMinHash, AutomaticRowsFollowTheirFormula) {
  // The largest r <= 16 with 1 - (1 - J^r)^L >= 0.995, at least 1 (hand-computed).
  EXPECT_EQ(minhash_rows(40, 0.5), 3);   // r = 3: 0.99521; r = 4: 0.9244
  EXPECT_EQ(minhash_rows(40, 0.4), 2);   // r = 2: 0.99906; r = 3: 0.9290
  EXPECT_EQ(minhash_rows(10, 0.8), 3);   // r = 3: 0.99923; r = 4: 0.99485
  EXPECT_EQ(minhash_rows(40, 1.0), 16);  // identical sets always collide
  EXPECT_EQ(minhash_rows(40, 0.9), 16);  // r = 16: 1 - (1 - 0.1853)^40 = 0.99973
  EXPECT_EQ(minhash_rows(1, 0.5), 1);    // nothing meets the promise: at least 1
  EXPECT_EQ(minhash_rows(40, 0.0), 1);
}

TEST(NeighbourMinHash, AParameterSetTooWeakIsRefusedNamingTheKeys) {
  const Matrix xs = clustered_sets(3000);
  const Matrix ms = two_actions();
  auto f = std::make_shared<JaccardState>();
  LshParams p;
  p.tables = 2;
  p.rows = 6;
  const std::string m = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr,
                         p);
  });
  EXPECT_NE(m.find("is below neighbours.lsh.min_recall = 0.99"), std::string::npos) << m;
  EXPECT_NE(m.find("neighbours.lsh.rows"), std::string::npos) << m;
  p.min_recall = 0.0;  // accepted when asked
  PairNeighbourhoods weak(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr,
                          p);
  EXPECT_LT(weak.lsh_recall(), 0.99) << weak.lsh_note();
  EXPECT_NE(weak.lsh_note().find("2 tables of 6 values"), std::string::npos) << weak.lsh_note();
  p.rows = -1;
  EXPECT_NE(invalid_argument_of([&] {
              PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh,
                                   nullptr, p);
            }).find("'neighbours.lsh.rows'"),
            std::string::npos);
}

TEST(NeighbourMinHash, FamiliesAreRefusedWithoutTheirBound) {
  const Matrix xs = clustered_sets(200);
  const Matrix ms = two_actions();
  LshParams p;
  p.family = LshFamily::MinHash;
  const std::string m = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, std::make_shared<xsq_test::Gaussian>(0.5, 1.0),
                         NeighbourMode::Index, 0.5, kBig, NeighbourIndex::Lsh, nullptr, p);
  });
  EXPECT_NE(m.find("neighbours.lsh.family = minhash"), std::string::npos) << m;
  EXPECT_NE(m.find("declares no Jaccard bound"), std::string::npos) << m;
  p.family = LshFamily::Projection;
  const std::string r = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, std::make_shared<JaccardState>(), NeighbourMode::Index, 0.5, kBig,
                         NeighbourIndex::Lsh, nullptr, p);
  });
  EXPECT_NE(r.find("no finite radius bound"), std::string::npos) << r;
  p.family = LshFamily::Auto;  // neither bound
  const std::string n = invalid_argument_of([&] {
    PairNeighbourhoods x(xs, ms, std::make_shared<JaccardState>(false), NeighbourMode::Index, 0.5,
                         kBig, NeighbourIndex::Lsh, nullptr, p);
  });
  EXPECT_NE(n.find("and no Jaccard bound"), std::string::npos) << n;
  EXPECT_EQ(parse_lsh_family("minhash", "neighbours.lsh.family"), LshFamily::MinHash);
  try {
    parse_lsh_family("simhash", "neighbours.lsh.family");
    ADD_FAILURE() << "simhash accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("neighbours.lsh.family"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("simhash"), std::string::npos) << e.what();
  }
}

TEST(NeighbourMinHash, SeedsQueriesAndTheJoinGiveTheirLists) {
  const Matrix xs = clustered_sets(2000);
  const Matrix ms = two_actions();
  auto f = std::make_shared<JaccardState>();
  LshParams q, j, other;
  q.tables = j.tables = other.tables = 12;
  q.min_recall = j.min_recall = other.min_recall = 0.0;
  j.join = true;
  other.seed = 2;
  PairNeighbourhoods a(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr, q);
  PairNeighbourhoods b(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr, q);
  PairNeighbourhoods c(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr, j);
  PairNeighbourhoods d(xs, ms, f, NeighbourMode::Index, 0.4, kBig, NeighbourIndex::Lsh, nullptr,
                       other);
  EXPECT_TRUE(c.lsh_join());
  EXPECT_EQ(a.lsh_recall(), c.lsh_recall());
  bool differs = false;
  for (int32_t p = 0; p < 4000; p += 3) {
    for (const double level : {0.4, 0.7}) {
      const std::vector<int32_t> x = ids_of(a.get(p, level));
      ASSERT_EQ(x, ids_of(b.get(p, level))) << "same seed, pair " << p;
      ASSERT_EQ(x, ids_of(c.get(p, level))) << "join against queries, pair " << p;
      differs = differs || x != ids_of(d.get(p, level));
    }
  }
  EXPECT_TRUE(differs) << "another seed, other hash functions";
}

TEST(NeighbourMinHash, WithEnoughTablesXsqTrainsTheExactQTable) {
  // The grid world's fine features (integer cell coordinates): a state's set is which of its two
  // coordinates are non-zero, so neighbourhoods are large; recall 1 makes the runs identical.
  GridOptions o;
  o.features = StateFeatures::Fine;
  GridWorld w(GridMap::parse(builtin_base_map()), o);
  const SimilarityFactory factory = [](const std::string&, const std::string&) {
    return std::make_shared<JaccardState>();
  };
  const auto run = [&](const std::string& index) {
    Config c;
    c.set("similarity", std::string("test_jaccard_state"));
    c.set("neighbours.index", index);
    c.set("xsq.delta", 0.6);
    c.set("xsq.threshold.steps", int64_t{5000});
    c.set("neighbours.lsh.tables", int64_t{48});
    c.set("neighbours.lsh.sample", int64_t{500});
    c.set("neighbours.lsh.min_recall", 1.0);
    auto a = make_agent("xsq", w, c, factory);
    TrainOptions t;
    t.steps = 6000;
    t.eval_every = 0;
    t.seed = 3;
    train(*a, w, t);
    return a;
  };
  auto exact = run("exact");
  auto lsh = run("lsh");
  const PairNeighbourhoods& n = neighbourhoods_of(*lsh);
  ASSERT_TRUE(n.lsh());
  EXPECT_EQ(n.lsh_recall(), 1.0) << n.lsh_note();
  expect_same_trained_q(*exact, *lsh);
  bool family = false;
  for (const auto& [key, value] : lsh->parameters())
    family = family || (key == "neighbours.lsh.family" && value == Value(std::string("auto")));
  EXPECT_TRUE(family);
}

}  // namespace
