// The threshold policies of XSQ-Learning (SPEC.md section 2.1): the similarity threshold delta_t a
// step propagates to, as a function of t (the learning steps taken, 0 before the first) or of the
// observed TD errors.
//
//   constant     delta_t = delta
//   linear       delta0 -> delta_end over `steps` steps, then delta_end (either direction)
//   exponential  delta_end + (delta0 - delta_end) * 2^(-t / half_life)
//   knn          N(s,a) = the k most similar other pairs with f >= delta_floor (ties by lower pair
//                id); delta_t = delta_floor and the neighbourhood is capped at k entries
//   td           delta_min + (1 - delta_min) * e_fast / (e_fast + e_slow + iota), with e_fast and
//                e_slow exponential moving averages of |td| (rates `fast` and `slow`)
//
// Choices where SPEC.md is silent:
// - td: both averages start at 0 and absorb a step's |td| after that step's update
//   (e <- e + rate * (|td| - e)), so delta_t depends on the t steps taken and delta_0 = delta_min.
// - linear and exponential are clamped to the closed interval between delta0 and delta_end, so
//   that rounding can never take them past delta_end; both are then monotone in t, which lets a
//   neighbourhood built at step t cover only what the policy can still reach (lowest_from(t)).
#pragma once

#include <cstdint>
#include <string>

#include "xsq/core/config.hpp"

namespace xsq {

enum class ThresholdKind { Constant, Linear, Exponential, Knn, Td };

// Parses "constant", "linear", "exponential", "knn", "td"; Error(InvalidArgument) naming `key`.
ThresholdKind parse_threshold_kind(const std::string& text, const std::string& key);
const char* to_string(ThresholdKind kind);

struct ThresholdParams {
  ThresholdKind kind = ThresholdKind::Linear;
  double delta0 = 0.8;       // constant: delta; linear/exponential: the start   (xsq.delta)
  double delta_end = 1.0;    // linear/exponential                   (xsq.threshold.delta_end)
  int64_t steps = 10000;     // linear                               (xsq.threshold.steps)
  double half_life = 2500;   // exponential, > 0                     (xsq.threshold.half_life)
  int64_t k = 8;             // knn, >= 0                            (xsq.threshold.k)
  double delta_floor = 0.5;  // knn                                  (xsq.threshold.delta_floor)
  double delta_min = 0.5;    // td                                   (xsq.threshold.delta_min)
  double fast = 0.1;         // td, in (0, 1]                        (xsq.threshold.fast)
  double slow = 0.001;       // td, in (0, 1]                        (xsq.threshold.slow)
  double iota = 1e-5;        // td, > 0                              (xsq.iota)
};

// Reads xsq.threshold and its parameters (and xsq.iota) from `cfg`. Does not validate ranges
// (the ThresholdPolicy constructor does).
ThresholdParams threshold_params_from_config(const Config& cfg);

class ThresholdPolicy {
 public:
  // Validates: every threshold in (0, 1], steps >= 0, half_life > 0, k >= 0, fast and slow in
  // (0, 1], iota > 0. Error(OutOfRange) naming the configuration key.
  explicit ThresholdPolicy(const ThresholdParams& params);

  ThresholdKind kind() const { return p_.kind; }
  const ThresholdParams& params() const { return p_; }

  // delta_t after t learning steps (td: from the current averages; t is not used).
  double delta(int64_t t) const;
  // The lowest threshold the policy can ever reach (what a neighbourhood index must cover).
  double lowest() const;
  // The lowest threshold the policy can reach at any step >= t: delta(t) for a non-decreasing
  // schedule (constant, rising linear or exponential), lowest() otherwise.
  double lowest_from(int64_t t) const;
  // knn: the cap k on the neighbourhood; -1 (no cap) for the other policies.
  int64_t cap() const { return p_.kind == ThresholdKind::Knn ? p_.k : -1; }

  // td: absorbs the |td| of one step into the averages. The other policies ignore it.
  void observe(double abs_td);
  double e_fast() const { return e_fast_; }
  double e_slow() const { return e_slow_; }

 private:
  double schedule(int64_t t) const;
  ThresholdParams p_;
  double e_fast_ = 0.0;
  double e_slow_ = 0.0;
};

}  // namespace xsq
