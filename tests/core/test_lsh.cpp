// Approximate neighbourhoods (neighbours.index = lsh, neighbourhood.hpp): every list is the exact
// index's list minus the pairs of missed states (the same values in the same order), the recall
// measured at construction meets its promise for the default parameters, a parameter set too weak
// for min_recall is refused with a message naming the key, the recall and the limit, the same
// seed gives the same lists, and with enough tables the recall is 1 and XSQ trains the exact
// index's Q-table bit for bit. The per-state queries (lazy builds) and the join (eager builds)
// find the same candidates, lists, recall and Q-tables, and a state index is read-only (queried
// from several threads, each with its own scratch).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_neighbourhood_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/training.hpp"
#include "xsq/experiment/experiment.hpp"

using namespace xsq;
using xsq_test::Gaussian;
using xsq_test::InverseDistance;

using xsq::test::expect_same_trained_q;
using xsq::test::invalid_argument_of;
using xsq::test::neighbourhoods_of;
using xsq::test::recall_over_all_pairs;
using xsq::test::xsq_config;

namespace {

// n states uniform in [0, 1)^d (seed 5), two actions on a line.
Matrix random_states(int64_t n, int64_t d) {
  Matrix x(n, d);
  Rng rng(5);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t j = 0; j < d; ++j) x(i, j) = rng.uniform();
  return x;
}

Matrix two_actions() {
  Matrix m(2, 1);
  m << 0.0, 1.0;
  return m;
}

// "gauss": the test doubles' Gaussian with sigma_s = sigma (sigma_a = 1); the other names are
// test_factory()'s.
SimilarityFactory factory(double sigma) {
  return
      [sigma](const std::string& name, const std::string& params) -> std::shared_ptr<Similarity> {
        if (name == "gauss") return std::make_shared<Gaussian>(sigma, 1.0);
        return xsq_test::test_factory()(name, params);
      };
}

// The base map with fine (integer) state features, where a Gaussian of sigma_s 1 spans a ball of
// about 9 cells.
GridWorld fine_grid() {
  GridOptions o;
  o.features = StateFeatures::Fine;
  return GridWorld(GridMap::parse(builtin_base_map()), o);
}

// XSQ trained on `w` with `c` for 20000 steps (seed 11, no evaluation).
std::unique_ptr<Agent> trained(GridWorld& w, const Config& c) {
  auto a = make_agent("xsq", w, c, factory(1.0));
  TrainOptions t;
  t.steps = 20000;
  t.eval_every = 0;
  t.seed = 11;
  train(*a, w, t);
  return a;
}

}  // namespace

TEST(NeighbourLsh, IndexName) {
  EXPECT_EQ(parse_neighbour_index("lsh", "neighbours.index"), NeighbourIndex::Lsh);
}

TEST(NeighbourLsh, DefaultParametersMeetTheirRecallPromise) {
  for (const int64_t d : {2, 6}) {
    const Matrix xs = random_states(3000, d);
    const Matrix ms = two_actions();
    auto f = std::make_shared<Gaussian>(d == 2 ? 0.02 : 0.2, 1.0);
    const double level = 0.3;
    PairNeighbourhoods exact(xs, ms, f, NeighbourMode::Index, level, size_t{1} << 30);
    PairNeighbourhoods lsh(xs, ms, f, NeighbourMode::Index, level, size_t{1} << 30,
                           NeighbourIndex::Lsh);
    ASSERT_TRUE(lsh.lsh());
    EXPECT_GE(lsh.lsh_recall(), 0.99) << lsh.lsh_note();
    EXPECT_LE(lsh.lsh_recall(), 1.0);
    EXPECT_NE(lsh.lsh_note().find("recall"), std::string::npos) << lsh.lsh_note();
    const double all = recall_over_all_pairs(lsh, exact, level);
    EXPECT_GE(all, 0.99) << "d = " << d << ": " << lsh.lsh_note();
    // The lists have entries to find (the test means something).
    EXPECT_GT(exact.get(0, level).size + exact.get(7, level).size, 0u);
    // Lists at a higher level are prefixes too.
    recall_over_all_pairs(lsh, exact, 0.8);
  }
}

TEST(NeighbourLsh, AParameterSetTooWeakForMinRecallIsRefused) {
  const Matrix xs = random_states(3000, 6);
  const Matrix ms = two_actions();
  auto f = std::make_shared<Gaussian>(0.2, 1.0);
  LshParams weak;
  weak.tables = 1;
  weak.projections = 12;
  weak.width = 1.0;
  const std::string m = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30, NeighbourIndex::Lsh,
                         nullptr, weak);
  });
  EXPECT_NE(m.find("neighbours.index"), std::string::npos) << m;
  EXPECT_NE(m.find("measured recall 0."), std::string::npos) << m;
  EXPECT_NE(m.find("neighbours.lsh.min_recall = 0.99"), std::string::npos) << m;
  // min_recall = 0: accepted, the recall reported.
  weak.min_recall = 0.0;
  PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30, NeighbourIndex::Lsh,
                       nullptr, weak);
  EXPECT_LT(n.lsh_recall(), 0.99);
  EXPECT_GE(n.lsh_recall(), 0.0);
  PairNeighbourhoods exact(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30);
  EXPECT_LT(recall_over_all_pairs(n, exact, 0.3), 0.99);
  // Through the configuration, the same refusal.
  Config c = xsq_config("gauss", "lsh", 0.3);
  c.set("neighbours.lsh.tables", int64_t{1});
  c.set("neighbours.lsh.projections", int64_t{12});
  c.set("neighbours.lsh.width", 1.0);
  CallbackEnvironment env(
      xs, ms, 10, [](Rng&) { return 0; }, [](int32_t, int32_t, Rng&) { return StepResult{}; });
  const std::string m2 = invalid_argument_of([&] { make_agent("xsq", env, c, factory(0.2)); });
  EXPECT_NE(m2.find("neighbours.lsh.min_recall"), std::string::npos) << m2;
}

TEST(NeighbourLsh, TheSameSeedGivesTheSameLists) {
  const Matrix xs = random_states(2000, 5);
  const Matrix ms = two_actions();
  auto f = std::make_shared<Gaussian>(0.2, 1.0);
  LshParams p;
  p.tables = 3;  // few tables: lists with misses, so that the seed matters
  p.min_recall = 0.0;
  PairNeighbourhoods a(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30, NeighbourIndex::Lsh,
                       nullptr, p);
  PairNeighbourhoods b(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30, NeighbourIndex::Lsh,
                       nullptr, p);
  p.seed = 2;
  PairNeighbourhoods c(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30, NeighbourIndex::Lsh,
                       nullptr, p);
  EXPECT_EQ(a.lsh_recall(), b.lsh_recall());
  EXPECT_EQ(a.lsh_note(), b.lsh_note());
  bool differs = false;
  for (int32_t q = 0; q < 4000; ++q) {
    const NeighbourList x = a.get(q, 0.3);
    const std::vector<int32_t> xo(x.offsets, x.offsets + x.size);
    const std::vector<double> xv(x.sims, x.sims + x.size);
    const NeighbourList y = b.get(q, 0.3);
    ASSERT_EQ(std::vector<int32_t>(y.offsets, y.offsets + y.size), xo) << q;
    ASSERT_EQ(std::vector<double>(y.sims, y.sims + y.size), xv) << q;
    const NeighbourList z = c.get(q, 0.3);
    differs = differs || std::vector<int32_t>(z.offsets, z.offsets + z.size) != xo;
  }
  EXPECT_TRUE(differs) << "another seed, other hash tables";
}

TEST(NeighbourLsh, WithEnoughTablesXsqTrainsTheExactQTable) {
  GridWorld w = fine_grid();
  const auto run = [&](const std::string& index) {
    Config c = xsq_config("gauss", "lsh", 0.3);
    c.set("neighbours.index", index);
    c.set("neighbours.lsh.tables", int64_t{64});
    c.set("neighbours.lsh.projections", int64_t{2});
    c.set("neighbours.lsh.sample", int64_t{2000});
    c.set("neighbours.lsh.min_recall", 1.0);
    return trained(w, c);
  };
  auto exact = run("exact");
  auto lsh = run("lsh");
  const PairNeighbourhoods& n = neighbourhoods_of(*lsh);
  ASSERT_TRUE(n.lsh());
  EXPECT_EQ(n.lsh_recall(), 1.0) << n.lsh_note();
  // Neighbours in other states (not only the state's other actions).
  bool other_state = false;
  const int32_t mid = w.num_states() / 2;
  const NeighbourList l = neighbourhoods_of(*exact).get(mid * w.num_actions(), 0.3);
  for (size_t i = 0; i < l.size; ++i) other_state = other_state || l.id(i) / w.num_actions() != mid;
  EXPECT_TRUE(other_state);
  expect_same_trained_q(*exact, *lsh);
  // The parameters name the index and its keys; the memory note its recall.
  bool tables = false;
  for (const auto& [key, value] : lsh->parameters())
    tables = tables || (key == "neighbours.lsh.tables" && value == Value(int64_t{64}));
  EXPECT_TRUE(tables);
  const std::string note = agent_memory_note(*lsh, 0);
  EXPECT_NE(note.find("(lsh: 64 tables of 2 projections"), std::string::npos) << note;
  EXPECT_NE(note.find("recall 1 on 2000 sample pairs"), std::string::npos) << note;
}

TEST(NeighbourLsh, RefusedWithoutAFiniteRadiusBoundOrWithBadParameters) {
  const Matrix xs = random_states(50, 2);
  const Matrix ms = two_actions();
  const std::string m = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, std::make_shared<InverseDistance>(false), NeighbourMode::Index,
                         0.5, 1 << 20, NeighbourIndex::Lsh);
  });
  EXPECT_NE(m.find("'neighbours.index' = 'lsh'"), std::string::npos) << m;
  EXPECT_NE(m.find("no finite radius bound"), std::string::npos) << m;
  EXPECT_NE(m.find("similarity 'test_inverse_distance'"), std::string::npos) << m;
  EXPECT_NE(m.find("use neighbours.index = exact"), std::string::npos) << m;
  auto f = std::make_shared<InverseDistance>(true);
  LshParams p;
  p.sample = 0;
  const std::string s = invalid_argument_of([&] {
    PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.5, 1 << 20, NeighbourIndex::Lsh,
                         nullptr, p);
  });
  EXPECT_NE(s.find("neighbours.lsh.sample"), std::string::npos) << s;
  p.min_recall = 0.0;  // no measurement asked: accepted, no recall
  PairNeighbourhoods none(xs, ms, f, NeighbourMode::Index, 0.5, 1 << 20, NeighbourIndex::Lsh,
                          nullptr, p);
  EXPECT_EQ(none.lsh_recall(), -1.0);
  p = LshParams();
  p.tables = 0;
  EXPECT_NE(invalid_argument_of([&] {
              PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.5, 1 << 20,
                                   NeighbourIndex::Lsh, nullptr, p);
            }).find("neighbours.lsh.tables"),
            std::string::npos);
  // The keys' ranges, through the configuration.
  GridWorld w = GridWorld::scenario(2);
  for (const char* key : {"neighbours.lsh.tables", "neighbours.lsh.projections",
                          "neighbours.lsh.sample", "neighbours.lsh.seed"}) {
    Config c = xsq_config("test_inverse_distance", "lsh", 0.3);
    try {
      c.set(key, int64_t{-1});
      make_agent("xsq", w, c, xsq_test::test_factory());
      ADD_FAILURE() << key;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  // auto never picks lsh.
  Config c = xsq_config("test_inverse_distance", "lsh", 0.3);
  c.set("neighbours.index", std::string("auto"));
  EXPECT_FALSE(neighbourhoods_of(*make_agent("xsq", w, c, xsq_test::test_factory())).lsh());
}

TEST(NeighbourLsh, ParametersStartAtTheKeysDefaults) {
  const LshParams p, k = lsh_params_defaults();
  EXPECT_EQ(p.tables, k.tables);
  EXPECT_EQ(p.projections, k.projections);
  EXPECT_EQ(p.width, k.width);
  EXPECT_EQ(p.seed, k.seed);
  EXPECT_EQ(p.min_recall, k.min_recall);
  EXPECT_EQ(p.sample, k.sample);
}

TEST(NeighbourLsh, ALevelBelowTheLowestIsServedByTheExactSearch) {
  // The hashed pairs hold R(lowest); a search at a lower level (a larger radius) goes to the grid,
  // so its lists are the exact ones even with a single weak table that misses many pairs.
  const Matrix xs = random_states(1500, 5);
  const Matrix ms = two_actions();
  auto f = std::make_shared<Gaussian>(0.2, 1.0);
  LshParams weak;
  weak.tables = 1;
  weak.projections = 8;
  weak.width = 1.0;
  weak.min_recall = 0.0;
  PairNeighbourhoods lsh(xs, ms, f, NeighbourMode::Index, 0.5, size_t{1} << 30, NeighbourIndex::Lsh,
                         nullptr, weak);
  PairNeighbourhoods exact(xs, ms, f, NeighbourMode::Index, 0.5, size_t{1} << 30);
  ASSERT_LT(lsh.lsh_recall(), 0.9) << lsh.lsh_note();
  EXPECT_LT(recall_over_all_pairs(lsh, exact, 0.5), 0.9);  // at the lowest level: misses
  for (int32_t p = 0; p < 3000; p += 7) {
    std::vector<int32_t> ai, ei;
    std::vector<double> as, es;
    lsh.search(p, 0.3, ai, as);
    exact.search(p, 0.3, ei, es);
    ASSERT_EQ(ai, ei) << "pair " << p;
    ASSERT_EQ(as, es) << "pair " << p;
  }
}

TEST(NeighbourLsh, TheStateIndexRefusesARadiusBeyondItsOwn) {
  auto xs = std::make_shared<const Matrix>(random_states(200, 3));
  LshParams p;
  for (const bool join : {false, true}) {
    p.join = join;
    StateLsh index(xs, 0.1, p);
    EXPECT_EQ(index.join(), join);
    EXPECT_TRUE(index.covers(0.1));
    EXPECT_TRUE(index.covers(0.05));
    EXPECT_FALSE(index.covers(0.2));
    std::vector<int32_t> out;
    index.query(3, 0.1, out);
    EXPECT_NE(std::find(out.begin(), out.end(), 3), out.end()) << "the row itself";
    const size_t at_r = out.size();
    out.clear();
    index.query(3, 0.05, out);
    EXPECT_LE(out.size(), at_r);
    try {
      index.query(3, 0.2, out);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
      EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
    }
    for (const int32_t bad : {-1, 200}) {  // a row out of range is an error naming it
      try {
        index.query(bad, 0.1, out);
        ADD_FAILURE() << "no error for row " << bad;
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("row"), std::string::npos) << e.what();
      }
    }
  }
  p = LshParams();
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    try {
      StateLsh s(xs, bad, p);
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
    }
  }
}

namespace {
// Every pair's list at `level` of two neighbourhoods, bit for bit.
void expect_same_lists(PairNeighbourhoods& a, PairNeighbourhoods& b, double level,
                       const std::string& what) {
  const int32_t n = a.num_states() * a.num_actions();
  ASSERT_EQ(n, b.num_states() * b.num_actions()) << what;
  for (int32_t p = 0; p < n; ++p) {
    const NeighbourList x = a.get(p, level);
    const std::vector<int32_t> xo(x.offsets, x.offsets + x.size);
    const std::vector<double> xs(x.sims, x.sims + x.size);
    const NeighbourList y = b.get(p, level);
    ASSERT_EQ(std::vector<int32_t>(y.offsets, y.offsets + y.size), xo) << what << ", pair " << p;
    ASSERT_EQ(y.size, xs.size()) << what << ", pair " << p;
    ASSERT_EQ(std::memcmp(y.sims, xs.data(), xs.size() * sizeof(double)), 0)
        << what << ", pair " << p;
  }
}
}  // namespace

TEST(NeighbourLsh, QueriesAndTheJoinFindTheSameCandidatesAndLists) {
  // Few tables, so that both ways miss pairs (the same ones): sizes and dimensions where buckets
  // hold from a few rows to hundreds.
  struct Case {
    int64_t n, d;
    double sigma;
    int tables, projections;
  };
  for (const Case c : {Case{300, 2, 0.1, 2, 3}, Case{2000, 5, 0.2, 3, 4}, Case{1500, 8, 0.3, 4, 6},
                       Case{800, 16, 0.5, 2, 2}}) {
    const std::string what = "n " + std::to_string(c.n) + ", d " + std::to_string(c.d);
    const Matrix xs = random_states(c.n, c.d);
    const Matrix ms = two_actions();
    auto f = std::make_shared<Gaussian>(c.sigma, 1.0);
    LshParams p;
    p.tables = c.tables;
    p.projections = c.projections;
    p.min_recall = 0.0;
    p.sample = 300;
    PairNeighbourhoods lazy(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30,
                            NeighbourIndex::Lsh, nullptr, p);
    p.join = true;
    PairNeighbourhoods eager(xs, ms, f, NeighbourMode::Index, 0.3, size_t{1} << 30,
                             NeighbourIndex::Lsh, nullptr, p);
    ASSERT_FALSE(lazy.lsh_join()) << what;
    ASSERT_TRUE(eager.lsh_join()) << what;
    EXPECT_EQ(lazy.lsh_recall(), eager.lsh_recall()) << what;
    EXPECT_EQ(lazy.lsh_note(), eager.lsh_note()) << what;
    EXPECT_LT(lazy.lsh_recall(), 1.0) << what << ": the tables should miss pairs";
    EXPECT_GT(lazy.lsh_recall(), 0.0) << what;
    eager.build_all(0.3);
    expect_same_lists(lazy, eager, 0.3, what);
    // A level above the lowest (a smaller radius) filters the candidates the same way.
    for (int32_t pair = 0; pair < 2 * static_cast<int32_t>(c.n); pair += 3) {
      std::vector<int32_t> ai, ei;
      std::vector<double> as, es;
      lazy.search(pair, 0.6, ai, as);
      eager.search(pair, 0.6, ei, es);
      ASSERT_EQ(ai, ei) << what << ", pair " << pair;
      ASSERT_EQ(as, es) << what << ", pair " << pair;
    }
    // The state index itself: the same candidate set for every row, at its radius and below.
    auto shared = std::make_shared<const Matrix>(xs);
    const double r = f->radius(0.3);
    LshParams q = p;
    q.join = false;
    const StateLsh by_query(shared, r, q);
    q.join = true;
    const StateLsh by_join(shared, r, q);
    LshScratch scratch;
    size_t others = 0;
    for (int32_t row = 0; row < c.n; ++row)
      for (const double radius : {r, 0.5 * r}) {
        std::vector<int32_t> u, v;
        by_query.query(row, radius, u, scratch);
        by_join.query(row, radius, v);
        std::sort(u.begin(), u.end());
        std::sort(v.begin(), v.end());
        ASSERT_EQ(u, v) << what << ", row " << row << ", radius " << radius;
        ASSERT_EQ(std::adjacent_find(u.begin(), u.end()), u.end()) << "each row once";
        others += u.size() - 1;
      }
    EXPECT_GT(others, 0u) << what << ": candidates besides the rows themselves";
  }
}

TEST(NeighbourLsh, AStateIndexIsQueriedFromSeveralThreadsWithTheirOwnScratch) {
  auto xs = std::make_shared<const Matrix>(random_states(3000, 4));
  LshParams p;
  p.tables = 6;
  p.projections = 4;
  const StateLsh index(xs, 0.15, p);
  std::vector<std::vector<int32_t>> alone(3000);
  LshScratch scratch;
  for (int32_t row = 0; row < 3000; ++row) index.query(row, 0.15, alone[row], scratch);
  std::vector<std::vector<std::vector<int32_t>>> seen(2, std::vector<std::vector<int32_t>>(3000));
  std::vector<std::thread> threads;
  for (size_t t = 0; t < 2; ++t)
    threads.emplace_back([&, t] {
      LshScratch own;
      for (int32_t row = 0; row < 3000; ++row)
        index.query(t == 0 ? row : 2999 - row, 0.15, seen[t][t == 0 ? row : 2999 - row], own);
    });
  for (auto& th : threads) th.join();
  for (size_t t = 0; t < 2; ++t)
    for (int32_t row = 0; row < 3000; ++row) ASSERT_EQ(seen[t][row], alone[row]) << t << " " << row;
}

TEST(NeighbourLsh, LazyAndEagerBuildsTrainTheSameQTable) {
  GridWorld w = fine_grid();
  const auto run = [&](const std::string& build) {
    Config c = xsq_config("gauss", "lsh", 0.3);
    c.set("neighbours.build", build);
    c.set("neighbours.lsh.tables", int64_t{3});  // misses: the candidate sets must agree
    c.set("neighbours.lsh.projections", int64_t{3});
    c.set("neighbours.lsh.width", 2.0);
    c.set("neighbours.lsh.min_recall", 0.0);
    return trained(w, c);
  };
  auto lazy = run("lazy");
  auto eager = run("eager");
  const PairNeighbourhoods& nl = neighbourhoods_of(*lazy);
  const PairNeighbourhoods& ne = neighbourhoods_of(*eager);
  EXPECT_FALSE(nl.lsh_join());
  EXPECT_TRUE(ne.lsh_join());
  EXPECT_EQ(nl.lsh_recall(), ne.lsh_recall());
  EXPECT_LT(nl.lsh_recall(), 1.0) << nl.lsh_note();
  expect_same_trained_q(*lazy, *eager);
}
