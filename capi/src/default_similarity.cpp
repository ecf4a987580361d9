// Placeholder until the plugin registry is built in (issue 3 replaces this file with the default
// registry's factory): no similarity functions are available.
#include "xsq/core/similarity.hpp"

namespace xsq::capi {
SimilarityFactory default_similarity_factory() { return {}; }
}  // namespace xsq::capi
