// Test doubles for the similarity-based agents: C++ Similarity implementations (inverse distance,
// gaussian, a diagonal one, one given by an explicit table, one returning NaN) and helpers to reach
// the real plugins through the registry when they are built.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq_test {

inline double norm_of_difference(const double* a, const double* b, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}

// 1 / (||x(s)-x(u)|| + ||m(a)-m(b)|| + 1), radius 1/delta - 1 (optionally without the bound).
class InverseDistance final : public xsq::Similarity {
 public:
  explicit InverseDistance(bool with_radius = true) : with_radius_(with_radius) {}
  std::string name() const override { return "test_inverse_distance"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    ++calls;
    for (size_t i = 0; i < n; ++i) {
      const double ds = norm_of_difference(p.state, batch[i].state, p.state_len);
      const double da = norm_of_difference(p.action, batch[i].action, p.action_len);
      out[i] = 1.0 / (ds + da + 1.0);
    }
  }
  bool has_radius() const override { return with_radius_; }
  double radius(double delta) const override { return 1.0 / delta - 1.0; }
  mutable int64_t calls = 0;

 private:
  bool with_radius_;
};

// exp(-(ds^2 / (2 sigma_s^2) + da^2 / (2 sigma_a^2))), radius sigma_s sqrt(-2 ln delta).
class Gaussian final : public xsq::Similarity {
 public:
  Gaussian(double sigma_s, double sigma_a) : ss_(sigma_s), sa_(sigma_a) {}
  std::string name() const override { return "test_gaussian"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      const double ds = norm_of_difference(p.state, batch[i].state, p.state_len);
      const double da = norm_of_difference(p.action, batch[i].action, p.action_len);
      out[i] = std::exp(-(ds * ds / (2 * ss_ * ss_) + da * da / (2 * sa_ * sa_)));
    }
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return ss_ * std::sqrt(-2.0 * std::log(delta)); }

 private:
  double ss_, sa_;
};

// 1 for pairs with identical features, 0 otherwise.
class Diagonal final : public xsq::Similarity {
 public:
  std::string name() const override { return "test_diagonal"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      const bool same = norm_of_difference(p.state, batch[i].state, p.state_len) == 0.0 &&
                        norm_of_difference(p.action, batch[i].action, p.action_len) == 0.0;
      out[i] = same ? 1.0 : 0.0;
    }
  }
};

// An explicit symmetric table over pair ids, for hand-computed examples: the state features must be
// [s] and the action features [b] (one column each), so the pair is recovered from its features.
class Table final : public xsq::Similarity {
 public:
  Table(int32_t num_actions, std::vector<std::vector<double>> f)
      : na_(num_actions), f_(std::move(f)) {}
  std::string name() const override { return "test_table"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    const auto i = id(p);
    for (size_t k = 0; k < n; ++k) out[k] = f_[i][id(batch[k])];
  }

 private:
  size_t id(const xsq::PairView& v) const {
    return static_cast<size_t>(static_cast<int32_t>(v.state[0]) * na_ +
                               static_cast<int32_t>(v.action[0]));
  }
  int32_t na_;
  std::vector<std::vector<double>> f_;
};

// Inverse distance, but NaN for pairs whose state feature 0 is at least `from` (a raw
// Similarity that does not check its own values, so the agents' checks are exercised).
class NanFrom final : public xsq::Similarity {
 public:
  explicit NanFrom(double from) : from_(from) {}
  std::string name() const override { return "test_nan"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      const double ds = norm_of_difference(p.state, batch[i].state, p.state_len);
      out[i] =
          batch[i].state[0] >= from_ ? std::numeric_limits<double>::quiet_NaN() : 1.0 / (ds + 1.0);
    }
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return 1.0 / delta - 1.0; }

 private:
  double from_;
};

// A factory over a few doubles by name ("test_inverse_distance", "test_gaussian" with
// "sigma_s=...;sigma_a=..." ignored: 0.1 and 1, "test_gaussian_narrow": 0.02 and 0.1,
// "test_diagonal"); unknown names are Error(UnknownName) naming them.
inline xsq::SimilarityFactory test_factory() {
  return [](const std::string& name, const std::string&) -> std::shared_ptr<xsq::Similarity> {
    if (name == "test_inverse_distance") return std::make_shared<InverseDistance>();
    if (name == "test_gaussian") return std::make_shared<Gaussian>(0.1, 1.0);
    if (name == "test_gaussian_narrow") return std::make_shared<Gaussian>(0.02, 0.1);
    if (name == "test_diagonal") return std::make_shared<Diagonal>();
    xsq::fail(xsq::ErrorCode::UnknownName, "unknown similarity function '" + name + "'");
  };
}

// The registry over the shipped plugins of this build tree (nullptr when none is built).
inline xsq::PluginRegistry* built_plugins() {
  static xsq::PluginRegistry* registry = [] {
    auto* r = new xsq::PluginRegistry();
    r->scan_folder(XSQ_TEST_PLUGIN_DIR);
    return r;
  }();
  return registry->contains("inverse_distance") ? registry : nullptr;
}

// Features [s] / [b] for Table similarities.
inline xsq::Matrix id_features(int32_t n) {
  xsq::Matrix m(n, 1);
  for (int32_t i = 0; i < n; ++i) m(i, 0) = i;
  return m;
}

}  // namespace xsq_test
