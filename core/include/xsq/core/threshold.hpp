// The threshold policies of XSQ-Learning (docs/algorithms.md): the similarity threshold delta_t a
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
//   visits       per pair: delta(s,a) = delta0 + (delta_end - delta0) * min(1, n(s,a) / n_conf),
//                n(s,a) the updates of (s,a) as the step's own pair before this step (the
//                confidence in Q(s,a)); the agent keeps the counts (delta_for_visits)
//
// Choices where the paper is silent:
// - td: both averages start at 0 and absorb a step's |td| after that step's update
//   (e <- e + rate * (|td| - e)), so delta_t depends on the t steps taken and delta_0 = delta_min.
// - linear and exponential are clamped to the closed interval between delta0 and delta_end, so
//   that rounding can never take them past delta_end; both are then monotone in t, which lets a
//   neighbourhood built at step t cover only what the policy can still reach (lowest_from(t)).
// - visits counts only the steps whose own pair is (s,a), not the propagated updates it receives,
//   and is clamped like linear; the first visit of a pair propagates at delta0.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/config.hpp"

namespace xsq {

enum class ThresholdKind { Constant, Linear, Exponential, Knn, Td, Visits };

// The values of xsq.threshold: "constant", "linear", "exponential", "knn", "td", "visits".
const std::vector<std::pair<std::string, ThresholdKind>>& threshold_kinds();
// Parses one of threshold_kinds(); Error(InvalidArgument) naming `key` and the choices.
ThresholdKind parse_threshold_kind(const std::string& text, const std::string& key);
const char* to_string(ThresholdKind kind);

// The members start at the defaults of their keys (declared with XSQ-Learning,
// algorithms/xsq_learning.cpp, with their ranges).
struct ThresholdParams {
  ThresholdKind kind = parse_threshold_kind(key_default_string("xsq.threshold"), "xsq.threshold");
  // constant: delta; linear/exponential: the start
  double delta0 = key_default_double("xsq.delta");
  double delta_end = key_default_double("xsq.threshold.delta_end");  // linear/exponential/visits
  int64_t steps = key_default_int("xsq.threshold.steps");            // linear
  double half_life = key_default_double("xsq.threshold.half_life");  // exponential
  int64_t k = key_default_int("xsq.threshold.k");                    // knn
  double delta_floor = key_default_double("xsq.threshold.delta_floor");  // knn
  double delta_min = key_default_double("xsq.threshold.delta_min");      // td
  double fast = key_default_double("xsq.threshold.fast");                // td
  double slow = key_default_double("xsq.threshold.slow");                // td
  double iota = key_default_double("xsq.iota");                          // td
  int64_t n_conf = key_default_int("xsq.threshold.n_conf");              // visits
};

// Reads xsq.threshold and its parameters (and xsq.iota) from `cfg`. Does not validate ranges
// (the ThresholdPolicy constructor does, for the parameters its kind uses).
ThresholdParams threshold_params_from_config(const Config& cfg);

class ThresholdPolicy {
 public:
  // Validates the parameters its kind uses against the ranges of their keys: every threshold in
  // (0, 1], steps >= 0, half_life > 0, k >= 0, fast and slow in (0, 1], iota > 0, n_conf >= 1.
  // Error(OutOfRange) naming the configuration key.
  explicit ThresholdPolicy(const ThresholdParams& params);

  ThresholdKind kind() const { return p_.kind; }
  const ThresholdParams& params() const { return p_; }

  // delta_t after t learning steps (td: from the current averages; t is not used; visits: the
  // threshold of a pair never visited, delta0).
  double delta(int64_t t) const {
    // Inline when fixed: the constant threshold, a linear one after its steps (delta_end).
    const double fixed = fixed_delta(t);
    return fixed > 0.0 ? fixed : delta_general(t);
  }
  // Whether the threshold is per pair (visits): the agent then asks delta_for_visits and
  // lowest_from_visits with the pair's visit count instead of delta and lowest_from.
  bool per_pair() const { return p_.kind == ThresholdKind::Visits; }
  // visits: the threshold of a pair visited n times before this step; the other policies: delta(t)
  // is not this, do not call.
  double delta_for_visits(int64_t n) const;
  // visits: the lowest threshold a pair visited n times can still reach (delta_for_visits(n) when
  // delta_end >= delta0, lowest() otherwise).
  double lowest_from_visits(int64_t n) const;
  // The lowest threshold the policy can ever reach (what a neighbourhood index must cover).
  double lowest() const;
  // The first step from which the threshold no longer changes: 0 (constant), `steps` (linear),
  // INT64_MAX for the other policies (they still move, or are per pair).
  int64_t fixed_from() const {
    if (p_.kind == ThresholdKind::Constant) return 0;
    if (p_.kind == ThresholdKind::Linear) return p_.steps;
    return std::numeric_limits<int64_t>::max();
  }
  // The threshold of every step >= t when it no longer changes (t >= fixed_from()): delta0
  // (constant) or delta_end (linear); 0 otherwise.
  double fixed_delta(int64_t t) const {
    if (p_.kind == ThresholdKind::Constant) return p_.delta0;
    if (p_.kind == ThresholdKind::Linear && t >= p_.steps) return p_.delta_end;
    return 0.0;
  }
  // The lowest threshold the policy can reach at any step >= t: delta(t) for a non-decreasing
  // schedule (constant, rising linear or exponential), lowest() otherwise (visits: lowest(), over
  // every pair). Once the threshold is fixed, that threshold (linear falling: lowest() =
  // delta_end too).
  double lowest_from(int64_t t) const {
    const double fixed = fixed_delta(t);
    return fixed > 0.0 ? fixed : lowest_from_general(t);
  }
  // knn: the cap k on the neighbourhood; -1 (no cap) for the other policies.
  int64_t cap() const { return p_.kind == ThresholdKind::Knn ? p_.k : -1; }

  // td: absorbs the |td| of one step into the averages. The other policies ignore it.
  void observe(double abs_td) {
    if (p_.kind == ThresholdKind::Td) observe_td(abs_td);
  }
  double e_fast() const { return e_fast_; }
  double e_slow() const { return e_slow_; }
  // td: sets the averages (a checkpoint's); finite and >= 0, else Error(OutOfRange).
  void set_averages(double e_fast, double e_slow);

 private:
  double schedule(int64_t t) const;
  double delta_general(int64_t t) const;
  double lowest_from_general(int64_t t) const;
  void observe_td(double abs_td);
  ThresholdParams p_;
  double e_fast_ = 0.0;
  double e_slow_ = 0.0;
};

}  // namespace xsq
