// libFuzzer target: every shipped plugin's parameter parser, through the registry (the plugins
// are loaded from the build tree: XSQ_FUZZ_PLUGIN_DIR). The first byte picks the plugin, the rest
// is the parameter text. create() either gives an instance, which is then evaluated on two pairs
// (values checked by the host), or fails with an xsq::Error naming the parameter.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/similarity.hpp"

namespace {
const char* const kPlugins[] = {"inverse_distance", "gaussian", "jaccard", "mixed"};

xsq::PluginRegistry& registry() {
  static xsq::PluginRegistry* r = [] {
    auto* reg = new xsq::PluginRegistry();
    reg->scan_folder(XSQ_FUZZ_PLUGIN_DIR);
    for (const char* name : kPlugins)
      if (!reg->contains(name)) std::abort();  // the build's plugins must load
    // And every plugin the build ships is in kPlugins: a new one must be added here (and seeds for
    // it to corpus/plugin_params/, first byte its index).
    for (const auto& info : reg->loaded()) {
      bool listed = false;
      for (const char* name : kPlugins) listed = listed || info.name == name;
      if (!listed) std::abort();
    }
    return reg;
  }();
  return *r;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string name = kPlugins[data[0] % (sizeof kPlugins / sizeof kPlugins[0])];
  const std::string params(reinterpret_cast<const char*>(data + 1), size - 1);
  if (params.find('\0') != std::string::npos) return 0;  // C strings end at the NUL
  std::shared_ptr<xsq::Similarity> f;
  try {
    f = registry().create(name, params);
  } catch (const xsq::Error&) {
    return 0;
  }
  const double xs[2][4] = {{0.1, 0.2, 0.0, 1.0}, {0.3, 0.2, 1.0, 0.0}};
  const double ms[2][2] = {{1.0, 0.0}, {0.0, 1.0}};
  const xsq::PairView p{xs[0], 4, ms[0], 2};
  const xsq::PairView batch[2] = {{xs[0], 4, ms[0], 2}, {xs[1], 4, ms[1], 2}};
  double out[2];
  try {
    f->evaluate(p, batch, 2, out);
    if (f->has_radius()) (void)f->radius(0.8);
  } catch (const xsq::Error&) {
  }
  return 0;
}
