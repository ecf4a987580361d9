// Stencil neighbourhoods (neighbours.index, neighbourhood.hpp): on a lattice with a
// translation-invariant similarity one template serves the interior states, the border states keep
// lists; the lists and the trained Q-tables are those of the exact index bit for bit (the grid
// world at cell sizes 1-4, a discretised control task), a similarity that depends on absolute
// position falls back to lists (auto) or is refused (stencil), and so is an environment without a
// lattice.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_neighbourhood_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::neighbourhoods_of;
using xsq::test::xsq_config;
using xsq_test::Gaussian;

namespace {

// Gaussian of the test doubles, damped by the first state coordinate of the pair p: the same for
// every pair of a state, but not translation-invariant.
class PositionDependent final : public Similarity {
 public:
  explicit PositionDependent(double sigma_s) : g_(sigma_s, 1.0) {}
  std::string name() const override { return "test_position_dependent"; }
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    g_.evaluate(p, batch, n, out);
    const double damp = 1.0 / (1.0 + 0.001 * std::abs(p.state[0]));
    for (size_t i = 0; i < n; ++i) out[i] *= damp;
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return g_.radius(delta); }

 private:
  Gaussian g_;
};

SimilarityFactory factory(double sigma_s) {
  return [sigma_s](const std::string& name, const std::string&) -> std::shared_ptr<Similarity> {
    if (name == "gauss") return std::make_shared<Gaussian>(sigma_s, 1.0);
    if (name == "position") return std::make_shared<PositionDependent>(sigma_s);
    fail(ErrorCode::UnknownName, "unknown similarity function '" + name + "'");
  };
}

// The built-in map (obstacles: a lattice with holes), or an open 12 x 12 map (every cell a state).
GridWorld fine_grid(int32_t cell_size, bool open = false) {
  GridOptions o;
  o.cell_size = cell_size;
  o.features = StateFeatures::Fine;  // integer coordinates: exact differences
  std::string map;
  for (int r = 0; r < 12; ++r)
    map += r == 0 ? "S...........\n" : r == 11 ? "...........G\n" : "............\n";
  return GridWorld(GridMap::parse(open ? map : std::string(builtin_base_map())), o);
}

// Trains xsq with neighbours.index = exact and = `index` on `env` (train() steps its own clone of
// a stateful environment) and expects bit-identical Q-tables; returns the second agent.
std::unique_ptr<Agent> expect_same_training(Environment& env, Config c, const std::string& index,
                                            double sigma_s, int64_t steps) {
  const auto run = [&](const std::string& which) {
    c.set("neighbours.index", which);
    auto a = make_agent("xsq", env, c, factory(sigma_s));
    TrainOptions o;
    o.steps = steps;
    o.eval_every = 0;
    o.seed = 11;
    train(*a, env, o);
    return a;
  };
  auto exact = run("exact");
  auto other = run(index);
  EXPECT_FALSE(neighbourhoods_of(*exact).stencil());
  const QTable& q1 = exact->q();
  const QTable& q2 = other->q();
  EXPECT_EQ(q1.size(), q2.size());
  EXPECT_EQ(std::memcmp(q1.data(), q2.data(), static_cast<size_t>(q1.size()) * sizeof(double)), 0)
      << "Q-tables differ";
  bool moved = false;  // the comparison means something: learning happened
  for (Eigen::Index i = 0; i < q1.size(); ++i) moved = moved || q1.data()[i] != 0.0;
  EXPECT_TRUE(moved);
  return other;
}

// Every pair's list from the stencil equals the exact index's.
void expect_same_lists(PairNeighbourhoods& stencil, PairNeighbourhoods& exact, double level) {
  const int32_t n = exact.num_states() * exact.num_actions();
  for (int32_t p = 0; p < n; ++p) {
    const NeighbourList a = exact.get(p, level);
    const std::vector<int32_t> ao(a.offsets, a.offsets + a.size);
    const std::vector<double> as(a.sims, a.sims + a.size);
    const NeighbourList b = stencil.get(p, level);
    ASSERT_EQ(std::vector<int32_t>(b.offsets, b.offsets + b.size), ao) << "pair " << p;
    ASSERT_TRUE(as.empty() || std::memcmp(b.sims, as.data(), as.size() * sizeof(double)) == 0)
        << "pair " << p;
  }
}

}  // namespace

TEST(NeighbourStencil, IndexNames) {
  EXPECT_EQ(parse_neighbour_index("exact", "neighbours.index"), NeighbourIndex::Exact);
  EXPECT_EQ(parse_neighbour_index("stencil", "neighbours.index"), NeighbourIndex::Stencil);
  EXPECT_EQ(parse_neighbour_index("auto", "neighbours.index"), NeighbourIndex::Auto);
  try {
    parse_neighbour_index("lists", "neighbours.index");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("neighbours.index"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("lists"), std::string::npos) << e.what();
  }
}

TEST(NeighbourStencil, EnvironmentsDeclareTheirLattices) {
  const GridWorld g = fine_grid(2);
  const std::optional<Lattice> l = g.lattice();
  ASSERT_TRUE(l.has_value());
  EXPECT_EQ(l->shape, (std::vector<int32_t>{g.rows(), g.cols()}));
  ASSERT_EQ(l->cells.size(), static_cast<size_t>(g.num_states()));  // the map has obstacles
  for (int32_t s = 0; s < g.num_states(); s += 17) {
    const auto [r, c] = g.coords(s);
    EXPECT_EQ(l->cells[static_cast<size_t>(s)], r * g.cols() + c);
  }
  Config c;
  c.set("env.mountaincar.bins", std::string("8x4"));
  const auto car = make_environment("mountaincar", c);
  const std::optional<Lattice> m = car->lattice();
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->shape, (std::vector<int32_t>{8, 4}));
  EXPECT_TRUE(m->cells.empty());
  EXPECT_FALSE(CallbackEnvironment(
                   Matrix::Zero(2, 1), Matrix::Zero(1, 1), 10, [](Rng&) { return 0; },
                   [](int32_t, int32_t, Rng&) { return StepResult{}; })
                   .lattice()
                   .has_value());
}

TEST(NeighbourStencil, ListsEqualTheExactIndexOnTheGridAtCellSizes1To4) {
  for (const bool open : {false, true}) {
    for (int32_t k = 1; k <= 4; ++k) {
      const GridWorld w = fine_grid(k, open);
      const std::optional<Lattice> l = w.lattice();
      EXPECT_EQ(l->cells.empty(), open);
      auto f = std::make_shared<Gaussian>(0.5 * k, 1.0);
      const double level = 0.3;
      PairNeighbourhoods exact(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                               level, size_t{1} << 30);
      PairNeighbourhoods stencil(w.state_features(), w.action_features(), f, NeighbourMode::Index,
                                 level, size_t{1} << 30, NeighbourIndex::Stencil, &*l);
      ASSERT_TRUE(stencil.stencil()) << stencil.stencil_note();
      EXPECT_GT(stencil.border_states(), 0u) << k;
      EXPECT_LT(stencil.border_states(), static_cast<size_t>(w.num_states())) << k;
      EXPECT_GT(stencil.template_entries(), 0u) << k;
      EXPECT_EQ(stencil.header_data(), nullptr);
      expect_same_lists(stencil, exact, level);
      expect_same_lists(stencil, exact, 0.7);  // a higher level: the same prefix
      // Below the template's level: recomputed, still the exact lists.
      expect_same_lists(stencil, exact, 0.2);
      // Only the border pairs are cached.
      EXPECT_LE(stencil.cached_pairs(),
                stencil.border_states() * static_cast<size_t>(w.num_actions()));
      // Mostly interior (the open map at cell sizes 2-4): less memory than the lists' headers.
      if (open && 2 * stencil.border_states() < static_cast<size_t>(w.num_states())) {
        EXPECT_LT(stencil.memory_bytes(), exact.memory_bytes()) << k;
      }
    }
  }
}

TEST(NeighbourStencil, TrainsBitIdenticalQTablesOnTheGridAtCellSizes1To4) {
  for (const bool open : {false, true}) {
    for (int32_t k = 1; k <= 4; ++k) {
      GridWorld w = fine_grid(k, open);
      auto a =
          expect_same_training(w, xsq_config("gauss", "stencil", 0.3), "stencil", 0.5 * k, 20000);
      const PairNeighbourhoods& n = neighbourhoods_of(*a);
      EXPECT_TRUE(n.stencil()) << n.stencil_note();
      EXPECT_GT(n.border_states(), 0u);
      // auto picks the stencil here.
      auto b = make_agent("xsq", w, xsq_config("gauss", "auto", 0.3), factory(0.5 * k));
      EXPECT_TRUE(neighbourhoods_of(*b).stencil()) << neighbourhoods_of(*b).stencil_note();
    }
  }
}

TEST(NeighbourStencil, TrainsBitIdenticalQTablesOnADiscretisedControlTask) {
  Config c = xsq_config("gauss", "stencil", 0.3);
  c.set("env.mountaincar.bins", std::string("32x16"));  // bin centres (k + 0.5) / n: exact steps
  const auto car = make_environment("mountaincar", c);
  auto a = expect_same_training(*car, c, "stencil", 0.05, 20000);
  const PairNeighbourhoods& n = neighbourhoods_of(*a);
  ASSERT_TRUE(n.stencil()) << n.stencil_note();
  EXPECT_GT(n.border_states(), 0u);
  EXPECT_LT(n.border_states(), 512u);
  // Every list, the border states' included.
  const std::optional<Lattice> l = car->lattice();
  auto f = std::make_shared<Gaussian>(0.05, 1.0);
  PairNeighbourhoods exact(car->state_features(), car->action_features(), f, NeighbourMode::Index,
                           0.3, size_t{1} << 30);
  PairNeighbourhoods stencil(car->state_features(), car->action_features(), f, NeighbourMode::Index,
                             0.3, size_t{1} << 30, NeighbourIndex::Auto, &*l);
  ASSERT_TRUE(stencil.stencil());
  expect_same_lists(stencil, exact, 0.3);
  EXPECT_LT(stencil.memory_bytes(), exact.memory_bytes());
}

TEST(NeighbourStencil, ASimilarityThatIsNotTranslationInvariantFallsBackToLists) {
  Config c = xsq_config("position", "auto", 0.3);
  c.set("env.mountaincar.bins", std::string("32x16"));
  const auto car = make_environment("mountaincar", c);
  // auto: lists, the same numbers as exact.
  auto a = expect_same_training(*car, c, "auto", 0.05, 20000);
  const PairNeighbourhoods& n = neighbourhoods_of(*a);
  EXPECT_FALSE(n.stencil());
  EXPECT_NE(n.stencil_note().find("not translation-invariant"), std::string::npos)
      << n.stencil_note();
  EXPECT_NE(n.header_data(), nullptr);
  // stencil: refused, naming the key and the reason.
  c.set("neighbours.index", std::string("stencil"));
  try {
    make_agent("xsq", *car, c, factory(0.05));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    const std::string m = e.what();
    EXPECT_NE(m.find("neighbours.index"), std::string::npos) << m;
    EXPECT_NE(m.find("not translation-invariant"), std::string::npos) << m;
  }
  // The same similarity without the position term verifies.
  c.set("similarity", std::string("gauss"));
  EXPECT_TRUE(neighbourhoods_of(*make_agent("xsq", *car, c, factory(0.05))).stencil());
}

TEST(NeighbourStencil, UnitFeaturesThatRoundDifferentlyAreCaught) {
  // Cell size 3 with unit features: (r + 0.5) / 3 / 10 rounds differently from row to row, so the
  // similarities of interior states differ in their last bits and the template does not verify.
  GridOptions o;
  o.cell_size = 3;
  const GridWorld w(GridMap::parse(builtin_base_map()), o);
  const std::optional<Lattice> l = w.lattice();
  auto f = std::make_shared<Gaussian>(0.1, 1.0);
  PairNeighbourhoods n(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.5,
                       size_t{1} << 30, NeighbourIndex::Auto, &*l);
  EXPECT_FALSE(n.stencil()) << n.stencil_note();
  PairNeighbourhoods exact(w.state_features(), w.action_features(), f, NeighbourMode::Index, 0.5,
                           size_t{1} << 30);
  expect_same_lists(n, exact, 0.5);
}

TEST(NeighbourStencil, WithoutALatticeStencilIsRefusedAndAutoKeepsLists) {
  const Matrix xs = Matrix::Random(20, 2), ms = Matrix::Identity(2, 2);
  CallbackEnvironment env(
      xs, ms, 10, [](Rng&) { return 0; }, [](int32_t, int32_t, Rng&) { return StepResult{}; });
  auto a = make_agent("xsq", env, xsq_config("gauss", "auto", 0.3), factory(0.5));
  EXPECT_FALSE(neighbourhoods_of(*a).stencil());
  EXPECT_NE(neighbourhoods_of(*a).stencil_note().find("no lattice"), std::string::npos);
  try {
    make_agent("xsq", env, xsq_config("gauss", "stencil", 0.3), factory(0.5));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("neighbours.index"), std::string::npos) << e.what();
  }
  // A lattice that does not match the states, a neighbourhood larger than the lattice.
  auto f = std::make_shared<Gaussian>(0.5, 1.0);
  const Lattice wrong{{4, 4}, {}};
  PairNeighbourhoods n(xs, ms, f, NeighbourMode::Index, 0.3, 1 << 20, NeighbourIndex::Auto, &wrong);
  EXPECT_FALSE(n.stencil());
  EXPECT_NE(n.stencil_note().find("16 states' cells for 20 states"), std::string::npos)
      << n.stencil_note();
  const GridWorld w = fine_grid(1);
  const std::optional<Lattice> l = w.lattice();
  // A similarity without a radius bound (every search would scan all pairs).
  auto unbounded = std::make_shared<xsq_test::InverseDistance>(false);
  PairNeighbourhoods scans(w.state_features(), w.action_features(), unbounded, NeighbourMode::Index,
                           0.5, 1 << 20, NeighbourIndex::Auto, &*l);
  EXPECT_FALSE(scans.stencil());
  EXPECT_NE(scans.stencil_note().find("no finite radius bound"), std::string::npos)
      << scans.stencil_note();
  auto wide = std::make_shared<Gaussian>(100.0, 1.0);
  PairNeighbourhoods none(w.state_features(), w.action_features(), wide, NeighbourMode::Index, 0.3,
                          1 << 20, NeighbourIndex::Auto, &*l);
  EXPECT_FALSE(none.stencil());
  EXPECT_NE(none.stencil_note().find("no state whose neighbourhood"), std::string::npos)
      << none.stencil_note();
}

TEST(NeighbourStencil, ParametersNameTheIndex) {
  const GridWorld w = fine_grid(2);
  auto a = make_agent("xsq", w, xsq_config("gauss", "auto", 0.3), factory(1.0));
  bool found = false;
  for (const auto& [key, value] : a->parameters())
    if (key == "neighbours.index") found = value == Value(std::string("auto"));
  EXPECT_TRUE(found);
}
