// The environment "taxi" (docs/environments-taxi.md): Gymnasium's Taxi-v3 encoding, walls,
// pick-up and drop-off, the exact model, the start distribution, the optimum and the keys.
#include <gtest/gtest.h>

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
  ASSERT_EQ(t.keys.size(), 1u);
  EXPECT_EQ(t.keys[0].key, "env.taxi.max_steps");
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

// The reference: the optimal mean return over the start distribution, 7.93 to 2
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
