#include "plugin_similarity.hpp"

#include <cstddef>
#include <utility>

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

}  // namespace

PluginSimilarity::PluginSimilarity(std::shared_ptr<const Entry> entry, const std::string& params)
    : entry_(std::move(entry)) {
  const xsq_similarity_plugin& d = entry_->desc;
  clear_plugin_error();
  instance_ = d.create(params.c_str());
  if (instance_ == nullptr)
    fail(ErrorCode::PluginCreate,
         label() + ": create failed with parameters \"" + params + "\": " + take_plugin_error());
  // Whether the instance has a bound, asked once through `fn` (NULL: none; NULL too for a member
  // the plugin's struct_size ends before); a failure destroys the instance and names `what`.
  using BoundFn = int (*)(const void*, double, double*);
  const auto has_bound = [&](BoundFn fn, const char* what) {
    if (fn == nullptr) return false;
    double v = 0.0;
    clear_plugin_error();
    const int rc = fn(instance_, 0.5, &v);
    if (rc < 0) {
      const std::string why = take_plugin_error();
      d.destroy(instance_);
      fail(ErrorCode::PluginCreate, label() + ": " + what + " query failed: " + why);
    }
    return rc > 0;
  };
  has_radius_ = has_bound(d.radius, "radius");
  has_jaccard_ = has_bound(d.jaccard_bound, "Jaccard bound");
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

int PluginSimilarity::radius_raw(double delta, double* out) const {
  clear_plugin_error();
  const int rc = entry_->desc.radius(instance_, delta, out);
  if (rc < 0) fail(ErrorCode::InvalidArgument, label() + ": radius failed: " + take_plugin_error());
  return rc;
}

int PluginSimilarity::jaccard_raw(double delta, double* out) const {
  clear_plugin_error();
  const int rc = entry_->desc.jaccard_bound(instance_, delta, out);
  if (rc < 0)
    fail(ErrorCode::InvalidArgument, label() + ": jaccard_bound failed: " + take_plugin_error());
  return rc;
}

}  // namespace xsq::plugins
