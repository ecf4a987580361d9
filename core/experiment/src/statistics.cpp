#include "xsq/experiment/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <numeric>

#include "xsq/core/error.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/experiment/experiment.hpp"

namespace xsq {

namespace {

void check_finite(const std::vector<double>& values, const char* what) {
  for (size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      fail(ErrorCode::InvalidArgument,
           std::string(what) + ": value " + std::to_string(k) + " is not finite");
}

// The type-7 quantile of an already sorted sample.
double sorted_quantile(const std::vector<double>& s, double q) {
  const double h = static_cast<double>(s.size() - 1) * q;
  const auto lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= s.size()) return s.back();
  const double frac = h - static_cast<double>(lo);
  // A tie gives its value exactly, with no rounding residue.
  return s[lo] == s[lo + 1] ? s[lo] : s[lo] + frac * (s[lo + 1] - s[lo]);
}

// The shortest text that reads back as v: fixed notation where it does ("-150", "91.06"), else
// %g's.
// The median of a sample, reordering it: sorted_quantile(sorted, 0.5) bit for bit, by partial
// selection (nth_element) rather than a full sort.
double median_in_place(std::vector<double>& s) {
  const size_t lo = (s.size() - 1) / 2;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(lo), s.end());
  const double a = s[lo];
  if (s.size() % 2 == 1) return a;
  const double b = *std::min_element(s.begin() + static_cast<std::ptrdiff_t>(lo) + 1, s.end());
  return a == b ? a : a + 0.5 * (b - a);
}

std::string shortest_text(double v) {
  char buf[64];
  if (std::fabs(v) < 1e15) {
    for (int d = 0; d <= 17; ++d) {
      std::snprintf(buf, sizeof buf, "%.*f", d, v);
      if (std::strtod(buf, nullptr) == v) return buf;
    }
  }
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// A finite number, the whole text.
bool parse_number(const std::string& text, double& out) {
  if (text.empty() || text.find_first_of(" \t\n") != std::string::npos) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end != nullptr && *end == '\0' && std::isfinite(out);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Steps to a level

LevelReach steps_to_level(const std::vector<double>& returns, int64_t eval_every, double level) {
  if (returns.empty()) fail(ErrorCode::InvalidArgument, "steps_to_level: the curve is empty");
  check_finite(returns, "steps_to_level");
  if (!std::isfinite(level)) fail(ErrorCode::InvalidArgument, "steps_to_level: level not finite");
  LevelReach r;
  size_t i = returns.size();
  while (i > 0 && returns[i - 1] >= level) --i;
  if (i == returns.size()) {  // the last point is below L: censored at the budget
    r.reached = false;
    r.index = returns.size() - 1;
  } else {
    r.reached = true;
    r.index = i;
  }
  r.step = eval_every * static_cast<int64_t>(r.index);
  return r;
}

LevelReach steps_to_level(const std::vector<EvalPoint>& curve, double level) {
  LevelReach out = steps_to_level(curve_returns(curve), 0, level);
  out.step = curve[out.index].step;
  return out;
}

LevelSpec parse_level_spec(const std::string& text) {
  LevelSpec s;
  if (text == "default") return s;
  if (text == "none") {
    s.kind = LevelSpec::Kind::None;
    return s;
  }
  const std::string prefix = "optimum-";
  if (text.compare(0, prefix.size(), prefix) == 0) {
    double d = 0.0;
    if (!parse_number(text.substr(prefix.size()), d) || d < 0.0)
      fail(ErrorCode::InvalidArgument,
           "--level: in 'optimum-D', D must be a finite number >= 0, "
           "not '" +
               text.substr(prefix.size()) + "'");
    s.kind = LevelSpec::Kind::OptimumMinus;
    s.value = d == 0.0 ? 0.0 : d;  // no "-0"
    return s;
  }
  double v = 0.0;
  if (!parse_number(text, v))
    fail(ErrorCode::InvalidArgument,
         "--level takes 'default', 'none', a number or 'optimum-D', not '" + text + "'");
  s.kind = LevelSpec::Kind::Value;
  s.value = v == 0.0 ? 0.0 : v;
  return s;
}

std::string level_spec_text(const LevelSpec& spec) {
  switch (spec.kind) {
    case LevelSpec::Kind::Default:
      return "default";
    case LevelSpec::Kind::None:
      return "none";
    case LevelSpec::Kind::Value:
      return shortest_text(spec.value);
    default:
      return "optimum-" + shortest_text(spec.value);
  }
}

std::optional<double> resolve_level(const LevelSpec& spec, const std::optional<double>& optimum,
                                    const std::optional<double>& reference,
                                    const std::optional<double>& failure) {
  switch (spec.kind) {
    case LevelSpec::Kind::None:
      return std::nullopt;
    case LevelSpec::Kind::Value:
      return spec.value;
    case LevelSpec::Kind::OptimumMinus:
      if (!optimum) return std::nullopt;
      return *optimum - spec.value;
    default:
      if (optimum) {
        if (failure && *failure < *optimum)
          return *optimum - kLevelFraction * (*optimum - *failure);
        return *optimum - kLevelFraction * std::fabs(*optimum);
      }
      return reference;
  }
}

// ---------------------------------------------------------------------------------------------
// Robust summaries

double quantile(std::vector<double> values, double q) {
  if (values.empty()) fail(ErrorCode::InvalidArgument, "quantile: the sample is empty");
  if (!(q >= 0.0 && q <= 1.0)) fail(ErrorCode::InvalidArgument, "quantile: q outside [0, 1]");
  check_finite(values, "quantile");
  std::sort(values.begin(), values.end());
  return sorted_quantile(values, q);
}

Quartiles quartiles(const std::vector<double>& values) {
  if (values.empty()) fail(ErrorCode::InvalidArgument, "quartiles: the sample is empty");
  check_finite(values, "quartiles");
  std::vector<double> s = values;
  std::sort(s.begin(), s.end());
  return {sorted_quantile(s, 0.25), sorted_quantile(s, 0.5), sorted_quantile(s, 0.75)};
}

double median(const std::vector<double>& values) {
  return quantile(values, 0.5);
}

Interval bootstrap_ci(const std::vector<double>& values, BootstrapStatistic statistic,
                      uint64_t seed, size_t resamples, double confidence) {
  if (values.empty()) fail(ErrorCode::InvalidArgument, "bootstrap_ci: the sample is empty");
  if (resamples == 0) fail(ErrorCode::InvalidArgument, "bootstrap_ci: no resamples");
  if (!(confidence > 0.0 && confidence < 1.0))
    fail(ErrorCode::InvalidArgument, "bootstrap_ci: confidence outside (0, 1)");
  check_finite(values, "bootstrap_ci");
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  if (*lo == *hi) return {*lo, *lo};
  const size_t n = values.size();
  Rng rng(seed);
  std::vector<double> stats(resamples), sample(n);
  for (size_t b = 0; b < resamples; ++b) {
    for (size_t i = 0; i < n; ++i) sample[i] = values[static_cast<size_t>(rng.bounded(n))];
    if (statistic == BootstrapStatistic::Mean) {
      double sum = 0.0;
      for (double v : sample) sum += v;
      stats[b] = sum / static_cast<double>(n);
    } else {
      stats[b] = median_in_place(sample);
    }
  }
  std::sort(stats.begin(), stats.end());
  const double tail = (1.0 - confidence) / 2.0;
  return {sorted_quantile(stats, tail), sorted_quantile(stats, 1.0 - tail)};
}

Interval wilson_interval(size_t k, size_t n) {
  if (n == 0 || k > n)
    fail(ErrorCode::InvalidArgument, "wilson_interval: needs 0 <= k <= n, n > 0");
  const double z = 1.959963984540054;
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(k) / nn;
  const double denom = 1.0 + z * z / nn;
  const double centre = (p + z * z / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z * z / (4.0 * nn * nn)) / denom;
  // Exactly 0 and 1 at the ends (no rounding residue).
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

RobustSummary robust_summary(const std::vector<double>& values) {
  if (values.empty()) fail(ErrorCode::InvalidArgument, "robust_summary: the sample is empty");
  check_finite(values, "robust_summary");
  RobustSummary r;
  r.n = values.size();
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  if (*lo == *hi) {
    r.mean = *lo;
  } else {
    double sum = 0.0;
    for (double v : values) sum += v;
    r.mean = sum / static_cast<double>(r.n);
    double ss = 0.0;
    for (double v : values) ss += (v - r.mean) * (v - r.mean);
    r.sd = std::sqrt(ss / static_cast<double>(r.n - 1));
    r.se = r.sd / std::sqrt(static_cast<double>(r.n));
  }
  r.quartiles = quartiles(values);
  r.mean_ci = bootstrap_ci(values, BootstrapStatistic::Mean);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Paired comparisons

WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& differences) {
  check_finite(differences, "wilcoxon_signed_rank");
  std::vector<double> d;
  for (double v : differences)
    if (v != 0.0) d.push_back(v);
  WilcoxonResult r;
  r.n = d.size();
  if (r.n == 0) return r;
  // Average ranks of |d| (1-based), tie groups' sizes for the variance.
  std::vector<size_t> order(r.n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return std::fabs(d[a]) < std::fabs(d[b]); });
  std::vector<double> rank(r.n);
  double tie_term = 0.0;  // sum of t^3 - t over tie groups
  bool ties = false;
  for (size_t i = 0; i < r.n;) {
    size_t j = i;
    while (j + 1 < r.n && std::fabs(d[order[j + 1]]) == std::fabs(d[order[i]])) ++j;
    const double avg = (static_cast<double>(i + 1) + static_cast<double>(j + 1)) / 2.0;
    for (size_t k = i; k <= j; ++k) rank[order[k]] = avg;
    const double t = static_cast<double>(j - i + 1);
    if (j > i) {
      ties = true;
      tie_term += t * t * t - t;
    }
    i = j + 1;
  }
  for (size_t k = 0; k < r.n; ++k) (d[k] > 0.0 ? r.w_plus : r.w_minus) += rank[k];
  const double n = static_cast<double>(r.n);
  if (!ties && r.n <= kWilcoxonExactMax) {
    // counts[s]: the sign patterns whose positive ranks sum to s (ranks 1..n, no ties).
    const size_t max_sum = r.n * (r.n + 1) / 2;
    std::vector<double> counts(max_sum + 1, 0.0);
    counts[0] = 1.0;
    for (size_t k = 1; k <= r.n; ++k)
      for (size_t s = max_sum; s >= k; --s) counts[s] += counts[s - k];
    const auto w = static_cast<size_t>(std::llround(r.w_plus));
    double below = 0.0, above = 0.0;  // P(W+ <= w), P(W+ >= w), as counts
    for (size_t s = 0; s <= max_sum; ++s) {
      if (s <= w) below += counts[s];
      if (s >= w) above += counts[s];
    }
    const double total = std::ldexp(1.0, static_cast<int>(r.n));
    r.p = std::min(1.0, 2.0 * std::min(below, above) / total);
    r.exact = true;
    return r;
  }
  const double mean = n * (n + 1.0) / 4.0;
  const double var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - tie_term / 48.0;
  if (!(var > 0.0)) return r;  // p = 1
  const double z = std::max(0.0, std::fabs(r.w_plus - mean) - 0.5) / std::sqrt(var);
  r.p = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return r;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const size_t m = p.size();
  std::vector<size_t> order(m);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  std::vector<double> out(m);
  double running = 0.0;
  for (size_t i = 0; i < m; ++i) {
    const double adj = std::min(1.0, static_cast<double>(m - i) * p[order[i]]);
    running = std::max(running, adj);
    out[order[i]] = running;
  }
  return out;
}

int PairedDifference::direction() const {
  if (median < 0.0) return -1;
  if (median > 0.0) return 1;
  if (test.w_plus < test.w_minus) return -1;
  if (test.w_plus > test.w_minus) return 1;
  return 0;
}

PairedDifference paired_difference(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.empty())
    fail(ErrorCode::InvalidArgument, "paired_difference: needs two samples of one nonzero size");
  std::vector<double> d(x.size());
  for (size_t i = 0; i < x.size(); ++i) d[i] = x[i] - y[i];
  PairedDifference r;
  r.pairs = d.size();
  r.median = median(d);
  if (r.median == 0.0) r.median = 0.0;  // no "-0"
  r.median_ci = bootstrap_ci(d, BootstrapStatistic::Median);
  r.test = wilcoxon_signed_rank(d);
  r.p_holm = r.test.p;
  return r;
}

Verdict step_verdict(const PairedDifference& steps) {
  if (!(steps.p_holm < kAlpha)) return Verdict::NoDifference;
  const int dir = steps.direction();
  if (dir < 0) return Verdict::Faster;
  if (dir > 0) return Verdict::Slower;
  return Verdict::NoDifference;
}

const char* verdict_text(Verdict v) {
  switch (v) {
    case Verdict::Faster:
      return "faster";
    case Verdict::Slower:
      return "slower";
    default:
      return "no detectable difference";
  }
}

bool settles_lower(const PairedDifference& reward) {
  return reward.p_holm < kAlpha && reward.direction() < 0;
}

}  // namespace xsq
