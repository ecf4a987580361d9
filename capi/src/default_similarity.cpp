// The similarity factory agents created through the C ABI resolve `similarity` with: the
// process-wide plugin registry, scanned on first use (XSQ_PLUGIN_PATH, else the folder of libxsq.so
// and the install prefix).
#include "xsq/core/plugin_registry.hpp"

namespace xsq::capi {
SimilarityFactory default_similarity_factory() {
  return xsq::default_similarity_factory();
}
}  // namespace xsq::capi
