// The core's view of a similarity function (docs/similarity.md). Plugins loaded by the registry
// (plugin_registry.hpp) implement it; tests may implement it directly.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace xsq {

// One state-action pair as the similarity sees it: the state's features and the action's.
struct PairView {
  const double* state;
  size_t state_len;
  const double* action;
  size_t action_len;
};

class Similarity {
 public:
  virtual ~Similarity() = default;
  virtual std::string name() const = 0;
  // out[i] = f(p, batch[i]) for i < n. Implementations check the values they return: a value that
  // is NaN, infinite or outside [0, 1] throws Error(Numeric) naming the function and the pair.
  virtual void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const = 0;
  // A radius bound R(delta): f(p, q) >= delta implies ||x(s) - x(u)|| <= R(delta).
  virtual bool has_radius() const { return false; }
  virtual double radius(double /*delta*/) const { return 0.0; }
  // A Jaccard bound J(delta): f(p, q) >= delta implies |Z(s) n Z(u)| / |Z(s) u Z(u)| >= J(delta),
  // Z(s) the indices of the non-zero state features (two empty sets: 1). MinHash LSH uses it.
  virtual bool has_jaccard_bound() const { return false; }
  virtual double jaccard_bound(double /*delta*/) const { return 0.0; }
};

// The Jaccard index of the sets of non-zero entries of a[0..na) and b[0..nb) (missing entries
// count as zero; two empty sets give 1): the quantity Similarity::jaccard_bound bounds.
double nonzero_jaccard(const double* a, size_t na, const double* b, size_t nb);

// Creates a similarity by name and parameter text ("key=value;key=value"); throws
// Error(UnknownName) naming an unknown function, or the function's own error.
using SimilarityFactory =
    std::function<std::shared_ptr<Similarity>(const std::string& name, const std::string& params)>;

}  // namespace xsq
