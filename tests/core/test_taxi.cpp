// The environment "taxi" (docs/environments-taxi.md): Gymnasium's Taxi-v4 encoding, walls,
// pick-up and drop-off, the exact model, the start distribution, the optimum and the keys; the
// rainy and fickle-passenger options and the rendering, by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/training.hpp"
#include "xsq/core/value_iteration.hpp"

namespace {
using xsq::test::error_of;

using xsq::Config;
using xsq::Environment;
using xsq::ErrorCode;
using xsq::Rng;
using xsq::StepResult;

enum Action { South = 0, North = 1, East = 2, West = 3, Pickup = 4, Dropoff = 5 };
enum Location { R = 0, G = 1, Y = 2, B = 3, InTaxi = 4 };

// Gymnasium's encoding, written out independently of the environment.
int32_t encode(int32_t row, int32_t col, int32_t passenger, int32_t destination) {
  return ((row * 5 + col) * 5 + passenger) * 4 + destination;
}

struct Decoded {
  int32_t row, col, passenger, destination;
};

// The state's components, read back from its features: (row + 0.5) / 5, (col + 0.5) / 5, a
// one-hot passenger location (5 columns) and a one-hot destination (4 columns).
Decoded from_features(const Environment& env, int32_t s) {
  const auto& x = env.state_features();
  Decoded d{static_cast<int32_t>(std::lround(x(s, 0) * 5 - 0.5)),
            static_cast<int32_t>(std::lround(x(s, 1) * 5 - 0.5)), -1, -1};
  for (int32_t k = 0; k < 5; ++k)
    if (x(s, 2 + k) == 1.0) d.passenger = k;
  for (int32_t k = 0; k < 4; ++k)
    if (x(s, 7 + k) == 1.0) d.destination = k;
  return d;
}

std::unique_ptr<Environment> taxi(const Config& cfg = Config{}) {
  return xsq::make_environment("taxi", cfg);
}

StepResult step(Environment& env, int32_t s, int32_t a) {
  Rng rng(7);
  return env.step(s, a, rng);
}

}  // namespace

TEST(Taxi, RegisteredWithSizesAndKeys) {
  const auto names = xsq::environment_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "taxi"), names.end());
  const xsq::EnvironmentType& t = xsq::find_environment("taxi");
  EXPECT_EQ(t.key_prefix, "env.taxi.");
  ASSERT_EQ(t.keys.size(), 5u);
  EXPECT_EQ(t.keys[0].key, "env.taxi.max_steps");
  EXPECT_EQ(t.keys[1].key, "env.taxi.rainy");
  EXPECT_EQ(t.keys[2].key, "env.taxi.rainy_probability");
  EXPECT_EQ(t.keys[3].key, "env.taxi.fickle_passenger");
  EXPECT_EQ(t.keys[4].key, "env.taxi.fickle_probability");
  const auto env = taxi();
  EXPECT_EQ(env->num_states(), 500);
  EXPECT_EQ(env->num_actions(), 6);
  EXPECT_EQ(env->max_steps(), 200);
  EXPECT_EQ(env->state_features().rows(), 500);
  EXPECT_EQ(env->state_features().cols(), 11);
  EXPECT_EQ(env->action_features().rows(), 6);
  EXPECT_EQ(env->action_features().cols(), 4);
  ASSERT_NE(env->model(), nullptr);
}

TEST(Taxi, EncodingRoundTripOfAllStates) {
  const auto env = taxi();
  std::set<std::vector<int32_t>> seen;
  for (int32_t s = 0; s < 500; ++s) {
    const Decoded d = from_features(*env, s);
    ASSERT_GE(d.row, 0);
    ASSERT_LT(d.row, 5);
    ASSERT_GE(d.col, 0);
    ASSERT_LT(d.col, 5);
    ASSERT_GE(d.passenger, 0);
    ASSERT_GE(d.destination, 0);
    EXPECT_EQ(encode(d.row, d.col, d.passenger, d.destination), s);
    seen.insert({d.row, d.col, d.passenger, d.destination});
    // Exactly one 1 in each one-hot block, the rest 0.
    EXPECT_DOUBLE_EQ(env->state_features().row(s).segment(2, 5).sum(), 1.0);
    EXPECT_DOUBLE_EQ(env->state_features().row(s).segment(7, 4).sum(), 1.0);
  }
  EXPECT_EQ(seen.size(), 500u);
  // A hand-computed id: taxi (3, 1), passenger at Y, destination R is ((3*5 + 1)*5 + 2)*4 + 0.
  EXPECT_EQ(encode(3, 1, Y, R), 328);
  const Decoded d = from_features(*env, 328);
  EXPECT_EQ(d.row, 3);
  EXPECT_EQ(d.col, 1);
  EXPECT_EQ(d.passenger, Y);
  EXPECT_EQ(d.destination, R);
}

TEST(Taxi, ActionFeatures) {
  const auto env = taxi();
  const auto& m = env->action_features();
  const double expected[6][4] = {{1, 0, 0, 0},  {-1, 0, 0, 0}, {0, 1, 0, 0},
                                 {0, -1, 0, 0}, {0, 0, 1, 0},  {0, 0, 0, 1}};
  for (int a = 0; a < 6; ++a)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(m(a, j), expected[a][j]) << a << "," << j;
}

// The map
//   +---------+
//   |R: | : :G|
//   | : | : : |
//   | : : : : |
//   | | : | : |
//   |Y| : |B: |
//   +---------+
// blocks east from (0,1), (1,1), (3,0), (3,2), (4,0), (4,2) and column 4, west from the cells
// right of those and column 0; north and south stop only at the border.
TEST(Taxi, MovesAndWalls) {
  const auto env = taxi();
  const std::set<std::pair<int, int>> east_blocked = {
      {0, 1}, {1, 1}, {3, 0}, {3, 2}, {4, 0}, {4, 2}, {0, 4}, {1, 4}, {2, 4}, {3, 4}, {4, 4}};
  const std::set<std::pair<int, int>> west_blocked = {
      {0, 2}, {1, 2}, {3, 1}, {3, 3}, {4, 1}, {4, 3}, {0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}};
  for (int32_t r = 0; r < 5; ++r) {
    for (int32_t c = 0; c < 5; ++c) {
      for (int32_t p = 0; p < 5; ++p) {
        for (int32_t dst = 0; dst < 4; ++dst) {
          const int32_t s = encode(r, c, p, dst);
          const StepResult south = step(*env, s, South);
          EXPECT_EQ(south.next_state, encode(r < 4 ? r + 1 : r, c, p, dst));
          const StepResult north = step(*env, s, North);
          EXPECT_EQ(north.next_state, encode(r > 0 ? r - 1 : r, c, p, dst));
          const StepResult east = step(*env, s, East);
          EXPECT_EQ(east.next_state, encode(r, east_blocked.count({r, c}) ? c : c + 1, p, dst))
              << r << "," << c;
          const StepResult west = step(*env, s, West);
          EXPECT_EQ(west.next_state, encode(r, west_blocked.count({r, c}) ? c : c - 1, p, dst))
              << r << "," << c;
          for (const StepResult& m : {south, north, east, west}) {
            EXPECT_EQ(m.reward, -1.0);
            EXPECT_FALSE(m.terminated);
          }
        }
      }
    }
  }
  // Spot checks, spelled out.
  EXPECT_EQ(step(*env, encode(0, 1, Y, B), East).next_state, encode(0, 1, Y, B));
  EXPECT_EQ(step(*env, encode(0, 2, Y, B), East).next_state, encode(0, 3, Y, B));
  EXPECT_EQ(step(*env, encode(2, 1, Y, B), East).next_state, encode(2, 2, Y, B));
  EXPECT_EQ(step(*env, encode(4, 3, Y, B), West).next_state, encode(4, 3, Y, B));
  EXPECT_EQ(step(*env, encode(3, 1, Y, B), North).next_state, encode(2, 1, Y, B));
}

TEST(Taxi, PickupAndDropoff) {
  const auto env = taxi();
  // Pick-up where the passenger waits: in the taxi, -1.
  StepResult r = step(*env, encode(0, 0, R, B), Pickup);
  EXPECT_EQ(r.next_state, encode(0, 0, InTaxi, B));
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_FALSE(r.terminated);
  r = step(*env, encode(4, 3, B, G), Pickup);
  EXPECT_EQ(r.next_state, encode(4, 3, InTaxi, G));
  EXPECT_EQ(r.reward, -1.0);
  // At another location, at a plain cell, or with the passenger already in the taxi: -10, no
  // change.
  for (int32_t s : {encode(0, 4, R, B), encode(2, 2, R, B), encode(0, 0, InTaxi, B)}) {
    r = step(*env, s, Pickup);
    EXPECT_EQ(r.next_state, s);
    EXPECT_EQ(r.reward, -10.0);
    EXPECT_FALSE(r.terminated);
  }
  // Drop-off at the destination with the passenger: +20, terminal, the passenger at the
  // destination.
  r = step(*env, encode(4, 3, InTaxi, B), Dropoff);
  EXPECT_EQ(r.next_state, encode(4, 3, B, B));
  EXPECT_EQ(r.reward, 20.0);
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(env->model()->is_terminal(r.next_state));
  r = step(*env, encode(0, 4, InTaxi, G), Dropoff);
  EXPECT_EQ(r.next_state, encode(0, 4, G, G));
  EXPECT_EQ(r.reward, 20.0);
  EXPECT_TRUE(r.terminated);
  // At another of the four locations with the passenger: set down there, -1, not terminal.
  r = step(*env, encode(4, 0, InTaxi, B), Dropoff);
  EXPECT_EQ(r.next_state, encode(4, 0, Y, B));
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(env->model()->is_terminal(r.next_state));
  // ... and picked up again.
  r = step(*env, r.next_state, Pickup);
  EXPECT_EQ(r.next_state, encode(4, 0, InTaxi, B));
  // At a plain cell with the passenger, or anywhere without: -10, no change.
  for (int32_t s : {encode(2, 2, InTaxi, B), encode(4, 3, R, B), encode(0, 0, R, B)}) {
    r = step(*env, s, Dropoff);
    EXPECT_EQ(r.next_state, s);
    EXPECT_EQ(r.reward, -10.0);
    EXPECT_FALSE(r.terminated);
  }
}

TEST(Taxi, ModelAgreesWithStep) {
  const auto env = taxi();
  const xsq::FiniteModel& model = *env->model();
  std::vector<xsq::Outcome> out;
  int32_t terminal = 0;
  for (int32_t s = 0; s < 500; ++s) {
    const Decoded d = from_features(*env, s);
    const bool is_terminal = d.passenger == d.destination;
    EXPECT_EQ(model.is_terminal(s), is_terminal) << s;
    terminal += is_terminal ? 1 : 0;
    for (int32_t a = 0; a < 6; ++a) {
      model.outcomes(s, a, out);
      double total = 0.0;
      for (const auto& o : out) total += o.probability;
      EXPECT_NEAR(total, 1.0, 1e-12);
      ASSERT_EQ(out.size(), 1u);
      const StepResult r = step(*env, s, a);
      EXPECT_EQ(out[0].next_state, r.next_state);
      EXPECT_EQ(out[0].reward, r.reward);
      EXPECT_EQ(out[0].terminated, r.terminated);
      // From a non-terminal state, a step enters a terminal state exactly when it terminates.
      if (!is_terminal) {
        EXPECT_EQ(model.is_terminal(r.next_state), r.terminated) << s << "," << a;
      }
    }
  }
  EXPECT_EQ(terminal, 100);
}

TEST(Taxi, StartDistributionIsUniformOverItsStates) {
  const auto env = taxi();
  const auto start = env->model()->start_distribution();
  ASSERT_EQ(start.size(), 300u);
  std::set<int32_t> states;
  double total = 0.0;
  for (const auto& st : start) {
    const Decoded d = from_features(*env, st.state);
    EXPECT_LT(d.passenger, 4);
    EXPECT_NE(d.passenger, d.destination);
    EXPECT_DOUBLE_EQ(st.probability, 1.0 / 300.0);
    total += st.probability;
    states.insert(st.state);
  }
  EXPECT_EQ(states.size(), 300u);
  EXPECT_NEAR(total, 1.0, 1e-12);
  // reset() samples it: only those states, each about 1/300 of the time.
  Rng rng(11);
  std::map<int32_t, int> count;
  const int n = 300000;
  for (int i = 0; i < n; ++i) ++count[env->reset(rng)];
  EXPECT_EQ(count.size(), 300u);
  for (const auto& [s, c] : count) {
    EXPECT_EQ(states.count(s), 1u) << s;
    EXPECT_NEAR(c, 1000, 150) << s;  // sd about 31.6
  }
}

// The issue's reference: the optimal mean return over the start distribution, 7.93 to 2
// decimals. Every optimal episode is far below the 200-step limit; each step gives -1 except the
// delivery (+20), so an episode of n steps returns 21 - n. A breadth-first search over the model
// (illegal pick-ups and drop-offs change nothing, so they are never on a shortest path) gives the
// figure independently of value iteration.
TEST(Taxi, OptimalReturnMatchesReference) {
  const auto env = taxi();
  const xsq::FiniteModel& model = *env->model();
  std::vector<xsq::Outcome> out;
  double bfs_mean = 0.0;
  int32_t longest = 0;
  for (const auto& st : model.start_distribution()) {
    std::vector<int32_t> dist(500, -1);
    std::deque<int32_t> queue{st.state};
    dist[static_cast<size_t>(st.state)] = 0;
    int32_t n = -1;
    while (!queue.empty() && n < 0) {
      const int32_t s = queue.front();
      queue.pop_front();
      for (int32_t a = 0; a < 6 && n < 0; ++a) {
        model.outcomes(s, a, out);
        if (out[0].terminated) {
          EXPECT_EQ(out[0].reward, 20.0);
          n = dist[static_cast<size_t>(s)] + 1;
        } else if (dist[static_cast<size_t>(out[0].next_state)] < 0) {
          dist[static_cast<size_t>(out[0].next_state)] = dist[static_cast<size_t>(s)] + 1;
          queue.push_back(out[0].next_state);
        }
      }
    }
    ASSERT_GT(n, 0);
    longest = std::max(longest, n);
    bfs_mean += st.probability * (21 - n);
  }
  EXPECT_LE(longest, 200);
  const xsq::Solution sol = xsq::solve(*env, 1.0);
  std::printf("taxi: optimal mean return %.10f (BFS %.10f), longest optimal episode %d steps\n",
              sol.optimal_return, bfs_mean, longest);
  EXPECT_NEAR(sol.optimal_return, bfs_mean, 1e-9);
  EXPECT_NEAR(sol.optimal_return, 7.93, 0.005);
  // The greedy policy delivers from every start state: Q* of a start state is its 21 - n.
  double q_mean = 0.0;
  for (const auto& st : model.start_distribution())
    q_mean += st.probability * sol.q.row(st.state).maxCoeff();
  EXPECT_NEAR(q_mean, sol.optimal_return, 1e-4);
}

TEST(Taxi, MaxStepsKey) {
  Config cfg;
  cfg.set("env.taxi.max_steps", int64_t{50});
  EXPECT_EQ(taxi(cfg)->max_steps(), 50);
  for (int64_t bad : {int64_t{0}, int64_t{-3}, int64_t{1000001}}) {
    Config c;
    const std::string msg =
        error_of([&] { c.set("env.taxi.max_steps", bad); }, ErrorCode::OutOfRange);
    EXPECT_CONTAINS(msg, "configuration key 'env.taxi.max_steps' must be in [1, 1000000]");
  }
  EXPECT_CONTAINS(
      error_of([] { xsq::parse_environment_spec("taxi:max_steps=0"); }, ErrorCode::OutOfRange),
      "env.taxi.max_steps");
  error_of([] { xsq::parse_environment_spec("taxi:size=3"); }, ErrorCode::UnknownKey);
  const auto spec = xsq::parse_environment_spec("taxi:max_steps=20");
  EXPECT_EQ(spec.name, "taxi");
  ASSERT_EQ(spec.values.size(), 1u);
  EXPECT_EQ(spec.values[0].first, "env.taxi.max_steps");
}

TEST(Taxi, StepRejectsBadIds) {
  const auto env = taxi();
  Rng rng(1);
  error_of([&] { env->step(500, 0, rng); }, ErrorCode::OutOfRange);
  error_of([&] { env->step(-1, 0, rng); }, ErrorCode::OutOfRange);
  error_of([&] { env->step(0, 6, rng); }, ErrorCode::OutOfRange);
}

// Q-learning with the library defaults (alpha 0.1, gamma 0.99, epsilon 1 -> 0.25 over 50,000
// steps) learns the task; the figures are reported, the bound is loose.
TEST(Taxi, QLearningLearns) {
  const auto env = taxi();
  auto agent = xsq::make_agent("q", *env, Config{});
  xsq::TrainOptions o;
  o.steps = 200000;
  o.eval_every = 200000;
  o.eval_episodes = 100;
  o.eval_at_start = false;
  o.seed = 1;
  const auto curve = xsq::train(*agent, *env, o);
  ASSERT_FALSE(curve.empty());
  // The greedy return from every start state once (its mean is over the start distribution).
  Rng ties(5);
  double mean = 0.0;
  int32_t delivered = 0;
  const auto start = env->model()->start_distribution();
  for (const auto& st : start) {
    int32_t s = st.state;
    double ret = 0.0;
    for (int32_t t = 0; t < env->max_steps(); ++t) {
      const StepResult r = step(*env, s, agent->act_greedy(s, ties));
      ret += r.reward;
      s = r.next_state;
      if (r.terminated) {
        ++delivered;
        break;
      }
    }
    mean += st.probability * ret;
  }
  std::printf(
      "taxi: Q-learning after %lld steps: greedy mean return %.3f (%d sampled episodes), %.4f "
      "over the %zu start states (%d delivered)\n",
      static_cast<long long>(curve.back().step), curve.back().mean_return, o.eval_episodes, mean,
      start.size(), delivered);
  EXPECT_GT(curve.back().mean_return, -200.0);
  EXPECT_GT(mean, -200.0);
}

// layout(): Gymnasium's 7-line wall map; a '|' between two cells exactly where step() blocks the
// move east from the left one and west from the right one; R, G, Y, B at the four locations.
TEST(Taxi, LayoutAgreesWithTheDynamics) {
  const auto env = taxi();
  const std::vector<std::string> layout = env->layout();
  ASSERT_EQ(layout.size(), 7u);
  EXPECT_EQ(layout.front(), "+---------+");
  EXPECT_EQ(layout.back(), "+---------+");
  for (int32_t r = 0; r < 5; ++r) {
    const std::string& line = layout[static_cast<size_t>(r + 1)];
    ASSERT_EQ(line.size(), 11u);
    EXPECT_EQ(line.front(), '|');
    EXPECT_EQ(line.back(), '|');
    for (int32_t c = 0; c + 1 < 5; ++c) {
      const bool wall = line[static_cast<size_t>(2 * c + 2)] == '|';
      EXPECT_EQ(wall, step(*env, encode(r, c, Y, B), East).next_state == encode(r, c, Y, B))
          << r << "," << c;
      EXPECT_EQ(wall, step(*env, encode(r, c + 1, Y, B), West).next_state == encode(r, c + 1, Y, B))
          << r << "," << c + 1;
    }
  }
  // The locations: a pick-up at each letter's cell succeeds for a passenger waiting there.
  const std::pair<char, int32_t> letters[] = {{'R', R}, {'G', G}, {'Y', Y}, {'B', B}};
  for (const auto& [letter, loc] : letters) {
    int32_t found = 0;
    for (int32_t r = 0; r < 5; ++r) {
      for (int32_t c = 0; c < 5; ++c) {
        if (layout[static_cast<size_t>(r + 1)][static_cast<size_t>(2 * c + 1)] != letter) continue;
        ++found;
        const int32_t dst = loc == B ? R : B;
        EXPECT_EQ(step(*env, encode(r, c, loc, dst), Pickup).next_state, encode(r, c, InTaxi, dst))
            << letter;
      }
    }
    EXPECT_EQ(found, 1) << letter;
  }
}

namespace {

Config rainy(double p = -1.0) {
  Config cfg;
  cfg.set("env.taxi.rainy", true);
  if (p >= 0.0) cfg.set("env.taxi.rainy_probability", p);
  return cfg;
}

struct Want {
  double probability;
  int32_t next;
};

void expect_outcomes(const Environment& env, int32_t s, int32_t a, const std::vector<Want>& want) {
  std::vector<xsq::Outcome> out;
  env.model()->outcomes(s, a, out);
  ASSERT_EQ(out.size(), want.size()) << s << " " << a;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_DOUBLE_EQ(out[i].probability, want[i].probability) << s << " " << a << " " << i;
    EXPECT_EQ(out[i].next_state, want[i].next) << s << " " << a << " " << i;
    EXPECT_EQ(out[i].reward, -1.0) << s << " " << a << " " << i;
    EXPECT_FALSE(out[i].terminated) << s << " " << a << " " << i;
  }
}

}  // namespace

// Taxi-v4's is_rainy: a possible move goes the intended way with 0.8 and drifts to either side
// with 0.1 (south: east then west; north: west, east; east: north, south; west: south, north),
// a drift into a wall or the border staying; a blocked move stays, without drifting.
TEST(Taxi, RainyOutcomesByHand) {
  const auto env = taxi(rainy());
  ASSERT_NE(env->model(), nullptr);
  EXPECT_FALSE(env->stateful());
  // The middle of the map, no walls around (2,2).
  expect_outcomes(
      *env, encode(2, 2, Y, B), South,
      {{0.8, encode(3, 2, Y, B)}, {0.1, encode(2, 3, Y, B)}, {0.1, encode(2, 1, Y, B)}});
  expect_outcomes(*env, encode(2, 2, InTaxi, B), North,
                  {{0.8, encode(1, 2, InTaxi, B)},
                   {0.1, encode(2, 1, InTaxi, B)},
                   {0.1, encode(2, 3, InTaxi, B)}});
  // East from (0,0): the drift north hits the border and stays; south goes to (1,0).
  expect_outcomes(
      *env, encode(0, 0, G, Y), East,
      {{0.8, encode(0, 1, G, Y)}, {0.1, encode(0, 0, G, Y)}, {0.1, encode(1, 0, G, Y)}});
  // West from (3,2) to (3,1): drifts south (4,2) and north (2,2).
  expect_outcomes(
      *env, encode(3, 2, R, G), West,
      {{0.8, encode(3, 1, R, G)}, {0.1, encode(4, 2, R, G)}, {0.1, encode(2, 2, R, G)}});
  // North from (1,1): the drift west reaches (1,0), the drift east hits the wall and stays.
  expect_outcomes(
      *env, encode(1, 1, B, R), North,
      {{0.8, encode(0, 1, B, R)}, {0.1, encode(1, 0, B, R)}, {0.1, encode(1, 1, B, R)}});
  // Blocked moves stay with probability 1 (Gymnasium lists 0.8, 0.1, 0.1 to the same state): east
  // from (0,1) into the wall (though south would be open), west from (3,1), south from row 4.
  for (const auto& [s, a] : {std::pair<int32_t, int32_t>{encode(0, 1, Y, R), East},
                             {encode(3, 1, Y, R), West},
                             {encode(4, 2, InTaxi, G), South},
                             {encode(0, 3, G, B), North}})
    expect_outcomes(*env, s, a, {{0.8, s}, {0.1, s}, {0.1, s}});
  // Pick-up and drop-off stay deterministic.
  std::vector<xsq::Outcome> out;
  env->model()->outcomes(encode(4, 0, Y, R), Pickup, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].next_state, encode(4, 0, InTaxi, R));
  EXPECT_EQ(out[0].reward, -1.0);
  env->model()->outcomes(encode(0, 0, InTaxi, R), Dropoff, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reward, 20.0);
  EXPECT_TRUE(out[0].terminated);
  env->model()->outcomes(encode(2, 2, Y, R), Dropoff, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reward, -10.0);
  // rainy_probability 0.5: 0.25 to each side; 1: only the intended move; 0: the two drifts.
  expect_outcomes(
      *taxi(rainy(0.5)), encode(2, 2, Y, B), South,
      {{0.5, encode(3, 2, Y, B)}, {0.25, encode(2, 3, Y, B)}, {0.25, encode(2, 1, Y, B)}});
  expect_outcomes(*taxi(rainy(1.0)), encode(2, 2, Y, B), South, {{1.0, encode(3, 2, Y, B)}});
  expect_outcomes(*taxi(rainy(0.0)), encode(2, 2, Y, B), South,
                  {{0.5, encode(2, 3, Y, B)}, {0.5, encode(2, 1, Y, B)}});
  // rainy_probability without rainy changes nothing.
  Config dry;
  dry.set("env.taxi.rainy_probability", 0.5);
  std::vector<xsq::Outcome> dry_out;
  taxi(dry)->model()->outcomes(encode(2, 2, Y, B), South, dry_out);
  ASSERT_EQ(dry_out.size(), 1u);
  EXPECT_EQ(dry_out[0].next_state, encode(3, 2, Y, B));
}

// Every pair: the outcomes sum to 1 and every draw of step() is one of them; on (2,2) south,
// 3 x 10^5 draws split 0.8 / 0.1 / 0.1 (chi-square, 2 degrees of freedom, below 20).
TEST(Taxi, RainyStepsFollowTheModel) {
  const auto env = taxi(rainy());
  Rng rng(12);
  std::vector<xsq::Outcome> out;
  for (int32_t s = 0; s < 500; ++s)
    for (int32_t a = 0; a < 6; ++a) {
      env->model()->outcomes(s, a, out);
      double total = 0.0;
      for (const auto& o : out) total += o.probability;
      EXPECT_NEAR(total, 1.0, 1e-12);
      for (int i = 0; i < 20; ++i) {
        const StepResult r = env->step(s, a, rng);
        bool listed = false;
        for (const auto& o : out)
          listed = listed || (o.next_state == r.next_state && o.reward == r.reward &&
                              o.terminated == r.terminated);
        EXPECT_TRUE(listed) << s << " " << a;
      }
    }
  constexpr int64_t kDraws = 300000;
  std::array<int64_t, 3> counts{};
  for (int64_t i = 0; i < kDraws; ++i) {
    const int32_t next = env->step(encode(2, 2, Y, B), South, rng).next_state;
    counts[next == encode(3, 2, Y, B) ? 0 : (next == encode(2, 3, Y, B) ? 1 : 2)] += 1;
  }
  const double expected[3] = {0.8 * kDraws, 0.1 * kDraws, 0.1 * kDraws};
  double chi2 = 0.0;
  for (size_t k = 0; k < 3; ++k)
    chi2 += (counts[k] - expected[k]) * (counts[k] - expected[k]) / expected[k];
  EXPECT_LT(chi2, 20.0) << counts[0] << " " << counts[1] << " " << counts[2];
  // The rainy optimum is below the dry 7.93 (2379 / 300) and above a truncated failure.
  const double v = xsq::finite_horizon_value(*env, 200);
  EXPECT_LT(v, 2379.0 / 300.0);
  EXPECT_GT(v, 0.0);
}

namespace {

std::unique_ptr<Environment> fickle(double p = -1.0, bool rain = false) {
  Config cfg = rain ? rainy() : Config{};
  cfg.set("env.taxi.fickle_passenger", true);
  if (p >= 0.0) cfg.set("env.taxi.fickle_probability", p);
  return taxi(cfg);
}

int32_t destination_of(int32_t s) {
  return s % 4;
}

}  // namespace

// Taxi-v4's fickle_passenger: drawn at reset with fickle_probability, the passenger changes
// destination (uniformly to one of the other three) on the first step that moves the taxi with
// them aboard, once. The environment is then stateful and has no exact model.
TEST(Taxi, FicklePassengerByHand) {
  const auto env = fickle(1.0);
  EXPECT_EQ(env->model(), nullptr);
  EXPECT_TRUE(env->stateful());
  EXPECT_EQ(env->failure_return(), -200.0);
  EXPECT_TRUE(env->save_state().empty());  // before the first reset
  Rng rng(3);
  // Before a reset, and from another state than the episode's: Error(State).
  EXPECT_CONTAINS(error_of([&] { env->step(0, South, rng); }, ErrorCode::State),
                  "step before the first reset");
  const int32_t start = env->reset(rng);
  ASSERT_EQ(env->save_state(), std::vector<double>{1.0});  // probability 1: fickle
  EXPECT_CONTAINS(error_of([&] { env->step(start == 0 ? 1 : 0, South, rng); }, ErrorCode::State),
                  "but its episode is in state " + std::to_string(start));
  // Moves with the passenger waiting, an illegal pick-up and a blocked move aboard change nothing.
  env->load_state(encode(2, 2, Y, B), {1.0});
  StepResult r = env->step(encode(2, 2, Y, B), North, rng);
  EXPECT_EQ(r.next_state, encode(1, 2, Y, B));
  EXPECT_EQ(env->save_state(), std::vector<double>{1.0});
  env->load_state(encode(4, 1, InTaxi, B), {1.0});
  r = env->step(encode(4, 1, InTaxi, B), West, rng);  // the wall between (4,0) and (4,1)
  EXPECT_EQ(r.next_state, encode(4, 1, InTaxi, B));
  r = env->step(r.next_state, South, rng);  // the border
  EXPECT_EQ(r.next_state, encode(4, 1, InTaxi, B));
  r = env->step(r.next_state, Pickup, rng);  // already aboard: -10
  EXPECT_EQ(r.next_state, encode(4, 1, InTaxi, B));
  EXPECT_EQ(r.reward, -10.0);
  EXPECT_EQ(env->save_state(), std::vector<double>{1.0});
  // The first move aboard: (4,1) north to (3,1), a destination other than B, -1, not terminal.
  r = env->step(r.next_state, North, rng);
  EXPECT_EQ(r.next_state - destination_of(r.next_state), encode(3, 1, InTaxi, R));
  EXPECT_NE(destination_of(r.next_state), B);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(env->save_state(), std::vector<double>{0.0});
  // Once only: later moves keep the new destination.
  const int32_t dest = destination_of(r.next_state);
  r = env->step(r.next_state, South, rng);
  EXPECT_EQ(r.next_state, encode(4, 1, InTaxi, dest));
  // A pick-up then a move, from the start of an episode.
  env->load_state(encode(4, 0, Y, R), {1.0});
  r = env->step(encode(4, 0, Y, R), Pickup, rng);
  EXPECT_EQ(r.next_state, encode(4, 0, InTaxi, R));
  r = env->step(r.next_state, North, rng);
  EXPECT_EQ(r.next_state - destination_of(r.next_state), encode(3, 0, InTaxi, R));
  EXPECT_NE(destination_of(r.next_state), R);
  // Not fickle this episode (0): the destination stays.
  env->load_state(encode(2, 2, InTaxi, G), {0.0});
  EXPECT_EQ(env->step(encode(2, 2, InTaxi, G), South, rng).next_state, encode(3, 2, InTaxi, G));
  // A clone carries the episode on independently.
  env->load_state(encode(2, 2, InTaxi, G), {1.0});
  const auto copy = env->clone();
  EXPECT_EQ(copy->save_state(), std::vector<double>{1.0});
  env->step(encode(2, 2, InTaxi, G), South, rng);
  EXPECT_EQ(env->save_state(), std::vector<double>{0.0});
  EXPECT_EQ(copy->save_state(), std::vector<double>{1.0});
  // Bad saved states name what is wrong.
  EXPECT_CONTAINS(error_of([&] { env->load_state(3, {}); }, ErrorCode::InvalidArgument),
                  "taxi state: 0 values, expected 1");
  EXPECT_CONTAINS(error_of([&] { env->load_state(3, {0.5}); }, ErrorCode::InvalidArgument),
                  "expected 0 or 1");
  error_of([&] { env->load_state(500, {1.0}); }, ErrorCode::OutOfRange);
  // Not fickle: stateless, with a model; a saved state is refused as for any stateless one.
  EXPECT_FALSE(taxi()->stateful());
  EXPECT_CONTAINS(error_of([] { taxi()->load_state(3, {1.0}); }, ErrorCode::InvalidArgument),
                  "keeps no episode state");
  // No model: value iteration says so.
  error_of([&] { xsq::solve(*env, 0.99); }, ErrorCode::InvalidArgument);
}

// The frequencies: of 3 x 10^4 changes from B, a third to each of R, G, Y; of 10^5 resets at
// fickle_probability 0.3, 30 % fickle (4 standard deviations: 0.3 +- 0.0058).
TEST(Taxi, FicklePassengerFrequencies) {
  const auto env = fickle();
  Rng rng(8);
  std::array<int64_t, 4> to{};
  constexpr int64_t kChanges = 30000;
  for (int64_t i = 0; i < kChanges; ++i) {
    env->load_state(encode(2, 2, InTaxi, B), {1.0});
    to[static_cast<size_t>(
        destination_of(env->step(encode(2, 2, InTaxi, B), East, rng).next_state))]++;
  }
  EXPECT_EQ(to[B], 0);
  double chi2 = 0.0;
  for (int32_t k : {R, G, Y})
    chi2 += (to[static_cast<size_t>(k)] - kChanges / 3.0) *
            (to[static_cast<size_t>(k)] - kChanges / 3.0) / (kChanges / 3.0);
  EXPECT_LT(chi2, 20.0) << to[0] << " " << to[1] << " " << to[2];
  int64_t pending = 0;
  constexpr int64_t kResets = 100000;
  for (int64_t i = 0; i < kResets; ++i) {
    env->reset(rng);
    pending += env->save_state()[0] == 1.0 ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(pending) / kResets, 0.3, 4 * std::sqrt(0.3 * 0.7 / kResets));
  // Probability 0: never.
  const auto steady = fickle(0.0);
  for (int i = 0; i < 1000; ++i) {
    steady->reset(rng);
    EXPECT_EQ(steady->save_state(), std::vector<double>{0.0});
  }
}

// Training and greedy evaluation run a fickle (and rainy) taxi on clones: the caller's episode is
// untouched and the same seed gives the same numbers.
TEST(Taxi, FickleTrainsDeterministically) {
  for (bool rain : {false, true}) {
    const auto env = fickle(0.5, rain);
    Rng rng(1);
    const int32_t start = env->reset(rng);
    const std::vector<double> before = env->save_state();
    std::vector<std::vector<xsq::EvalPoint>> curves;
    for (int run = 0; run < 2; ++run) {
      auto agent = xsq::make_agent("q", *env, Config{});
      xsq::TrainOptions o;
      o.steps = 20000;
      o.eval_every = 5000;
      o.eval_episodes = 5;
      o.seed = 4;
      curves.push_back(xsq::train(*agent, *env, o));
    }
    ASSERT_EQ(curves[0].size(), curves[1].size());
    for (size_t i = 0; i < curves[0].size(); ++i)
      EXPECT_EQ(curves[0][i].mean_return, curves[1][i].mean_return);
    EXPECT_EQ(env->save_state(), before);
    EXPECT_NO_THROW(env->step(start, North, rng));  // still the caller's episode
  }
}

TEST(Taxi, OptionKeyErrors) {
  for (const char* key : {"env.taxi.rainy_probability", "env.taxi.fickle_probability"})
    for (double bad : {-0.1, 1.01}) {
      Config c;
      EXPECT_CONTAINS(error_of([&] { c.set(key, bad); }, ErrorCode::OutOfRange),
                      std::string("configuration key '") + key + "' must be in [0, 1]");
    }
  EXPECT_CONTAINS(
      error_of([] { xsq::parse_environment_spec("taxi:rainy=wet"); }, ErrorCode::WrongType),
      "env.taxi.rainy");
  const auto spec = xsq::parse_environment_spec(
      "taxi:rainy=true,rainy_probability=0.9,fickle_passenger=true,fickle_probability=0.1");
  ASSERT_EQ(spec.values.size(), 4u);
  EXPECT_EQ(spec.values[3].first, "env.taxi.fickle_probability");
}

// layout_of(state): the map with the taxi as '@', then the passenger's place and the destination.
TEST(Taxi, RenderShowsPassengerAndDestination) {
  const auto env = taxi();
  const std::vector<std::string> waiting = {
      "+---------+", "|R: | : :G|", "| : | : : |", "| : : : : |",
      "| |@: | : |", "|Y| : |B: |", "+---------+", "passenger at Y, destination R"};
  EXPECT_EQ(env->layout_of(encode(3, 1, Y, R)), waiting);
  const std::vector<std::string> aboard = env->layout_of(encode(0, 0, InTaxi, G));
  ASSERT_EQ(aboard.size(), 8u);
  EXPECT_EQ(aboard[1], "|@: | : :G|");
  EXPECT_EQ(aboard[7], "passenger in the taxi, destination G");
  const std::vector<std::string> done = env->layout_of(encode(0, 4, G, G));
  EXPECT_EQ(done[1], "|R: | : :@|");
  EXPECT_EQ(done[7], "passenger delivered at G");
  EXPECT_EQ(env->layout_of(encode(4, 3, B, Y))[7], "passenger at B, destination Y");
  // The bare layout is still the 7-line map.
  EXPECT_EQ(env->layout().size(), 7u);
  error_of([&] { env->layout_of(500); }, ErrorCode::OutOfRange);
}
