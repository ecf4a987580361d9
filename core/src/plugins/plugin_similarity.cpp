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
  if (d.jaccard_bound != nullptr) {  // NULL too when the plugin's struct_size ends before it
    double j = 0.0;
    clear_plugin_error();
    const int rc = d.jaccard_bound(instance_, 0.5, &j);
    if (rc < 0) {
      const std::string why = take_plugin_error();
      d.destroy(instance_);
      fail(ErrorCode::PluginCreate, label() + ": Jaccard bound query failed: " + why);
    }
    has_jaccard_ = rc > 0;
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
