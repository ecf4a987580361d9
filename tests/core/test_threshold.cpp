// The threshold policies of docs/algorithms.md against hand-computed schedules.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_util.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/threshold.hpp"

using namespace xsq;

namespace {
using xsq::test::error_of;
ThresholdParams params(ThresholdKind kind) {
  ThresholdParams p;
  p.kind = kind;
  return p;
}

}  // namespace

TEST(Threshold, ConstantIsTheLiteralTable2Reading) {
  ThresholdParams p = params(ThresholdKind::Constant);
  p.delta0 = 0.8;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 0.8);
  EXPECT_EQ(t.delta(123456789), 0.8);
  EXPECT_EQ(t.lowest(), 0.8);
  EXPECT_EQ(t.lowest_from(5000), 0.8);
  EXPECT_EQ(t.cap(), -1);
}

TEST(Threshold, LinearRisingIsTheProtocolSchedule) {
  ThresholdPolicy t(params(ThresholdKind::Linear));  // defaults: 0.8 -> 1.0 over 10,000 steps
  EXPECT_EQ(t.delta(0), 0.8);
  EXPECT_DOUBLE_EQ(t.delta(2500), 0.85);
  EXPECT_DOUBLE_EQ(t.delta(5000), 0.9);
  EXPECT_DOUBLE_EQ(t.delta(9999), 0.99998);
  EXPECT_EQ(t.delta(10000), 1.0);
  EXPECT_EQ(t.delta(80000), 1.0);
  EXPECT_EQ(t.lowest(), 0.8);
  // Rising: what is still reachable from step t is delta(t) itself.
  EXPECT_DOUBLE_EQ(t.lowest_from(5000), 0.9);
  EXPECT_EQ(t.lowest_from(20000), 1.0);
}

TEST(Threshold, LinearFalling) {
  ThresholdParams p = params(ThresholdKind::Linear);
  p.delta0 = 0.9;
  p.delta_end = 0.5;
  p.steps = 4;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 0.9);
  EXPECT_DOUBLE_EQ(t.delta(1), 0.8);
  EXPECT_DOUBLE_EQ(t.delta(2), 0.7);
  EXPECT_DOUBLE_EQ(t.delta(3), 0.6);
  EXPECT_EQ(t.delta(4), 0.5);
  EXPECT_EQ(t.delta(5), 0.5);
  EXPECT_EQ(t.lowest(), 0.5);
  EXPECT_EQ(t.lowest_from(1), 0.5);  // falling: the end is still ahead
}

TEST(Threshold, LinearWithNoStepsStartsAtTheEnd) {
  ThresholdParams p = params(ThresholdKind::Linear);
  p.steps = 0;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 1.0);
}

TEST(Threshold, ExponentialHalvesTheGapEveryHalfLife) {
  ThresholdParams p = params(ThresholdKind::Exponential);
  p.delta0 = 0.9;
  p.delta_end = 0.5;
  p.half_life = 100;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 0.9);
  EXPECT_DOUBLE_EQ(t.delta(100), 0.7);
  EXPECT_DOUBLE_EQ(t.delta(200), 0.6);
  EXPECT_DOUBLE_EQ(t.delta(50), 0.5 + 0.4 / std::sqrt(2.0));
  EXPECT_EQ(t.lowest(), 0.5);
  EXPECT_EQ(t.lowest_from(100), 0.5);
  EXPECT_GE(t.delta(100000), 0.5);

  p.delta0 = 0.6;
  p.delta_end = 1.0;
  ThresholdPolicy up(p);
  EXPECT_DOUBLE_EQ(up.delta(100), 0.8);
  EXPECT_DOUBLE_EQ(up.delta(300), 0.95);
  EXPECT_DOUBLE_EQ(up.lowest_from(100), 0.8);
  EXPECT_EQ(up.lowest(), 0.6);
}

TEST(Threshold, RisingSchedulesAreMonotoneAndNeverPassTheirEnd) {
  // A neighbourhood built at lowest_from(t) must cover every later delta: non-decreasing values,
  // never above delta_end, including the rounding near the end of the ramp.
  for (const auto kind : {ThresholdKind::Linear, ThresholdKind::Exponential}) {
    for (const double d0 : {0.3, 0.7, 0.8, 0.1 + 0.2}) {
      ThresholdParams p = params(kind);
      p.delta0 = d0;
      p.delta_end = 1.0;
      p.steps = 7;
      p.half_life = 3.3;
      ThresholdPolicy t(p);
      double prev = 0.0;
      for (int64_t s = 0; s < 400; ++s) {
        const double d = t.delta(s);
        EXPECT_GE(d, prev) << to_string(kind) << " t=" << s;
        EXPECT_LE(d, 1.0);
        EXPECT_LE(t.lowest_from(s), d);
        prev = d;
      }
    }
  }
}

TEST(Threshold, KnnHasAFloorAndACap) {
  ThresholdParams p = params(ThresholdKind::Knn);
  p.k = 3;
  p.delta_floor = 0.6;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 0.6);
  EXPECT_EQ(t.delta(1000), 0.6);
  EXPECT_EQ(t.lowest(), 0.6);
  EXPECT_EQ(t.cap(), 3);
}

TEST(Threshold, TdFollowsTheMovingAverages) {
  ThresholdParams p = params(ThresholdKind::Td);
  p.delta_min = 0.5;
  p.fast = 0.5;
  p.slow = 0.25;
  p.iota = 1e-5;
  ThresholdPolicy t(p);
  EXPECT_EQ(t.delta(0), 0.5);  // both averages 0: the loosest threshold
  EXPECT_EQ(t.lowest(), 0.5);
  t.observe(2.0);  // e_fast = 1, e_slow = 0.5
  EXPECT_DOUBLE_EQ(t.e_fast(), 1.0);
  EXPECT_DOUBLE_EQ(t.e_slow(), 0.5);
  EXPECT_DOUBLE_EQ(t.delta(1), 0.5 + 0.5 * 1.0 / (1.5 + 1e-5));
  t.observe(0.0);  // e_fast = 0.5, e_slow = 0.375: errors calming down, looser
  EXPECT_DOUBLE_EQ(t.e_fast(), 0.5);
  EXPECT_DOUBLE_EQ(t.e_slow(), 0.375);
  EXPECT_DOUBLE_EQ(t.delta(2), 0.5 + 0.5 * 0.5 / (0.875 + 1e-5));
  EXPECT_LT(t.delta(2), 0.5 + 0.5 * 1.0 / (1.5 + 1e-5));
  EXPECT_EQ(t.lowest_from(2), 0.5);
  // Other policies ignore observe().
  ThresholdPolicy c(params(ThresholdKind::Constant));
  c.observe(10.0);
  EXPECT_EQ(c.delta(0), 0.8);
  EXPECT_EQ(c.e_fast(), 0.0);
}

TEST(Threshold, BadParametersNameTheirKey) {
  ThresholdParams p = params(ThresholdKind::Constant);
  p.delta0 = 1.5;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.delta"),
            std::string::npos);
  p = params(ThresholdKind::Linear);
  p.steps = -1;
  EXPECT_NE(
      error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.threshold.steps"),
      std::string::npos);
  p = params(ThresholdKind::Linear);
  p.delta_end = 0.0;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange)
                .find("xsq.threshold.delta_end"),
            std::string::npos);
  p = params(ThresholdKind::Exponential);
  p.half_life = 0.0;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange)
                .find("xsq.threshold.half_life"),
            std::string::npos);
  p = params(ThresholdKind::Knn);
  p.k = -1;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.threshold.k"),
            std::string::npos);
  p = params(ThresholdKind::Knn);
  p.delta_floor = -0.1;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange)
                .find("xsq.threshold.delta_floor"),
            std::string::npos);
  p = params(ThresholdKind::Td);
  p.fast = 0.0;
  EXPECT_NE(
      error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.threshold.fast"),
      std::string::npos);
  p = params(ThresholdKind::Td);
  p.iota = 0.0;
  EXPECT_NE(error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.iota"),
            std::string::npos);
  EXPECT_NE(
      error_of([] { parse_threshold_kind("cosine", "xsq.threshold"); }, ErrorCode::InvalidArgument)
          .find("xsq.threshold"),
      std::string::npos);
}

TEST(Threshold, ReadsItsKeysFromAConfig) {
  Config c;
  ThresholdParams d = threshold_params_from_config(c);  // docs/protocol.md defaults
  EXPECT_EQ(d.kind, ThresholdKind::Linear);
  EXPECT_EQ(d.delta0, 0.8);
  EXPECT_EQ(d.delta_end, 1.0);
  EXPECT_EQ(d.steps, 10000);
  EXPECT_EQ(d.iota, 1e-5);
  c.set_assignment("xsq.threshold=td");
  c.set_assignment("xsq.threshold.delta_min=0.7");
  c.set_assignment("xsq.threshold.fast=0.2");
  c.set_assignment("xsq.threshold.slow=0.01");
  c.set_assignment("xsq.threshold.k=5");
  c.set_assignment("xsq.threshold.half_life=10");
  c.set_assignment("xsq.threshold.delta_floor=0.3");
  const ThresholdParams p = threshold_params_from_config(c);
  EXPECT_EQ(p.kind, ThresholdKind::Td);
  EXPECT_EQ(p.delta_min, 0.7);
  EXPECT_EQ(p.fast, 0.2);
  EXPECT_EQ(p.slow, 0.01);
  EXPECT_EQ(p.k, 5);
  EXPECT_EQ(p.half_life, 10.0);
  EXPECT_EQ(p.delta_floor, 0.3);
  EXPECT_THROW(c.set_assignment("xsq.threshold=bogus"), Error);
  EXPECT_EQ(threshold_params_from_config(c).kind, ThresholdKind::Td);  // unchanged
}

TEST(Threshold, VisitsByHandAfterKVisits) {
  ThresholdParams p = params(ThresholdKind::Visits);
  p.delta0 = 0.6;
  p.delta_end = 1.0;
  p.n_conf = 20;
  ThresholdPolicy t(p);
  EXPECT_TRUE(t.per_pair());
  EXPECT_EQ(t.delta_for_visits(0), 0.6);
  EXPECT_DOUBLE_EQ(t.delta_for_visits(5), 0.7);
  EXPECT_DOUBLE_EQ(t.delta_for_visits(10), 0.8);
  EXPECT_DOUBLE_EQ(t.delta_for_visits(19), 0.98);
  EXPECT_EQ(t.delta_for_visits(20), 1.0);
  EXPECT_EQ(t.delta_for_visits(1000000), 1.0);
  EXPECT_EQ(t.delta(12345), 0.6);  // a pair never visited
  EXPECT_EQ(t.lowest(), 0.6);
  EXPECT_EQ(t.lowest_from(100), 0.6);  // over every pair
  EXPECT_DOUBLE_EQ(t.lowest_from_visits(10), 0.8);
  EXPECT_EQ(t.cap(), -1);
  // Falling: 0.9 -> 0.5, clamped at 0.5; a pair can still reach the lowest.
  p.delta0 = 0.9;
  p.delta_end = 0.5;
  p.n_conf = 4;
  ThresholdPolicy f(p);
  EXPECT_DOUBLE_EQ(f.delta_for_visits(1), 0.8);
  EXPECT_DOUBLE_EQ(f.delta_for_visits(3), 0.6);
  EXPECT_EQ(f.delta_for_visits(4), 0.5);
  EXPECT_EQ(f.lowest_from_visits(1), 0.5);
  EXPECT_FALSE(ThresholdPolicy(params(ThresholdKind::Constant)).per_pair());
}

TEST(Threshold, VisitsWithEqualEndsOrAHugeNConfIsConstant) {
  ThresholdParams p = params(ThresholdKind::Visits);
  p.delta0 = 0.8;
  p.delta_end = 0.8;
  ThresholdPolicy same(p);
  for (int64_t n : {0, 1, 7, 20, 21, 1000000}) {
    EXPECT_EQ(same.delta_for_visits(n), 0.8);
    EXPECT_EQ(same.lowest_from_visits(n), 0.8);
  }
  p.delta_end = 1.0;
  p.n_conf = int64_t{1} << 60;
  ThresholdPolicy huge(p);
  EXPECT_EQ(huge.delta_for_visits(0), 0.8);
  EXPECT_NEAR(huge.delta_for_visits(1000000), 0.8, 1e-12);
}

TEST(Threshold, VisitsKeysAndRanges) {
  ThresholdParams p = params(ThresholdKind::Visits);
  EXPECT_EQ(p.n_conf, 20);
  p.n_conf = 0;
  EXPECT_NE(
      error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange).find("xsq.threshold.n_conf"),
      std::string::npos);
  p.n_conf = 5;
  p.delta_end = 0.0;
  error_of([&] { ThresholdPolicy t(p); }, ErrorCode::OutOfRange);
  Config c;
  c.set("xsq.threshold", std::string("visits"));
  c.set("xsq.threshold.n_conf", int64_t{7});
  const ThresholdParams r = threshold_params_from_config(c);
  EXPECT_EQ(r.kind, ThresholdKind::Visits);
  EXPECT_EQ(r.n_conf, 7);
  EXPECT_STREQ(to_string(ThresholdKind::Visits), "visits");
}
