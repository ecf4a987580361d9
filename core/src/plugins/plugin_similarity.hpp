// The plugin-backed similarity: an xsq::Similarity over one instance of a plugin's similarity
// function, created from parameter text. It keeps the plugin library loaded while it lives, checks
// every value the plugin returns, and widens the plugin's radius bound against rounding.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "loader.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq::plugins {

class PluginSimilarity final : public Similarity {
 public:
  // Creates the instance (Error(PluginCreate) with the plugin's message when it fails) and asks
  // once whether it has a radius bound.
  PluginSimilarity(std::shared_ptr<const Entry> entry, const std::string& params);
  ~PluginSimilarity() override;
  PluginSimilarity(const PluginSimilarity&) = delete;
  PluginSimilarity& operator=(const PluginSimilarity&) = delete;

  std::string name() const override { return entry_->info.name; }
  const std::string& path() const { return entry_->info.path; }
  // "similarity '<name>' (<path>)": how messages name this function.
  std::string label() const { return "similarity '" + entry_->info.name + "' (" + path() + ")"; }

  // The plugin's values, unchecked (for check_similarity).
  void evaluate_raw(const PairView& p, const PairView* batch, size_t n, double* out) const;

  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override;
  bool has_radius() const override { return has_radius_; }
  double radius(double delta) const override;

 private:
  std::shared_ptr<const Entry> entry_;
  void* instance_ = nullptr;
  bool has_radius_ = false;
};

}  // namespace xsq::plugins
