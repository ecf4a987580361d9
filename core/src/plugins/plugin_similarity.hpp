// The plugin-backed similarity: an xsq::Similarity over one instance of a plugin's similarity
// function, created from parameter text. It keeps the plugin library loaded while it lives; its
// values, radius bound and Jaccard bound go through the checks of CheckedSimilarity.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "loader.hpp"
#include "xsq/core/plugins/checked_similarity.hpp"

namespace xsq::plugins {

class PluginSimilarity final : public CheckedSimilarity {
 public:
  // Creates the instance (Error(PluginCreate) with the plugin's message when it fails) and asks
  // once whether it has a radius bound and a Jaccard bound (ABI 1.1).
  PluginSimilarity(std::shared_ptr<const Entry> entry, const std::string& params);
  ~PluginSimilarity() override;
  PluginSimilarity(const PluginSimilarity&) = delete;
  PluginSimilarity& operator=(const PluginSimilarity&) = delete;

  std::string name() const override { return entry_->info.name; }
  const std::string& path() const { return entry_->info.path; }
  // "similarity '<name>' (<path>)": how messages name this function.
  std::string label() const override {
    return "similarity '" + entry_->info.name + "' (" + path() + ")";
  }

  // The plugin's values, unchecked; a failure it reports is Error(InvalidArgument).
  void evaluate_raw(const PairView& p, const PairView* batch, size_t n, double* out) const override;

 protected:
  int radius_raw(double delta, double* out) const override;
  int jaccard_raw(double delta, double* out) const override;

 private:
  std::shared_ptr<const Entry> entry_;
  void* instance_ = nullptr;
};

}  // namespace xsq::plugins
