#include "plugin_similarity.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

#include "format.hpp"

namespace xsq::plugins {

namespace {

static_assert(sizeof(PairView) == sizeof(xsq_pair), "PairView and xsq_pair share one layout");
static_assert(offsetof(PairView, state) == offsetof(xsq_pair, state), "PairView::state");
static_assert(offsetof(PairView, state_len) == offsetof(xsq_pair, state_len), "state_len");
static_assert(offsetof(PairView, action) == offsetof(xsq_pair, action), "PairView::action");
static_assert(offsetof(PairView, action_len) == offsetof(xsq_pair, action_len), "action_len");

inline const xsq_pair* as_pairs(const PairView* p) {
  return reinterpret_cast<const xsq_pair*>(p);
}

// Radius bounds are widened by this relative amount, so that rounding in the evaluation of f can
// never exclude a pair with f >= delta from a radius search.
constexpr double kRadiusSlack = 1e-9;

}  // namespace

PluginSimilarity::PluginSimilarity(std::shared_ptr<const Entry> entry, const std::string& params)
    : entry_(std::move(entry)) {
  const xsq_similarity_plugin& d = entry_->desc;
  clear_plugin_error();
  instance_ = d.create(params.c_str());
  if (instance_ == nullptr)
    fail(ErrorCode::PluginCreate,
         label() + ": create failed with parameters \"" + params + "\": " + take_plugin_error());
  if (d.radius != nullptr) {
    double r = 0.0;
    clear_plugin_error();
    const int rc = d.radius(instance_, 0.5, &r);
    if (rc < 0) {
      const std::string why = take_plugin_error();
      d.destroy(instance_);
      fail(ErrorCode::PluginCreate, label() + ": radius query failed: " + why);
    }
    has_radius_ = rc > 0;
  }
}

PluginSimilarity::~PluginSimilarity() {
  entry_->desc.destroy(instance_);
}

void PluginSimilarity::evaluate_raw(const PairView& p, const PairView* batch, size_t n,
                                    double* out) const {
  if (n == 0) return;
  clear_plugin_error();
  if (entry_->desc.evaluate(instance_, as_pairs(&p), as_pairs(batch), n, out) != 0)
    fail(ErrorCode::InvalidArgument, label() + ": evaluate failed: " + take_plugin_error());
}

void PluginSimilarity::evaluate(const PairView& p, const PairView* batch, size_t n,
                                double* out) const {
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

double PluginSimilarity::radius(double delta) const {
  if (!has_radius_) fail(ErrorCode::InvalidArgument, label() + " has no radius bound");
  if (std::isnan(delta))
    fail(ErrorCode::OutOfRange, label() + ": radius bound asked for delta NaN");
  // Outside (0, 1] no plugin call is needed: all pairs qualify for delta <= 0, none for delta
  // > 1.
  if (delta <= 0.0) return std::numeric_limits<double>::infinity();
  if (delta > 1.0) return 0.0;
  double r = 0.0;
  clear_plugin_error();
  const int rc = entry_->desc.radius(instance_, delta, &r);
  if (rc < 0) fail(ErrorCode::InvalidArgument, label() + ": radius failed: " + take_plugin_error());
  if (rc == 0)
    fail(ErrorCode::PluginContract,
         label() + " declared a radius bound but gave none for delta " + format_number(delta));
  if (!std::isfinite(r) || r < 0.0)
    fail(ErrorCode::Numeric, label() + " returned the radius bound " + format_number(r) +
                                 " for delta " + format_number(delta) +
                                 " (must be finite and >= 0)");
  return r + kRadiusSlack * (1.0 + r);
}

}  // namespace xsq::plugins
