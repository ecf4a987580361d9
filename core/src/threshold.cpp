#include "xsq/core/threshold.hpp"

#include <algorithm>
#include <cmath>

#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

const std::vector<std::pair<std::string, ThresholdKind>>& threshold_kinds() {
  static const std::vector<std::pair<std::string, ThresholdKind>> table = {
      {"constant", ThresholdKind::Constant},
      {"linear", ThresholdKind::Linear},
      {"exponential", ThresholdKind::Exponential},
      {"knn", ThresholdKind::Knn},
      {"td", ThresholdKind::Td},
      {"visits", ThresholdKind::Visits}};
  return table;
}

ThresholdKind parse_threshold_kind(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, threshold_kinds());
}

const char* to_string(ThresholdKind kind) {
  return choice_name(threshold_kinds(), kind);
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
  p.n_conf = cfg.get_int("xsq.threshold.n_conf");
  return p;
}

namespace {
// Against the key's range (check_key_value).
template <typename T>
void check(const char* key, T v) {
  check_key_value(key, Value(v));
}
}  // namespace

ThresholdPolicy::ThresholdPolicy(const ThresholdParams& params) : p_(params) {
  switch (p_.kind) {
    case ThresholdKind::Constant:
      check("xsq.delta", p_.delta0);
      break;
    case ThresholdKind::Linear:
      check("xsq.delta", p_.delta0);
      check("xsq.threshold.delta_end", p_.delta_end);
      check("xsq.threshold.steps", p_.steps);
      break;
    case ThresholdKind::Exponential:
      check("xsq.delta", p_.delta0);
      check("xsq.threshold.delta_end", p_.delta_end);
      check("xsq.threshold.half_life", p_.half_life);
      break;
    case ThresholdKind::Knn:
      check("xsq.threshold.delta_floor", p_.delta_floor);
      check("xsq.threshold.k", p_.k);
      break;
    case ThresholdKind::Td:
      check("xsq.threshold.delta_min", p_.delta_min);
      check("xsq.threshold.fast", p_.fast);
      check("xsq.threshold.slow", p_.slow);
      check("xsq.iota", p_.iota);
      break;
    case ThresholdKind::Visits:
      check("xsq.delta", p_.delta0);
      check("xsq.threshold.delta_end", p_.delta_end);
      check("xsq.threshold.n_conf", p_.n_conf);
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

double ThresholdPolicy::delta_general(int64_t t) const {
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
    case ThresholdKind::Visits:
      return delta_for_visits(0);
  }
  return 1.0;
}

double ThresholdPolicy::delta_for_visits(int64_t n) const {
  const double lo = std::min(p_.delta0, p_.delta_end);
  const double hi = std::max(p_.delta0, p_.delta_end);
  const double f = n >= p_.n_conf ? 1.0 : static_cast<double>(n) / static_cast<double>(p_.n_conf);
  const double v = p_.delta0 + (p_.delta_end - p_.delta0) * f;
  return std::min(std::max(v, lo), hi);
}

double ThresholdPolicy::lowest_from_visits(int64_t n) const {
  return p_.delta_end >= p_.delta0 ? delta_for_visits(n) : lowest();
}

double ThresholdPolicy::lowest() const {
  switch (p_.kind) {
    case ThresholdKind::Constant:
      return p_.delta0;
    case ThresholdKind::Linear:
    case ThresholdKind::Exponential:
    case ThresholdKind::Visits:
      return std::min(p_.delta0, p_.delta_end);
    case ThresholdKind::Knn:
      return p_.delta_floor;
    case ThresholdKind::Td:
      return p_.delta_min;
  }
  return 1.0;
}

double ThresholdPolicy::lowest_from_general(int64_t t) const {
  if ((p_.kind == ThresholdKind::Linear || p_.kind == ThresholdKind::Exponential) &&
      p_.delta_end >= p_.delta0)
    return schedule(t);
  return lowest();
}

void ThresholdPolicy::set_averages(double e_fast, double e_slow) {
  if (!(e_fast >= 0.0 && e_slow >= 0.0 && std::isfinite(e_fast) && std::isfinite(e_slow)))
    fail(ErrorCode::OutOfRange, "the td threshold's averages must be finite and >= 0");
  e_fast_ = e_fast;
  e_slow_ = e_slow;
}

void ThresholdPolicy::observe_td(double abs_td) {
  e_fast_ += p_.fast * (abs_td - e_fast_);
  e_slow_ += p_.slow * (abs_td - e_slow_);
}

}  // namespace xsq
