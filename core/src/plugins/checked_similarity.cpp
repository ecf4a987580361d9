// CheckedSimilarity (xsq/core/plugins/checked_similarity.hpp): the checks every similarity from
// outside the core goes through, a plugin's or a user callback's alike.
#include "xsq/core/plugins/checked_similarity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "format.hpp"
#include "xsq/core/error.hpp"

namespace xsq::plugins {

namespace {
// Radius bounds are widened by this relative amount, so that rounding in the evaluation of f can
// never exclude a pair with f >= delta from a radius search.
constexpr double kRadiusSlack = 1e-9;
// Jaccard bounds are lowered by this amount for the same reason.
constexpr double kJaccardSlack = 1e-9;
}  // namespace

void CheckedSimilarity::evaluate(const PairView& p, const PairView* batch, size_t n,
                                 double* out) const {
  if (n == 0) return;
  evaluate_raw(p, batch, n, out);
  for (size_t i = 0; i < n; ++i) {
    const double v = out[i];
    if (!(v >= 0.0 && v <= 1.0))
      fail(ErrorCode::Numeric, label() + " returned " + format_number(v) +
                                   (std::isfinite(v) ? ", outside [0, 1]," : "") + " for pair " +
                                   std::to_string(i) + " of a batch of " + std::to_string(n) +
                                   ": p = " + format_pair(p) + ", q = " + format_pair(batch[i]));
  }
}

std::string CheckedSimilarity::describe(const PairView& p) {
  return format_pair(p);
}

double CheckedSimilarity::radius(double delta) const {
  if (!has_radius_) fail(ErrorCode::InvalidArgument, label() + " has no radius bound");
  if (std::isnan(delta))
    fail(ErrorCode::OutOfRange, label() + ": radius bound asked for delta NaN");
  // Outside (0, 1] no call is needed: all pairs qualify for delta <= 0, none for delta > 1.
  if (delta <= 0.0) return std::numeric_limits<double>::infinity();
  if (delta > 1.0) return 0.0;
  double r = 0.0;
  if (radius_raw(delta, &r) == 0)
    fail(ErrorCode::PluginContract,
         label() + " declared a radius bound but gave none for delta " + format_number(delta));
  if (!std::isfinite(r) || r < 0.0)
    fail(ErrorCode::Numeric, label() + " returned the radius bound " + format_number(r) +
                                 " for delta " + format_number(delta) +
                                 " (must be finite and >= 0)");
  return r + kRadiusSlack * (1.0 + r);
}

double CheckedSimilarity::jaccard_bound(double delta) const {
  if (!has_jaccard_) fail(ErrorCode::InvalidArgument, label() + " has no Jaccard bound");
  if (std::isnan(delta))
    fail(ErrorCode::OutOfRange, label() + ": Jaccard bound asked for delta NaN");
  if (delta <= 0.0) return 0.0;
  if (delta > 1.0) return 1.0;
  double j = 0.0;
  if (jaccard_raw(delta, &j) == 0)
    fail(ErrorCode::PluginContract,
         label() + " declared a Jaccard bound but gave none for delta " + format_number(delta));
  if (!(j >= 0.0 && j <= 1.0))
    fail(ErrorCode::Numeric, label() + " returned the Jaccard bound " + format_number(j) +
                                 " for delta " + format_number(delta) + " (must be in [0, 1])");
  return std::max(0.0, j - kJaccardSlack);
}

}  // namespace xsq::plugins
