// Internal to the C ABI: what the registry and similarity handles hold (for agent.cpp and others
// that resolve similarities through a registry handle).
#pragma once

#include <memory>
#include <string>

#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/similarity.hpp"

struct xsq_registry {
  std::unique_ptr<xsq::PluginRegistry> owned;  // null for the process-wide registry
  xsq::PluginRegistry* registry = nullptr;     // owned.get() or &PluginRegistry::shared()
};

struct xsq_similarity {
  std::shared_ptr<xsq::Similarity> similarity;  // keeps its plugin library loaded
  std::string name;
};

namespace xsq::capi {
// The registry behind a handle, and its similarity factory (for make_agent).
inline PluginRegistry& registry_of(const xsq_registry* r) {
  return *r->registry;
}
inline SimilarityFactory factory_of(const xsq_registry* r) {
  return r->registry->factory();
}
}  // namespace xsq::capi
