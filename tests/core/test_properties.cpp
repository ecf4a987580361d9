// Properties a plausible bug would break without failing a hand-computed example: the threshold
// schedules never go below the bound their neighbourhoods are built for, the td policy averages
// |td| (not td), the training loop's random streams are the documented ones, similarity values
// outside [0, 1] are refused, and QS-Learning reports only pairs it updates.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/q_learning.hpp"
#include "algorithms/qs_learning.hpp"
#include "algorithms/xsq_learning.hpp"
#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/threshold.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::error_of;
using xsq_test::id_features;
using xsq_test::Table;

namespace {

EpsilonSchedule constant_epsilon(double e) {
  EpsilonSchedule s;
  s.kind = EpsilonSchedule::Kind::Constant;
  s.start = e;
  s.end = e;
  s.steps = 0;
  return s;
}

ThresholdParams schedule(ThresholdKind kind, double delta0, double delta_end, int64_t steps,
                         double half_life) {
  ThresholdParams p;
  p.kind = kind;
  p.delta0 = delta0;
  p.delta_end = delta_end;
  p.steps = steps;
  p.half_life = half_life;
  p.k = 8;
  p.delta_floor = 0.5;
  p.delta_min = 0.5;
  p.fast = 0.1;
  p.slow = 0.001;
  p.iota = 1e-5;
  return p;
}

XsqParams xsq_params(const ThresholdParams& threshold) {
  XsqParams p;
  p.clip = 0.4;
  p.iota = 1e-5;
  p.propagation = Propagation::Target;
  p.threshold = threshold;
  return p;
}

// A similarity that is 1 for identical features and `off` for every other pair, unchecked.
class ConstantOff final : public Similarity {
 public:
  explicit ConstantOff(double off) : off_(off) {}
  std::string name() const override { return "test_constant_off"; }
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      const bool same = xsq_test::norm_of_difference(p.state, batch[i].state, p.state_len) == 0 &&
                        xsq_test::norm_of_difference(p.action, batch[i].action, p.action_len) == 0;
      out[i] = same ? 1.0 : off_;
    }
  }

 private:
  double off_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Threshold schedules stay within [lowest(), max(delta0, delta_end)] and never go below
// lowest_from(t) at a later step.

TEST(ThresholdProperty, SchedulesNeverLeaveTheirBounds) {
  // A case where rounding alone takes the exponential schedule below delta0 at t = 0: unclamped,
  // 1.0 + (0.4591322498938269 - 1.0) * 2^0 evaluates to 0.45913224989382684.
  std::vector<ThresholdParams> cases = {
      schedule(ThresholdKind::Exponential, 0.4591322498938269, 1.0, 0, 38.3)};
  Rng rng(20261215);
  for (int i = 0; i < 400; ++i) {
    const double a = 0.01 + 0.99 * rng.uniform();
    const double b = 0.01 + 0.99 * rng.uniform();
    const auto steps = static_cast<int64_t>(rng.bounded(50000));
    const double half_life = 0.5 + 20000.0 * rng.uniform();
    cases.push_back(schedule(ThresholdKind::Linear, a, b, steps, half_life));
    cases.push_back(schedule(ThresholdKind::Exponential, a, b, steps, half_life));
    cases.push_back(schedule(ThresholdKind::Constant, a, b, steps, half_life));
  }
  const std::vector<int64_t> ts = {0, 1, 2, 3, 7, 38, 100, 999, 5000, 49999, 50000, 1000000};
  for (const auto& p : cases) {
    const ThresholdPolicy policy(p);
    const double hi = std::max(p.delta0, p.delta_end);
    for (const int64_t t : ts) {
      const double d = policy.delta(t);
      EXPECT_GE(d, policy.lowest())
          << to_string(p.kind) << " delta0 " << p.delta0 << " end " << p.delta_end << " t " << t;
      EXPECT_LE(d, p.kind == ThresholdKind::Constant ? p.delta0 : hi);
      for (const int64_t later : ts)
        if (later >= t) {
          EXPECT_GE(policy.delta(later), policy.lowest_from(t));
        }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The td policy absorbs |td|: after a step with td = -5 both averages are rate * 5.

TEST(ThresholdProperty, TdPolicyAveragesTheAbsoluteError) {
  ThresholdParams tp = schedule(ThresholdKind::Td, 0.8, 1.0, 0, 1.0);
  tp.delta_min = 0.5;
  tp.fast = 0.1;
  tp.slow = 0.001;
  tp.iota = 1e-5;
  // Two states, one action, similarity 0.9 between them; greedy; alpha 0.5, gamma 0.
  auto f = std::make_shared<Table>(1, std::vector<std::vector<double>>{{1.0, 0.9}, {0.9, 1.0}});
  XSQLearning a(id_features(2), id_features(1), 0.5, 0.0, constant_epsilon(0.0), f, xsq_params(tp));
  a.q()(0, 0) = 5.0;
  a.update({0, 0, 0.0, 1, true});  // y = 0, td = -5
  EXPECT_DOUBLE_EQ(a.threshold().e_fast(), 0.1 * 5.0);
  EXPECT_DOUBLE_EQ(a.threshold().e_slow(), 0.001 * 5.0);
  const double expected = 0.5 + 0.5 * 0.5 / (0.5 + 0.005 + 1e-5);
  EXPECT_DOUBLE_EQ(a.threshold().delta(1), expected);
  // A second step with td = +2 from Q(0,0) = 2.5: the averages move toward 2 from above.
  a.q()(0, 0) = -2.0;
  a.update({0, 0, 0.0, 1, true});
  EXPECT_DOUBLE_EQ(a.threshold().e_fast(), 0.5 + 0.1 * (2.0 - 0.5));
  EXPECT_DOUBLE_EQ(a.threshold().e_slow(), 0.005 + 0.001 * (2.0 - 0.005));
}

// ---------------------------------------------------------------------------------------------
// The training loop's streams: exploration from derive_seed(seed, 1), the environment's dynamics
// from derive_seed(seed, 2), evaluation k from derive_seed(seed, 3, k).

TEST(TrainingStreams, CallbackEnvironmentSeesTheDocumentedStreams) {
  const int32_t n_states = 5, n_actions = 3;
  std::vector<uint64_t> seen_dynamics;
  std::vector<int32_t> seen_actions;
  CallbackEnvironment env(
      id_features(n_states), id_features(n_actions), 4,
      [&](Rng& rng) {
        seen_dynamics.push_back(rng.next_u64());
        return int32_t{0};
      },
      [&](int32_t s, int32_t a, Rng& rng) {
        seen_dynamics.push_back(rng.next_u64());
        seen_actions.push_back(a);
        return StepResult{(s + 1) % n_states, -1.0, false};
      });
  QLearning agent(n_states, n_actions, 0.1, 0.9, constant_epsilon(1.0));
  TrainOptions o;
  o.steps = 50;
  o.eval_every = 0;
  o.seed = 77;
  train(agent, env, o);

  // Dynamics: one draw per reset (the first, then every 4 steps at truncation) and per step, all
  // from one stream.
  Rng dynamics(derive_seed(77, 2));
  ASSERT_EQ(seen_dynamics.size(), 50u + 1u + 12u);  // 50 steps, 1 + floor(50 / 4) resets
  for (size_t i = 0; i < seen_dynamics.size(); ++i)
    EXPECT_EQ(seen_dynamics[i], dynamics.next_u64()) << "draw " << i;
  // Exploration at epsilon 1: one uniform draw (always below 1), then a uniform action.
  Rng explore(derive_seed(77, 1));
  ASSERT_EQ(seen_actions.size(), 50u);
  for (size_t i = 0; i < seen_actions.size(); ++i) {
    EXPECT_LT(explore.uniform(), 1.0);
    EXPECT_EQ(seen_actions[i], static_cast<int32_t>(explore.bounded(n_actions))) << "step " << i;
  }

  // Evaluation k draws from its own stream: with no learning steps and one evaluation at the
  // start, the first draw is evaluation 0's reset, the last the training episode's first reset.
  seen_dynamics.clear();
  o.steps = 0;
  o.eval_every = 1;
  o.eval_episodes = 1;
  o.eval_at_start = true;
  train(agent, env, o);
  ASSERT_EQ(seen_dynamics.size(), 1u + 4u + 1u);  // evaluation: reset + 4 steps; then one reset
  EXPECT_EQ(seen_dynamics.front(), Rng(derive_seed(77, 3, 0)).next_u64());
  EXPECT_EQ(seen_dynamics.back(), Rng(derive_seed(77, 2)).next_u64());
}

TEST(TrainingStreams, GoldenValuesOfTheDerivation) {
  // Pinned outputs: a change of SplitMix64, xoshiro256** or derive_seed changes every result.
  Rng explore(derive_seed(0, 1)), dynamics(derive_seed(0, 2)), eval0(derive_seed(0, 3, 0));
  EXPECT_NE(derive_seed(0, 1), derive_seed(0, 2));
  EXPECT_EQ(explore.next_u64(), UINT64_C(18338300823612828267));
  EXPECT_EQ(dynamics.next_u64(), UINT64_C(14941734626857451799));
  EXPECT_EQ(eval0.next_u64(), UINT64_C(14087582612654015150));
}

TEST(TrainingStreams, GoldenChecksumOfASlipRun) {
  // Scenario 1 of map A (the first release's map, where the values were pinned) with slip 0.2,
  // Q-learning, 5000 steps, seed 11: the sum of the table and the last point of the curve are
  // pinned (a change of any stream or of the slip draw changes them).
  GridOptions g = scenario_options(1);
  g.slip = 0.2;
  GridWorld w(xsq::test::map_a(), g);
  EpsilonSchedule eps;
  eps.kind = EpsilonSchedule::Kind::Linear;
  eps.start = 1.0;
  eps.end = 0.25;
  eps.steps = 5000;
  QLearning agent(w.num_states(), w.num_actions(), 0.1, 0.99, eps);
  TrainOptions o;
  o.steps = 5000;
  o.eval_every = 5000;
  o.eval_episodes = 5;
  o.seed = 11;
  const auto curve = train(agent, w, o);
  ASSERT_EQ(curve.size(), 2u);
  EXPECT_EQ(agent.q().sum(), 0x1.4c902fc2f84aep+9);           // 665.126...
  EXPECT_EQ(curve.back().mean_return, 0x1.6733333333333p+6);  // 89.8
}

// ---------------------------------------------------------------------------------------------
// Similarity values outside [0, 1] stop the step before any write.

TEST(SimilarityValues, OutOfRangeValuesAreRefusedWithTheTableUnchanged) {
  for (const double bad : {1.2, 1.0000000000000002, -0.1, -1e-300}) {
    auto f = std::make_shared<ConstantOff>(bad);
    XSQLearning x(id_features(3), id_features(2), 0.5, 0.9, constant_epsilon(0.0), f,
                  xsq_params(schedule(ThresholdKind::Constant, 0.1, 1.0, 0, 1.0)));
    QSLearning q(id_features(3), id_features(2), 0.5, 0.9, constant_epsilon(0.0), f);
    for (Agent* a : {static_cast<Agent*>(&x), static_cast<Agent*>(&q)}) {
      a->q().setConstant(1.0);
      const QTable before = a->q();
      const std::string msg = error_of(
          [&] {
            a->update({0, 0, 1.0, 1, false});
          },
          ErrorCode::Numeric);
      EXPECT_NE(msg.find("test_constant_off"), std::string::npos) << msg;
      EXPECT_NE(msg.find("not in [0, 1]"), std::string::npos) << msg;
      EXPECT_EQ(a->q(), before) << a->algorithm() << " with " << bad;
      EXPECT_EQ(a->steps(), 0) << a->algorithm();
    }
  }
  // The bounds themselves are accepted.
  for (const double ok : {0.0, 1.0}) {
    QSLearning q(id_features(3), id_features(2), 0.5, 0.9, constant_epsilon(0.0),
                 std::make_shared<ConstantOff>(ok));
    q.update({0, 0, 1.0, 1, false});
    EXPECT_EQ(q.steps(), 1);
  }
}

// ---------------------------------------------------------------------------------------------
// QS-Learning's observer sees exactly the pairs the dense update changes (sigma > 0).

TEST(QsObserver, ReportsOnlyPairsWithPositiveSimilarity) {
  // The hand-computed example of Qs.DenseUpdateByHand: from pair 0, sigma 0.5, 0.25 and 0.
  auto f = std::make_shared<Table>(2, std::vector<std::vector<double>>{{1.0, 0.5, 0.25, 0.0},
                                                                       {0.5, 1.0, 0.1, 0.1},
                                                                       {0.25, 0.1, 1.0, 0.1},
                                                                       {0.0, 0.1, 0.1, 1.0}});
  QSLearning a(id_features(2), id_features(2), 0.5, 0.5, constant_epsilon(0.0), f);
  a.q()(1, 0) = 2.0;
  a.q()(1, 1) = 4.0;
  std::vector<PropagationEvent> events;
  a.set_observer([&](const PropagationEvent& e) { events.push_back(e); });
  a.update({0, 0, 1.0, 1, false});  // y = 1 + 0.5 * 4 = 3
  ASSERT_EQ(events.size(), 2u);     // pairs (0,1) and (1,0); (1,1) has sigma 0, (0,0) is the step
  for (const auto& e : events) {
    EXPECT_GT(e.weight, 0.0);
    EXPECT_FALSE(e.neighbour_state == 1 && e.neighbour_action == 1);
    EXPECT_FALSE(e.neighbour_state == 0 && e.neighbour_action == 0);
    EXPECT_DOUBLE_EQ(e.y, 3.0);
    EXPECT_DOUBLE_EQ(e.td, 3.0);
    EXPECT_DOUBLE_EQ(e.new_q, e.old_q + 0.5 * e.weight * (3.0 - e.old_q));
  }
  EXPECT_EQ(a.q()(1, 1), 4.0);
}
