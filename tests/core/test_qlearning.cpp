#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "algorithms/q_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/training.hpp"
#include "xsq/core/value_iteration.hpp"

using namespace xsq;
using xsq::test::constant_epsilon;
using xsq::test::error_of;

TEST(QLearning, NonTerminalUpdateByHand) {
  QLearning a(3, 2, 0.1, 0.9, constant_epsilon(0));
  a.q()(1, 0) = 2.0;
  a.q()(1, 1) = 5.0;  // max_b Q(1, b) = 5
  a.q()(0, 1) = 1.0;
  a.update({0, 1, -1.0, 1, false});
  // y = -1 + 0.9 * 5 = 3.5; Q += 0.1 * (3.5 - 1) = 1.25
  EXPECT_DOUBLE_EQ(a.q()(0, 1), 1.25);
  EXPECT_EQ(a.q()(0, 0), 0.0);
  EXPECT_EQ(a.q()(1, 1), 5.0);
  EXPECT_EQ(a.steps(), 1);
}

TEST(QLearning, TerminalUpdateIgnoresNextState) {
  QLearning a(2, 2, 0.5, 0.99, constant_epsilon(0));
  a.q()(1, 0) = 1000.0;
  a.q()(0, 0) = 10.0;
  a.update({0, 0, 100.0, 1, true});
  // y = 100; Q = 10 + 0.5 * 90 = 55
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 55.0);
}

TEST(QLearning, TruncationBootstraps) {
  // A truncated step is passed with terminated = false: the target includes gamma * max Q(s').
  QLearning a(2, 1, 1.0, 0.5, constant_epsilon(0));
  a.q()(1, 0) = 4.0;
  a.update({0, 0, -1.0, 1, false});
  EXPECT_DOUBLE_EQ(a.q()(0, 0), -1.0 + 0.5 * 4.0);
}

TEST(QLearning, SelfLoopUsesTableBeforeStep) {
  QLearning a(1, 1, 0.5, 0.5, constant_epsilon(0));
  a.q()(0, 0) = 2.0;
  a.update({0, 0, 1.0, 0, false});
  // y = 1 + 0.5 * 2 = 2 (old value); Q = 2 + 0.5 * 0 = 2
  EXPECT_DOUBLE_EQ(a.q()(0, 0), 2.0);
}

TEST(QLearning, RejectsBadTransitions) {
  QLearning a(2, 2, 0.1, 0.9, constant_epsilon(0));
  EXPECT_THROW(a.update({2, 0, 0.0, 0, false}), Error);
  EXPECT_THROW(a.update({0, 2, 0.0, 0, false}), Error);
  EXPECT_THROW(a.update({0, 0, 0.0, -1, false}), Error);
  EXPECT_THROW(a.update({0, 0, std::nan(""), 0, false}), Error);
  EXPECT_EQ(a.steps(), 0);
}

// A finite reward can still overflow the target (1.7e308 + 0.99 * 1.7e308 = inf; then inf - inf is
// NaN): the update is Error(Numeric) naming the pair and the reward, and the table keeps its
// values from before the step, which is not counted. Every algorithm without a similarity.
TEST(QLearning, AnUpdateThatWouldMakeAValueNonFiniteIsRefused) {
  Config cfg;
  cfg.set("alpha", 1.0);
  const auto env = make_environment("frozenlake", Config());
  for (const std::string name : {"q", "sarsa", "expected_sarsa", "double_q"}) {
    SCOPED_TRACE(name);
    auto a = make_agent(name, *env, cfg);
    std::string m;
    for (int k = 0; k < 10 && m.empty(); ++k) {
      const QTable before = a->q();
      const int64_t steps = a->steps();
      try {
        a->update({0, 0, 1.7e308, 0, false, 0});
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::Numeric);
        m = e.what();
        EXPECT_TRUE(a->q().cwiseEqual(before).all());
        EXPECT_EQ(a->steps(), steps);
      }
      EXPECT_TRUE(a->q().allFinite()) << a->q()(0, 0);
    }
    EXPECT_NE(m.find("update of state 0, action 0 (reward 1.7e+308): "), std::string::npos) << m;
    EXPECT_NE(m.find("not finite"), std::string::npos) << m;
    // The refused step left nothing behind: the next one is refused the same way.
    const QTable kept = a->q();
    EXPECT_THROW(a->update({0, 0, 1.7e308, 0, false, 0}), Error);
    EXPECT_TRUE(a->q().cwiseEqual(kept).all());
  }
}

TEST(Epsilon, LinearAndConstantSchedules) {
  EpsilonSchedule s;  // linear 1.0 -> 0.25 over 50,000
  EXPECT_DOUBLE_EQ(s.at(0), 1.0);
  EXPECT_DOUBLE_EQ(s.at(25000), 0.625);
  EXPECT_DOUBLE_EQ(s.at(50000), 0.25);
  EXPECT_DOUBLE_EQ(s.at(80000), 0.25);
  EXPECT_DOUBLE_EQ(constant_epsilon(0.3).at(0), 0.3);
  EXPECT_DOUBLE_EQ(constant_epsilon(0.3).at(1000000), 0.3);
  EpsilonSchedule up;
  up.start = 0.0;
  up.end = 1.0;
  up.steps = 4;
  EXPECT_DOUBLE_EQ(up.at(1), 0.25);
}

TEST(Epsilon, FromConfigValidates) {
  Config c;
  EXPECT_CONTAINS(error_of([&] { c.set("epsilon.schedule", std::string("cosine")); },
                           ErrorCode::InvalidArgument),
                  "epsilon.schedule");
  c.set("epsilon.schedule", std::string("constant"));
  EXPECT_CONTAINS(error_of([&] { c.set("epsilon.start", 1.5); }, ErrorCode::OutOfRange),
                  "epsilon.start");
  // The failed sets left the config as it was: a valid schedule that reads.
  EXPECT_EQ(c.get_string("epsilon.schedule"), "constant");
  EXPECT_FALSE(c.is_set("epsilon.start"));
  EXPECT_NO_THROW(epsilon_from_config(c));
}

TEST(Exploration, TiesBrokenUniformly) {
  Rng rng(5);
  const double q[4] = {1.0, 3.0, 3.0, 3.0};
  std::vector<int> count(4, 0);
  for (int i = 0; i < 30000; ++i) ++count[argmax_random_tie(q, 4, rng)];
  EXPECT_EQ(count[0], 0);
  for (int k = 1; k < 4; ++k) EXPECT_NEAR(count[k], 10000, 400);  // sd ~ 82
}

TEST(Exploration, UniqueMaximumTakesNoDraw) {
  Rng a(9), b(9);
  const double q[3] = {0.0, 2.0, 1.0};
  EXPECT_EQ(argmax_random_tie(q, 3, a), 1);
  EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(Exploration, EpsilonGreedyFrequencies) {
  Rng rng(11);
  const double q[4] = {0.0, 1.0, 0.0, 0.0};
  int best = 0;
  const int n = 40000;
  for (int i = 0; i < n; ++i) best += epsilon_greedy(q, 4, 0.4, rng) == 1;
  // P(best) = 0.6 + 0.4 / 4 = 0.7; sd of the count ~ 92
  EXPECT_NEAR(best, 0.7 * n, 460);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(epsilon_greedy(q, 4, 0.0, rng), 1);
}

TEST(MakeAgent, UnknownAlgorithmIsNamed) {
  const GridWorld w = GridWorld::scenario(1);
  try {
    make_agent("no_such_algorithm", w, Config{});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::UnknownName);
    EXPECT_NE(std::string(e.what()).find("'no_such_algorithm'"), std::string::npos);
  }
  // An out-of-range rate is refused where it is set (Config::set), so no agent sees it.
  Config bad;
  EXPECT_CONTAINS(error_of([&] { bad.set("alpha", 0.0); }, ErrorCode::OutOfRange), "'alpha'");
  EXPECT_FALSE(bad.is_set("alpha"));
}

TEST(Training, CurveHasProtocolPoints) {
  GridWorld w = GridWorld::scenario(1);
  auto agent = make_agent("q", w, Config{});
  TrainOptions o;
  o.steps = 2000;
  o.eval_every = 500;
  o.eval_episodes = 3;
  const auto curve = train(*agent, w, o);
  ASSERT_EQ(curve.size(), 5u);
  for (size_t k = 0; k < curve.size(); ++k) {
    EXPECT_EQ(curve[k].step, static_cast<int64_t>(500 * k));
    EXPECT_GE(curve[k].mean_return, -200.0);
    EXPECT_LE(curve[k].mean_return, 100.0);
  }
  // The first point evaluates the untrained (all-zero) table with evaluation stream 0.
  auto fresh = make_agent("q", w, Config{});
  Rng eval0(derive_seed(o.seed, 3, 0));
  EXPECT_EQ(curve[0].mean_return, evaluate_greedy(*fresh, w, o.eval_episodes, eval0));
  EXPECT_EQ(agent->steps(), 2000);
}

TEST(Training, SameSeedSameTableDifferentSeedDifferent) {
  GridWorld w = GridWorld::scenario(2);
  TrainOptions o;
  o.steps = 5000;
  o.eval_every = 1000;
  o.eval_episodes = 2;
  o.seed = 3;
  auto a = make_agent("q", w, Config{});
  auto b = make_agent("q", w, Config{});
  auto c = make_agent("q", w, Config{});
  const auto ca = train(*a, w, o);
  const auto cb = train(*b, w, o);
  o.seed = 4;
  train(*c, w, o);
  EXPECT_TRUE((a->q().array() == b->q().array()).all());
  EXPECT_FALSE((a->q().array() == c->q().array()).all());
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t k = 0; k < ca.size(); ++k) EXPECT_EQ(ca[k].mean_return, cb[k].mean_return);
}

TEST(Training, CallbackCanStop) {
  GridWorld w = GridWorld::scenario(1);
  auto agent = make_agent("q", w, Config{});
  TrainOptions o;
  o.steps = 10000;
  o.eval_every = 100;
  o.eval_episodes = 1;
  int calls = 0;
  const auto curve = train(*agent, w, o, [&](const EvalPoint&) { return ++calls < 3; });
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(curve.size(), 3u);
  EXPECT_EQ(agent->steps(), 200);
}

TEST(Training, EpisodeTruncatesAtMaxSteps) {
  GridWorld w = GridWorld::scenario(1);
  Rng rng(0);
  Episode ep(w);
  ep.reset(rng);
  Episode::Outcome o{};
  int steps = 0;
  while (ep.active()) {
    o = ep.step(0, rng);  // keep walking north: never reaches the goal
    ++steps;
  }
  EXPECT_EQ(steps, 200);
  EXPECT_TRUE(o.truncated);
  EXPECT_FALSE(o.terminated);
  EXPECT_THROW(ep.step(0, rng), Error);
}

// docs/protocol.md parameters (the defaults): Q-learning reaches the value-iteration optimum (94)
// on scenario 1 within 80,000 steps, for each of 5 seeds.
TEST(Training, QLearningReachesOptimumOnScenario1) {
  GridWorld w = GridWorld::scenario(1);
  const double optimum = solve(w, 0.99).optimal_return;
  ASSERT_EQ(optimum, 94.0);
  for (uint64_t seed = 0; seed < 5; ++seed) {
    auto agent = make_agent("q", w, Config{});
    TrainOptions o;
    o.seed = seed;
    const auto curve = train(*agent, w, o);
    ASSERT_EQ(curve.size(), 161u);
    EXPECT_EQ(curve.back().mean_return, optimum) << "seed " << seed;
  }
}

namespace {
// The same grid world, stepped through Environment::step: it does not declare itself
// deterministic, so train() neither tabulates it nor evaluates over tables.
class Untabulated : public Environment {
 public:
  explicit Untabulated(GridWorld& w) : w_(w) {}
  int32_t num_states() const override { return w_.num_states(); }
  int32_t num_actions() const override { return w_.num_actions(); }
  const Matrix& state_features() const override { return w_.state_features(); }
  const Matrix& action_features() const override { return w_.action_features(); }
  int32_t max_steps() const override { return w_.max_steps(); }
  int32_t reset(Rng& rng) override { return w_.reset(rng); }
  StepResult step(int32_t s, int32_t a, Rng& rng) override { return w_.step(s, a, rng); }

 private:
  GridWorld& w_;
};
}  // namespace

// The fused loop over a deterministic world's tables, and its greedy evaluation (which adds the
// return of a tie-free episode for the later episodes instead of walking them again), give every
// curve point and Q value of the general loop, bit for bit: early points (an all-zero table, ties
// everywhere) and late ones (a learned policy with no tie).
TEST(Training, TablesGiveTheGeneralLoopsNumbers) {
  for (const char* algo : {"q", "xsq", "sarsa"}) {
    for (int k : {1, 2}) {
      GridWorld w = GridWorld::scenario(k);
      ASSERT_TRUE(w.deterministic());
      Untabulated u(w);
      TrainOptions o;
      o.steps = 40000;
      o.eval_every = 1000;
      o.eval_episodes = 21;
      o.seed = 5;
      Config c;
      c.set("similarity", std::string("test_inverse_distance"));
      auto a = make_agent(algo, w, c, xsq_test::test_factory());
      auto b = make_agent(algo, w, c, xsq_test::test_factory());
      const auto ca = train(*a, w, o);
      const auto cb = train(*b, u, o);
      ASSERT_EQ(ca.size(), cb.size());
      for (size_t i = 0; i < ca.size(); ++i)
        EXPECT_EQ(ca[i].mean_return, cb[i].mean_return) << algo << " " << k << " point " << i;
      EXPECT_TRUE((a->q().array() == b->q().array()).all()) << algo << " " << k;
      // The comparison covers both kinds of evaluation: a random walk of the untrained table and
      // a learned greedy path.
      EXPECT_LT(ca.front().mean_return, 0.0) << algo << " " << k;
      EXPECT_GT(ca.back().mean_return, 0.0) << algo << " " << k;
    }
  }
}

namespace {
// A deterministic two-state chain whose action 1 in state 0 pays a reward that is not finite.
class BadRewardChain : public Environment, public FiniteModel {
 public:
  explicit BadRewardChain(double bad)
      : bad_(bad), xs_(Matrix::Zero(2, 1)), xa_(Matrix::Zero(2, 1)) {
    xs_(1, 0) = 1.0;
    xa_(1, 0) = 1.0;
  }
  int32_t num_states() const override { return 2; }
  int32_t num_actions() const override { return 2; }
  const Matrix& state_features() const override { return xs_; }
  const Matrix& action_features() const override { return xa_; }
  int32_t max_steps() const override { return 10; }
  int32_t reset(Rng&) override { return 0; }
  StepResult step(int32_t s, int32_t a, Rng&) override {
    std::vector<Outcome> out;
    outcomes(s, a, out);
    return {out[0].next_state, out[0].reward, out[0].terminated};
  }
  const FiniteModel* model() const override { return this; }
  bool deterministic() const override { return true; }
  void outcomes(int32_t s, int32_t a, std::vector<Outcome>& out) const override {
    out.clear();
    out.push_back({1.0, 1 - s, s == 0 && a == 1 ? bad_ : -1.0, false});
  }
  std::vector<StartState> start_distribution() const override { return {{0, 1.0}}; }

 private:
  double bad_;
  Matrix xs_, xa_;
};
}  // namespace

// A deterministic model with a reward that is not finite is not stepped through tables (whose
// loop does not check rewards): the update refuses it as it does for any environment.
TEST(Training, NonFiniteRewardOfADeterministicModelIsRefused) {
  for (const double bad : {std::nan(""), HUGE_VAL}) {
    BadRewardChain env(bad);
    for (const char* algo : {"q", "qlsmooth_act"}) {
      auto agent = make_agent(algo, env, Config{});
      TrainOptions o;
      o.steps = 100;
      o.eval_every = 0;
      EXPECT_CONTAINS(error_of([&] { train(*agent, env, o); }, ErrorCode::Numeric),
                      "reward is not finite")
          << algo;
    }
  }
}
