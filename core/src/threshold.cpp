#include "xsq/core/threshold.hpp"

#include <algorithm>
#include <cmath>

#include "xsq/core/error.hpp"

namespace xsq {

ThresholdKind parse_threshold_kind(const std::string& text, const std::string& key) {
  if (text == "constant") return ThresholdKind::Constant;
  if (text == "linear") return ThresholdKind::Linear;
  if (text == "exponential") return ThresholdKind::Exponential;
  if (text == "knn") return ThresholdKind::Knn;
  if (text == "td") return ThresholdKind::Td;
  fail(ErrorCode::InvalidArgument, "configuration key '" + key +
                                       "' must be constant, linear, exponential, knn or td, not '" +
                                       text + "'");
}

const char* to_string(ThresholdKind kind) {
  switch (kind) {
    case ThresholdKind::Constant:
      return "constant";
    case ThresholdKind::Linear:
      return "linear";
    case ThresholdKind::Exponential:
      return "exponential";
    case ThresholdKind::Knn:
      return "knn";
    case ThresholdKind::Td:
      return "td";
  }
  return "?";
}

ThresholdParams threshold_params_from_config(const Config& cfg) {
  ThresholdParams p;
  p.kind = parse_threshold_kind(cfg.get_string("xsq.threshold"), "xsq.threshold");
  p.delta0 = cfg.get_double("xsq.delta");
  p.delta_end = cfg.get_double("xsq.threshold.delta_end");
  p.steps = cfg.get_int("xsq.threshold.steps");
  p.half_life = cfg.get_double("xsq.threshold.half_life");
  p.k = cfg.get_int("xsq.threshold.k");
  p.delta_floor = cfg.get_double("xsq.threshold.delta_floor");
  p.delta_min = cfg.get_double("xsq.threshold.delta_min");
  p.fast = cfg.get_double("xsq.threshold.fast");
  p.slow = cfg.get_double("xsq.threshold.slow");
  p.iota = cfg.get_double("xsq.iota");
  return p;
}

namespace {
void check_threshold(double v, const char* key) {
  if (!(v > 0.0 && v <= 1.0))
    fail(ErrorCode::OutOfRange, std::string("configuration key '") + key + "' must be in (0, 1]");
}
void check_rate(double v, const char* key) {
  if (!(v > 0.0 && v <= 1.0))
    fail(ErrorCode::OutOfRange, std::string("configuration key '") + key + "' must be in (0, 1]");
}
}  // namespace

ThresholdPolicy::ThresholdPolicy(const ThresholdParams& params) : p_(params) {
  switch (p_.kind) {
    case ThresholdKind::Constant:
      check_threshold(p_.delta0, "xsq.delta");
      break;
    case ThresholdKind::Linear:
      check_threshold(p_.delta0, "xsq.delta");
      check_threshold(p_.delta_end, "xsq.threshold.delta_end");
      if (p_.steps < 0)
        fail(ErrorCode::OutOfRange, "configuration key 'xsq.threshold.steps' must be >= 0");
      break;
    case ThresholdKind::Exponential:
      check_threshold(p_.delta0, "xsq.delta");
      check_threshold(p_.delta_end, "xsq.threshold.delta_end");
      if (!(p_.half_life > 0.0 && std::isfinite(p_.half_life)))
        fail(ErrorCode::OutOfRange, "configuration key 'xsq.threshold.half_life' must be > 0");
      break;
    case ThresholdKind::Knn:
      check_threshold(p_.delta_floor, "xsq.threshold.delta_floor");
      if (p_.k < 0) fail(ErrorCode::OutOfRange, "configuration key 'xsq.threshold.k' must be >= 0");
      break;
    case ThresholdKind::Td:
      check_threshold(p_.delta_min, "xsq.threshold.delta_min");
      check_rate(p_.fast, "xsq.threshold.fast");
      check_rate(p_.slow, "xsq.threshold.slow");
      if (!(p_.iota > 0.0 && std::isfinite(p_.iota)))
        fail(ErrorCode::OutOfRange, "configuration key 'xsq.iota' must be > 0");
      break;
  }
}

double ThresholdPolicy::schedule(int64_t t) const {
  const double lo = std::min(p_.delta0, p_.delta_end);
  const double hi = std::max(p_.delta0, p_.delta_end);
  double v = p_.delta_end;
  if (p_.kind == ThresholdKind::Linear) {
    if (t < p_.steps) {
      const double f = static_cast<double>(t) / static_cast<double>(p_.steps);
      v = p_.delta0 + (p_.delta_end - p_.delta0) * f;
    }
  } else {
    v = p_.delta_end +
        (p_.delta0 - p_.delta_end) * std::exp2(-static_cast<double>(t) / p_.half_life);
  }
  return std::min(std::max(v, lo), hi);
}

double ThresholdPolicy::delta(int64_t t) const {
  switch (p_.kind) {
    case ThresholdKind::Constant:
      return p_.delta0;
    case ThresholdKind::Linear:
    case ThresholdKind::Exponential:
      return schedule(t);
    case ThresholdKind::Knn:
      return p_.delta_floor;
    case ThresholdKind::Td:
      return p_.delta_min + (1.0 - p_.delta_min) * e_fast_ / (e_fast_ + e_slow_ + p_.iota);
  }
  return 1.0;
}

double ThresholdPolicy::lowest() const {
  switch (p_.kind) {
    case ThresholdKind::Constant:
      return p_.delta0;
    case ThresholdKind::Linear:
    case ThresholdKind::Exponential:
      return std::min(p_.delta0, p_.delta_end);
    case ThresholdKind::Knn:
      return p_.delta_floor;
    case ThresholdKind::Td:
      return p_.delta_min;
  }
  return 1.0;
}

double ThresholdPolicy::lowest_from(int64_t t) const {
  if ((p_.kind == ThresholdKind::Linear || p_.kind == ThresholdKind::Exponential) &&
      p_.delta_end >= p_.delta0)
    return schedule(t);
  return lowest();
}

void ThresholdPolicy::observe(double abs_td) {
  if (p_.kind != ThresholdKind::Td) return;
  e_fast_ += p_.fast * (abs_td - e_fast_);
  e_slow_ += p_.slow * (abs_td - e_slow_);
}

}  // namespace xsq
