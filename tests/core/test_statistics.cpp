// The statistics beside the paper's means (statistics.hpp, docs/protocol.md "Statistics"): steps to
// a level with censoring, quantiles, the seeded bootstrap, Wilson intervals, the Wilcoxon
// signed-rank test, Holm's correction and the verdict rule (the tables:
// test_statistics_tables.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/error.hpp"
#include "xsq/experiment/statistics.hpp"

using namespace xsq;

namespace {

using xsq::test::code_of;

}  // namespace

// ---------------------------------------------------------------------------------------------
// Steps to a level

TEST(StepsToLevel, FirstPointFromWhichTheCurveStaysAtOrAboveTheLevel) {
  const LevelReach r = steps_to_level({-200, 50, 92, 95, 94}, 500, 91.06);
  EXPECT_TRUE(r.reached);
  EXPECT_EQ(r.index, 2u);
  EXPECT_EQ(r.step, 1000);
}

TEST(StepsToLevel, ADipBelowTheLevelAfterReachingItRestartsTheCount) {
  // At L at point 1, below it at point 2, back for good from point 3.
  const LevelReach r = steps_to_level({-200, 95, 80, 93, 94}, 500, 91.06);
  EXPECT_TRUE(r.reached);
  EXPECT_EQ(r.index, 3u);
  EXPECT_EQ(r.step, 1500);
}

TEST(StepsToLevel, ARunThatNeverGetsThereIsCensoredAtTheBudget) {
  // Above L at point 1 but below it at the last point: not reached, the last point's step.
  const LevelReach r = steps_to_level({-200, 95, 80}, 500, 91.06);
  EXPECT_FALSE(r.reached);
  EXPECT_EQ(r.index, 2u);
  EXPECT_EQ(r.step, 1000);
  const LevelReach never = steps_to_level({-200, -200, -200, -200}, 500, 0.0);
  EXPECT_FALSE(never.reached);
  EXPECT_EQ(never.step, 1500);
}

TEST(StepsToLevel, TiesWithTheLevelCountAsReached) {
  // R >= L: a curve exactly at L from the start reaches it at step 0.
  const LevelReach r = steps_to_level({91, 91, 91}, 500, 91.0);
  EXPECT_TRUE(r.reached);
  EXPECT_EQ(r.step, 0);
  // Only the last point at L: reached there (not censored).
  const LevelReach last = steps_to_level({-200, 90.99, 91}, 500, 91.0);
  EXPECT_TRUE(last.reached);
  EXPECT_EQ(last.index, 2u);
}

TEST(StepsToLevel, ReadsTheStepsOfATrainingCurve) {
  const std::vector<EvalPoint> curve = {{0, -200}, {300, 10}, {700, 95}, {1000, 96}};
  const LevelReach r = steps_to_level(curve, 91.06);
  EXPECT_TRUE(r.reached);
  EXPECT_EQ(r.step, 700);
  EXPECT_EQ(code_of([] { steps_to_level(std::vector<double>{}, 500, 1.0); }),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] { steps_to_level({1.0, NAN}, 500, 1.0); }), ErrorCode::InvalidArgument);
}

TEST(LevelSpec, ParsesAndPrintsEveryForm) {
  EXPECT_EQ(parse_level_spec("default").kind, LevelSpec::Kind::Default);
  EXPECT_EQ(parse_level_spec("none").kind, LevelSpec::Kind::None);
  const LevelSpec v = parse_level_spec("-13.5");
  EXPECT_EQ(v.kind, LevelSpec::Kind::Value);
  EXPECT_EQ(v.value, -13.5);
  const LevelSpec d = parse_level_spec("optimum-1");
  EXPECT_EQ(d.kind, LevelSpec::Kind::OptimumMinus);
  EXPECT_EQ(d.value, 1.0);
  for (const char* text :
       {"default", "none", "91", "-13.5", "-150", "1e-20", "optimum-1", "optimum-0.5"})
    EXPECT_EQ(level_spec_text(parse_level_spec(text)), text);
  for (const char* bad : {"", "nan", "inf", "abc", "optimum", "optimum-", "optimum--1", "optimum-x",
                          "91 ", "optimum+1"})
    EXPECT_EQ(code_of([&] { parse_level_spec(bad); }), ErrorCode::InvalidArgument) << bad;
}

TEST(LevelSpec, TheDefaultIsOnePercentOfTheRangeBelowTheOptimum) {
  const LevelSpec def;
  // Grid world scenario 1: 94 - 0.01 x (94 - (-200)) = 91.06.
  EXPECT_NEAR(*resolve_level(def, 94.0, std::nullopt, -200.0), 91.06, 1e-12);
  EXPECT_NEAR(*resolve_level(def, 81.0, std::nullopt, -200.0), 78.19, 1e-12);
  // An optimum without a failure return: 1 % of |optimum| below it.
  EXPECT_NEAR(*resolve_level(def, -13.0, std::nullopt, std::nullopt), -13.13, 1e-12);
  // No optimum: the reference return; neither: none.
  EXPECT_EQ(*resolve_level(def, std::nullopt, -110.0, std::nullopt), -110.0);
  EXPECT_FALSE(resolve_level(def, std::nullopt, std::nullopt, -200.0));
  EXPECT_EQ(*resolve_level(parse_level_spec("optimum-1"), 94.0, std::nullopt, -200.0), 93.0);
  EXPECT_FALSE(resolve_level(parse_level_spec("optimum-1"), std::nullopt, -110.0, std::nullopt));
  EXPECT_EQ(*resolve_level(parse_level_spec("5"), std::nullopt, std::nullopt, std::nullopt), 5.0);
  EXPECT_FALSE(resolve_level(parse_level_spec("none"), 94.0, std::nullopt, -200.0));
}

// ---------------------------------------------------------------------------------------------
// Robust summaries

TEST(Quantiles, LinearInterpolationType7) {
  // {1, 2, 3, 4}: h = 3q; q1 at h = 0.75: 1.75; median 2.5; q3 at h = 2.25: 3.25 (numpy's).
  const Quartiles q = quartiles({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(q.q1, 1.75);
  EXPECT_DOUBLE_EQ(q.median, 2.5);
  EXPECT_DOUBLE_EQ(q.q3, 3.25);
  EXPECT_DOUBLE_EQ(median({5, 1, 3}), 3.0);
  EXPECT_DOUBLE_EQ(quantile({7}, 0.9), 7.0);
  EXPECT_EQ(code_of([] { quantile({}, 0.5); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] { quantile({1.0}, 1.5); }), ErrorCode::InvalidArgument);
}

TEST(Bootstrap, ReproducibleFromItsSeed) {
  const std::vector<double> x = {3500, 4000, 4000, 5500, 6000, 9000, 12000, 80000, 4500, 5000};
  const Interval a = bootstrap_ci(x, BootstrapStatistic::Mean);
  const Interval b = bootstrap_ci(x, BootstrapStatistic::Mean);
  EXPECT_EQ(a.lo, b.lo);  // the same numbers twice, bit for bit
  EXPECT_EQ(a.hi, b.hi);
  const Interval c = bootstrap_ci(x, BootstrapStatistic::Mean, kBootstrapSeed + 1);
  EXPECT_TRUE(c.lo != a.lo || c.hi != a.hi);  // another seed, other resamples
  // A percentile interval around the sample mean (13,350), inside the sample's range.
  EXPECT_LT(a.lo, 13350.0);
  EXPECT_GT(a.hi, 13350.0);
  EXPECT_GE(a.lo, 3500.0);
  EXPECT_LE(a.hi, 80000.0);
  const Interval m = bootstrap_ci(x, BootstrapStatistic::Median);
  EXPECT_EQ(m.lo, bootstrap_ci(x, BootstrapStatistic::Median).lo);
  EXPECT_LE(m.lo, 5250.0);
  EXPECT_GE(m.hi, 5250.0);
  // A constant sample: exactly its value.
  const Interval k = bootstrap_ci({94, 94, 94}, BootstrapStatistic::Mean);
  EXPECT_EQ(k.lo, 94.0);
  EXPECT_EQ(k.hi, 94.0);
  EXPECT_EQ(code_of([] { bootstrap_ci({}, BootstrapStatistic::Mean); }),
            ErrorCode::InvalidArgument);
}

TEST(Bootstrap, PinnedValues) {
  // The seeded stream (Rng(20240229), bounded(n) per index) fixes every interval: these values are
  // what every machine and thread count gives; a change to the Rng, the draw or the percentile
  // rule changes them.
  const std::vector<double> x = {3500, 4000, 4000, 5500, 6000, 9000, 12000, 80000, 4500, 5000};
  const Interval a = bootstrap_ci(x, BootstrapStatistic::Mean);
  const Interval m = bootstrap_ci(x, BootstrapStatistic::Median);
  EXPECT_EQ(a.lo, 4800.0);
  EXPECT_EQ(a.hi, 28700.0);
  EXPECT_EQ(m.lo, 4000.0);
  EXPECT_EQ(m.hi, 9000.0);
}

TEST(Wilson, MatchesAHandComputation) {
  // k = 2, n = 20, z = 1.959963984540054, z^2 = 3.841458820694124: p = 0.1,
  // centre = (0.1 + z^2/40) / (1 + z^2/20) = 0.19603647 / 1.19207294 = 0.16445,
  // half = z sqrt(0.09/20 + z^2/1600) / 1.19207294 = 0.13658: [0.027866, 0.301034] (Newcombe's
  // published 0.0279 to 0.3010).
  const Interval w = wilson_interval(2, 20);
  EXPECT_NEAR(w.lo, 0.027866481213768224, 1e-12);
  EXPECT_NEAR(w.hi, 0.3010336452284873, 1e-12);
  // k = 0: [0, (z^2/n) / (1 + z^2/n)] = [0, 0.161125]; k = n mirrors it.
  const Interval none = wilson_interval(0, 20);
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_NEAR(none.hi, 0.16112515805281938, 1e-12);
  const Interval all = wilson_interval(20, 20);
  EXPECT_NEAR(all.lo, 0.8388748419471806, 1e-12);
  EXPECT_EQ(all.hi, 1.0);
  EXPECT_EQ(code_of([] { wilson_interval(1, 0); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] { wilson_interval(3, 2); }), ErrorCode::InvalidArgument);
}

TEST(RobustSummary, MeanSdQuartilesAndInterval) {
  const RobustSummary r = robust_summary({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(r.mean, 2.5);
  EXPECT_NEAR(r.sd, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(r.quartiles.median, 2.5);
  EXPECT_LE(r.mean_ci.lo, 2.5);
  EXPECT_GE(r.mean_ci.hi, 2.5);
}

// ---------------------------------------------------------------------------------------------
// Paired comparisons

TEST(Wilcoxon, ExactPValueOfASmallSampleByHand) {
  // d = {1, -2, 3, 4, 5}: no ties, ranks 1..5, W+ = 1 + 3 + 4 + 5 = 13, W- = 2. Under the null
  // each of the 2^5 = 32 sign patterns is equally likely; W+ >= 13 is W- <= 2: the subsets of
  // {1..5} with sum <= 2 are {}, {1}, {2}: 3 of 32. Two-sided p = 2 x 3/32 = 0.1875 (scipy's
  // wilcoxon([1, -2, 3, 4, 5]) gives 0.1875).
  const WilcoxonResult r = wilcoxon_signed_rank({1, -2, 3, 4, 5});
  EXPECT_TRUE(r.exact);
  EXPECT_EQ(r.n, 5u);
  EXPECT_DOUBLE_EQ(r.w_plus, 13.0);
  EXPECT_DOUBLE_EQ(r.w_minus, 2.0);
  EXPECT_DOUBLE_EQ(r.p, 0.1875);
  // Six negative differences: W+ = 0, P(W+ <= 0) = 1/64, p = 2/64 = 0.03125.
  EXPECT_DOUBLE_EQ(wilcoxon_signed_rank({-1, -2, -3, -4, -5, -6}).p, 0.03125);
  // Every difference 0: nothing to test, p = 1.
  EXPECT_EQ(wilcoxon_signed_rank({0, 0, 0}).p, 1.0);
  EXPECT_EQ(wilcoxon_signed_rank({0, 0, 0}).n, 0u);
}

TEST(Wilcoxon, NormalApproximationWithTiesZerosAndContinuity) {
  // d = {1, 1, -1, 2, 2, 2, 0}: the 0 is dropped (n = 6); |d| = 1, 1, 1 share ranks 1-3 (average
  // 2), |d| = 2, 2, 2 ranks 4-6 (average 5). W+ = 2 + 2 + 5 + 5 + 5 = 19, W- = 2.
  // Mean n(n+1)/4 = 10.5; variance 6 x 7 x 13 / 24 - ((27 - 3) + (27 - 3)) / 48 = 22.75 - 1 =
  // 21.75; z = (|19 - 10.5| - 0.5) / sqrt(21.75) = 8 / 4.66369 = 1.715380;
  // p = erfc(z / sqrt 2) = 0.0862756 (scipy: wilcoxon(d, correction=True, method="approx")).
  const WilcoxonResult r = wilcoxon_signed_rank({1, 1, -1, 2, 2, 2, 0});
  EXPECT_FALSE(r.exact);
  EXPECT_EQ(r.n, 6u);
  EXPECT_DOUBLE_EQ(r.w_plus, 19.0);
  EXPECT_DOUBLE_EQ(r.w_minus, 2.0);
  EXPECT_NEAR(r.p, 0.08627556958252945, 1e-12);
  // More than kWilcoxonExactMax differences without ties: the normal approximation.
  std::vector<double> many;
  for (int k = 1; k <= 60; ++k) many.push_back(k % 3 == 0 ? -k : k);
  EXPECT_FALSE(wilcoxon_signed_rank(many).exact);
}

TEST(Holm, AdjustsAHandExample) {
  // p = {0.01, 0.04, 0.03, 0.005}, m = 4. Ascending: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03,
  // 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> max(0.06, 0.04) = 0.06 (step-down monotonicity).
  const std::vector<double> adj = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adj.size(), 4u);
  EXPECT_NEAR(adj[0], 0.03, 1e-15);
  EXPECT_NEAR(adj[1], 0.06, 1e-15);
  EXPECT_NEAR(adj[2], 0.06, 1e-15);
  EXPECT_NEAR(adj[3], 0.02, 1e-15);
  // Capped at 1.
  const std::vector<double> capped = holm_adjust({0.5, 0.6});
  EXPECT_EQ(capped[0], 1.0);
  EXPECT_EQ(capped[1], 1.0);
  EXPECT_TRUE(holm_adjust({}).empty());
}

TEST(PairedDifference, VerdictRule) {
  // Eight pairs, every algorithm run 2000 steps sooner: W+ = 0; ties -> normal approximation,
  // variance 8 x 9 x 17/24 - (8^3 - 8)/48 = 51 - 10.5 = 40.5, z = (18 - 0.5)/sqrt(40.5) = 2.750,
  // p = 0.00596.
  const std::vector<double> ref = {3000, 3500, 3000, 4000, 3000, 3500, 3000, 4000};
  std::vector<double> fast;
  for (double v : ref) fast.push_back(v - 2000);
  PairedDifference d = paired_difference(fast, ref);
  EXPECT_EQ(d.pairs, 8u);
  EXPECT_EQ(d.median, -2000.0);
  EXPECT_EQ(d.median_ci.lo, -2000.0);
  EXPECT_EQ(d.median_ci.hi, -2000.0);
  EXPECT_NEAR(d.test.p, 0.005962078532093712, 1e-12);
  EXPECT_EQ(step_verdict(d), Verdict::Faster);
  EXPECT_STREQ(verdict_text(step_verdict(d)), "faster");
  d.p_holm = 0.2;  // not significant after the correction
  EXPECT_EQ(step_verdict(d), Verdict::NoDifference);
  EXPECT_STREQ(verdict_text(Verdict::NoDifference), "no detectable difference");
  EXPECT_EQ(step_verdict(paired_difference(ref, fast)), Verdict::Slower);
  // The same runs: no difference at all.
  EXPECT_EQ(step_verdict(paired_difference(ref, ref)), Verdict::NoDifference);
  // A median difference of 0 with a significant test takes the test's direction (W+ - W-): 11 of
  // 20 pairs equal, 9 lower by 6..14 (exact: W+ = 0, p = 2/2^9 = 0.0039).
  std::vector<double> x(20, 94.0), y(20, 94.0);
  for (int k = 0; k < 9; ++k) x[static_cast<size_t>(k)] = 80.0 + k;
  PairedDifference r = paired_difference(x, y);
  EXPECT_EQ(r.median, 0.0);
  EXPECT_LT(r.test.p, 0.05);
  EXPECT_EQ(r.direction(), -1);
  EXPECT_TRUE(settles_lower(r));
  EXPECT_FALSE(settles_lower(paired_difference(y, y)));
  EXPECT_EQ(code_of([] { paired_difference({1.0}, {1.0, 2.0}); }), ErrorCode::InvalidArgument);
}
