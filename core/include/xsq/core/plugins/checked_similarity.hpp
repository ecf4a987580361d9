// A similarity whose values come from outside the core (a plugin instance, or a user's callback
// through the C ABI), checked the same way for every source: evaluate() throws Error(Numeric) for a
// value that is NaN, infinite or outside [0, 1], naming the function (label()), the pair's index in
// the batch and both pairs' features; radius() checks the bound (finite, >= 0) and widens it to
// R + 1e-9 * (1 + R) against rounding. The contract check (contract.hpp) checks such a similarity
// on its raw values (evaluate_raw), so a value out of range is a contract violation naming the
// pairs.
#pragma once

#include <cstddef>
#include <string>

#include "xsq/core/similarity.hpp"

namespace xsq::plugins {

class CheckedSimilarity : public Similarity {
 public:
  // How messages name this function: "similarity '<name>' (<path>)" for a plugin.
  virtual std::string label() const = 0;
  // The source's values, unchecked (n >= 1). Throws the source's own failure.
  virtual void evaluate_raw(const PairView& p, const PairView* batch, size_t n,
                            double* out) const = 0;

  // evaluate_raw, then every value checked.
  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const final;
  bool has_radius() const final { return has_radius_; }
  // The source's bound for 0 < delta <= 1, checked and widened; +infinity for delta <= 0 and 0
  // for delta > 1 (no call to the source); Error(OutOfRange) for NaN, Error(InvalidArgument)
  // without a bound.
  double radius(double delta) const final;
  bool has_jaccard_bound() const final { return has_jaccard_; }
  // The source's Jaccard bound for 0 < delta <= 1, checked (in [0, 1]) and lowered to
  // J - 1e-9 (at least 0) against rounding; 0 for delta <= 0 and 1 for delta > 1 (no call);
  // Error(OutOfRange) for NaN, Error(InvalidArgument) without a bound.
  double jaccard_bound(double delta) const final;

 protected:
  // The source's radius call: writes R(delta) and returns > 0, returns 0 for "no bound", or throws
  // the source's failure.
  virtual int radius_raw(double delta, double* out) const = 0;
  // The source's Jaccard-bound call, the same way (default: no bound).
  virtual int jaccard_raw(double /*delta*/, double* /*out*/) const { return 0; }
  // "(state [x, ...], action [m, ...])", as the messages of evaluate() show a pair.
  static std::string describe(const PairView& p);
  // Set by the constructor of a subclass from its source's answer (asked once, at creation).
  bool has_radius_ = false;
  bool has_jaccard_ = false;
};

}  // namespace xsq::plugins
