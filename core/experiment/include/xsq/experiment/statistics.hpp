// The statistics a reviewer can check beside the paper's means (docs/protocol.md, "Statistics"):
// steps to a level L (with censoring at the budget), medians and quartiles, seeded bootstrap
// confidence intervals drawn from libxsq's portable Rng (the same numbers on every machine and
// thread count), Wilson intervals of failure counts, paired comparisons of two algorithms by seed
// (Wilcoxon signed-rank test, Holm's correction) and the verdict rule the tables' sentences use.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "xsq/core/training.hpp"

namespace xsq {

// ---------------------------------------------------------------------------------------------
// Steps to a level

// The first evaluation point after which a curve R_0..R_K never drops below L: the smallest i with
// R_j >= L for every j >= i. A curve whose last point is below L never gets there: it is censored
// at the budget (reached = false, the last point's index and step).
struct LevelReach {
  bool reached = false;
  size_t index = 0;
  int64_t step = 0;  // eval_every * index, or the step of that point of an EvalPoint curve
};
// Throws Error(InvalidArgument) for an empty curve, a non-finite value or a non-finite level.
LevelReach steps_to_level(const std::vector<double>& returns, int64_t eval_every, double level);
LevelReach steps_to_level(const std::vector<EvalPoint>& curve, double level);

// The level of an experiment (--level): the default rule, none, a number, or the optimum minus a
// margin. The default: L = optimum - kLevelFraction x (optimum - failure return) where the
// environment has an exact optimum and a failure return (the grid world's scenarios: 94 - 2.94 =
// 91.06, 88 - 2.88, 81 - 2.81), optimum - kLevelFraction x |optimum| with an optimum alone, the
// reference ("solved") return without an optimum, else none.
inline constexpr double kLevelFraction = 0.01;
struct LevelSpec {
  enum class Kind { Default, None, Value, OptimumMinus };
  Kind kind = Kind::Default;
  double value = 0.0;  // Value: L; OptimumMinus: the margin D
};
// "default", "none", a finite number ("91", "-13.5") or "optimum-D" (D >= 0, finite). Throws
// Error(InvalidArgument) naming --level for anything else.
LevelSpec parse_level_spec(const std::string& text);
// The canonical text: "default", "none", the number's shortest text, "optimum-D".
std::string level_spec_text(const LevelSpec& spec);
// The level of an environment with the given optimum, reference and failure returns; none when the
// specification needs what the environment does not have (optimum-D without an optimum) or is
// "none".
std::optional<double> resolve_level(const LevelSpec& spec, const std::optional<double>& optimum,
                                    const std::optional<double>& reference,
                                    const std::optional<double>& failure);

// ---------------------------------------------------------------------------------------------
// Robust summaries

// The q-quantile (0 <= q <= 1) of a sample with linear interpolation between order statistics
// (Hyndman and Fan's type 7, numpy's default): h = (n - 1) q, x_(floor h) + (h - floor h)
// (x_(floor h + 1) - x_(floor h)) on the sorted sample. Throws Error(InvalidArgument) for an empty
// sample or q outside [0, 1].
double quantile(std::vector<double> values, double q);
struct Quartiles {
  double q1 = 0.0, median = 0.0, q3 = 0.0;
};
Quartiles quartiles(const std::vector<double>& values);
double median(const std::vector<double>& values);

// A two-sided interval [lo, hi].
struct Interval {
  double lo = 0.0, hi = 0.0;
};

// The bootstrap of the tables: kBootstrapResamples resamples with replacement, each index drawn
// by Rng(kBootstrapSeed).bounded(n) (a stream restarted for every statistic, so a cell's interval
// depends on its own sample only), and the percentile interval: the 2.5 % and 97.5 % quantiles
// (type 7) of the resampled statistic.
inline constexpr uint64_t kBootstrapSeed = 20240229;
inline constexpr size_t kBootstrapResamples = 10000;
enum class BootstrapStatistic { Mean, Median };
// Throws Error(InvalidArgument) for an empty sample or no resamples. A constant sample gives
// [v, v].
Interval bootstrap_ci(const std::vector<double>& values, BootstrapStatistic statistic,
                      uint64_t seed = kBootstrapSeed, size_t resamples = kBootstrapResamples,
                      double confidence = 0.95);

// The Wilson score interval of a proportion k/n at 95 % (z = 1.959963984540054):
// (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n). Throws Error(InvalidArgument) for
// n = 0 or k > n.
Interval wilson_interval(size_t k, size_t n);

// The descriptive statistics of a sample: mean ± se, median and quartiles, the bootstrap interval
// of the mean.
struct RobustSummary {
  size_t n = 0;
  double mean = 0.0, sd = 0.0, se = 0.0;
  Quartiles quartiles;
  Interval mean_ci;
};
RobustSummary robust_summary(const std::vector<double>& values);

// ---------------------------------------------------------------------------------------------
// Paired comparisons

// The Wilcoxon signed-rank test of paired differences d_i (two-sided): zero differences are
// dropped (Wilcoxon's rule), the n nonzero |d_i| ranked with average ranks for ties, W+ = the sum
// of the ranks of the positive d_i. Exact (the null distribution of W+ by counting the 2^n sign
// patterns) when n <= kWilcoxonExactMax and no |d_i| are tied: p = min(1, 2 min(P(W+ <= w),
// P(W+ >= w))). Otherwise the normal approximation with the tie correction of the variance and a
// continuity correction: z = max(0, |W+ - n(n+1)/4| - 1/2) / sqrt(n(n+1)(2n+1)/24 - sum(t^3 -
// t)/48), p = erfc(z / sqrt 2). No nonzero difference: p = 1.
inline constexpr size_t kWilcoxonExactMax = 50;
struct WilcoxonResult {
  size_t n = 0;          // nonzero differences
  double w_plus = 0.0;   // sum of the ranks of the positive differences
  double w_minus = 0.0;  // of the negative ones
  double p = 1.0;
  bool exact = false;
};
WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& differences);

// Holm's step-down correction: with p sorted ascending p_(1) <= ... <= p_(m), adjusted p_(i) =
// max_{j <= i} min(1, (m - j + 1) p_(j)); returned in the input order.
std::vector<double> holm_adjust(const std::vector<double>& p);

// The paired difference x_i - y_i of one statistic (algorithm minus reference, run by run with
// the same seed): its median with the bootstrap interval of the median, and the Wilcoxon test.
// p_holm is filled by the caller once the family of comparisons is known (holm_adjust).
struct PairedDifference {
  size_t pairs = 0;
  double median = 0.0;
  Interval median_ci;
  WilcoxonResult test;
  double p_holm = 1.0;
  // The direction the comparison points to: the sign of the median difference, or, when that is
  // 0, the sign of W+ - W- (the direction the signed-rank test measures); 0 when both are 0.
  int direction() const;
};
// Throws Error(InvalidArgument) when the samples differ in size or are empty.
PairedDifference paired_difference(const std::vector<double>& x, const std::vector<double>& y);

// The verdict rule of the tables (alpha = 0.05 after Holm's correction): on steps, "faster" when
// p_holm < alpha and the difference points down (fewer steps), "slower" when it points up, else
// "no detectable difference".
inline constexpr double kAlpha = 0.05;
enum class Verdict { Faster, Slower, NoDifference };
Verdict step_verdict(const PairedDifference& steps);
const char* verdict_text(Verdict v);
// The plateau check: the paired difference of first stable maximum rewards is significantly
// negative (p_holm < alpha, direction < 0): the algorithm settles lower than the reference.
bool settles_lower(const PairedDifference& reward);

}  // namespace xsq
