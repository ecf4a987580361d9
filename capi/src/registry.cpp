// The C ABI of the similarity plugin registry (xsq/registry.h) over xsq::PluginRegistry.
#include <cstdint>
#include <limits>
#include <string>

#include "capi_internal.hpp"
#include "handles.hpp"
#include "registry_internal.hpp"
#include "xsq/core/similarity_structure.hpp"

namespace {

using xsq::ErrorCode;
using xsq::fail;

int32_t to_count(size_t n) {
  if (n > static_cast<size_t>(std::numeric_limits<int32_t>::max()))
    fail(ErrorCode::OutOfRange, "count " + std::to_string(n) + " does not fit in int32_t");
  return static_cast<int32_t>(n);
}

void check_pair(const xsq_pair& p, const std::string& what) {
  if (p.state == nullptr && p.state_len > 0)
    fail(ErrorCode::NullArgument,
         "argument '" + what + ".state' is NULL with state_len " + std::to_string(p.state_len));
  if (p.action == nullptr && p.action_len > 0)
    fail(ErrorCode::NullArgument,
         "argument '" + what + ".action' is NULL with action_len " + std::to_string(p.action_len));
}

xsq::Matrix to_matrix(const double* data, int32_t rows, int32_t cols, const char* rows_name,
                      const char* cols_name, const char* data_name) {
  if (rows < 1)
    fail(ErrorCode::OutOfRange,
         std::string("argument '") + rows_name + "' must be >= 1, got " + std::to_string(rows));
  if (cols < 0)
    fail(ErrorCode::OutOfRange,
         std::string("argument '") + cols_name + "' must be >= 0, got " + std::to_string(cols));
  if (cols > 0 && data == nullptr) xsq::capi::throw_null(data_name);
  xsq::Matrix m(rows, cols);
  for (int32_t i = 0; i < rows; ++i)
    for (int32_t j = 0; j < cols; ++j)
      m(i, j) = data[static_cast<size_t>(i) * static_cast<size_t>(cols) + static_cast<size_t>(j)];
  return m;
}

xsq::CheckOptions check_options(int32_t samples, uint64_t seed) {
  if (samples < 1)
    fail(ErrorCode::OutOfRange, "argument 'samples' must be >= 1, got " + std::to_string(samples));
  xsq::CheckOptions o;
  o.samples = samples;
  o.seed = seed;
  return o;
}

}  // namespace

extern "C" {

XSQ_API xsq_status xsq_registry_create(xsq_registry** out) {
  XSQ_TRY("xsq_registry_create") {
    XSQ_CHECK_NOT_NULL(out);
    auto r = std::make_unique<xsq_registry>();
    r->owned = std::make_unique<xsq::PluginRegistry>();
    r->registry = r->owned.get();
    *out = r.release();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_registry_destroy(xsq_registry* registry) {
  if (registry == nullptr || registry->owned == nullptr) return;  // NULL or the shared one
  delete registry;
}

XSQ_API xsq_status xsq_registry_default(xsq_registry** out) {
  XSQ_TRY("xsq_registry_default") {
    XSQ_CHECK_NOT_NULL(out);
    // Never destroyed, like the registry it wraps (libraries must outlive late static users).
    static xsq_registry* shared = [] {
      auto* r = new xsq_registry();
      r->registry = &xsq::PluginRegistry::shared();
      return r;
    }();
    *out = shared;
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_load(xsq_registry* registry, const char* path) {
  XSQ_TRY("xsq_registry_load") {
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(path);
    registry->registry->load(path);
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_scan(xsq_registry* registry, int32_t* out_added) {
  XSQ_TRY("xsq_registry_scan") {
    XSQ_CHECK_NOT_NULL(registry);
    const size_t added = registry->registry->scan();
    if (out_added != nullptr) *out_added = to_count(added);
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_scan_folder(xsq_registry* registry, const char* folder,
                                            int32_t* out_added) {
  XSQ_TRY("xsq_registry_scan_folder") {
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(folder);
    const size_t added = registry->registry->scan_folder(folder);
    if (out_added != nullptr) *out_added = to_count(added);
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_search_path(char* buffer, size_t buffer_len, size_t* out_len) {
  XSQ_TRY("xsq_registry_search_path") {
    std::string joined;
    for (const auto& d : xsq::PluginRegistry::search_path()) {
      if (!joined.empty()) joined += ':';
      joined += d;
    }
    xsq::capi::copy_string(joined, buffer, buffer_len, out_len);
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_num_loaded(const xsq_registry* registry, int32_t* out) {
  XSQ_TRY("xsq_registry_num_loaded") {
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(out);
    *out = to_count(registry->registry->num_loaded());
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_loaded(const xsq_registry* registry, int32_t index,
                                       const char** out_name, const char** out_description,
                                       const char** out_version, const char** out_path) {
  XSQ_TRY("xsq_registry_loaded") {
    XSQ_CHECK_NOT_NULL(registry);
    if (index < 0)
      fail(ErrorCode::OutOfRange, "argument 'index' is negative (" + std::to_string(index) + ")");
    const xsq::PluginInfo& info = registry->registry->loaded_at(static_cast<size_t>(index));
    if (out_name != nullptr) *out_name = info.name.c_str();
    if (out_description != nullptr) *out_description = info.description.c_str();
    if (out_version != nullptr) *out_version = info.version.c_str();
    if (out_path != nullptr) *out_path = info.path.c_str();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_num_refused(const xsq_registry* registry, int32_t* out) {
  XSQ_TRY("xsq_registry_num_refused") {
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(out);
    *out = to_count(registry->registry->num_refused());
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_registry_refused(const xsq_registry* registry, int32_t index,
                                        const char** out_path, xsq_status* out_status,
                                        const char** out_message) {
  XSQ_TRY("xsq_registry_refused") {
    XSQ_CHECK_NOT_NULL(registry);
    if (index < 0)
      fail(ErrorCode::OutOfRange, "argument 'index' is negative (" + std::to_string(index) + ")");
    const xsq::PluginRefusal& r = registry->registry->refused_at(static_cast<size_t>(index));
    if (out_path != nullptr) *out_path = r.path.c_str();
    if (out_status != nullptr) *out_status = xsq::capi::to_status(r.code);
    if (out_message != nullptr) *out_message = r.message.c_str();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_create(const xsq_registry* registry, const char* name,
                                         const char* params, xsq_similarity** out) {
  XSQ_TRY("xsq_similarity_create") {
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(name);
    XSQ_CHECK_NOT_NULL(out);
    auto s = std::make_unique<xsq_similarity>();
    s->similarity = registry->registry->create(name, params != nullptr ? params : "");
    s->name = s->similarity->name();
    *out = s.release();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_similarity_destroy(xsq_similarity* similarity) {
  delete similarity;
}

XSQ_API xsq_status xsq_similarity_name(const xsq_similarity* similarity, const char** out) {
  XSQ_TRY("xsq_similarity_name") {
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out);
    *out = similarity->name.c_str();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_evaluate(const xsq_similarity* similarity, const xsq_pair* p,
                                           const xsq_pair* batch, size_t n, double* out) {
  XSQ_TRY("xsq_similarity_evaluate") {
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(p);
    if (n == 0) return xsq::capi::ok();
    XSQ_CHECK_NOT_NULL(batch);
    XSQ_CHECK_NOT_NULL(out);
    check_pair(*p, "p");
    for (size_t i = 0; i < n; ++i) check_pair(batch[i], "batch[" + std::to_string(i) + "]");
    static_assert(sizeof(xsq_pair) == sizeof(xsq::PairView), "one layout");
    similarity->similarity->evaluate(*reinterpret_cast<const xsq::PairView*>(p),
                                     reinterpret_cast<const xsq::PairView*>(batch), n, out);
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_radius(const xsq_similarity* similarity, double delta,
                                         int32_t* out_has_radius, double* out_radius) {
  XSQ_TRY("xsq_similarity_radius") {
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out_has_radius);
    if (!(delta > 0.0 && delta <= 1.0))
      fail(ErrorCode::OutOfRange,
           "argument 'delta' must be in (0, 1], got " + std::to_string(delta));
    const xsq::Similarity& f = *similarity->similarity;
    const bool has = f.has_radius();
    const double r = has ? f.radius(delta) : 0.0;
    *out_has_radius = has ? 1 : 0;
    if (out_radius != nullptr) *out_radius = r;
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_jaccard_bound(const xsq_similarity* similarity, double delta,
                                                int32_t* out_has_bound, double* out_bound) {
  XSQ_TRY("xsq_similarity_jaccard_bound") {
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out_has_bound);
    if (!(delta > 0.0 && delta <= 1.0))
      fail(ErrorCode::OutOfRange,
           "argument 'delta' must be in (0, 1], got " + std::to_string(delta));
    const xsq::Similarity& f = *similarity->similarity;
    const bool has = f.has_jaccard_bound();
    const double j = has ? f.jaccard_bound(delta) : 0.0;
    *out_has_bound = has ? 1 : 0;
    if (out_bound != nullptr) *out_bound = j;
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_check(const xsq_similarity* similarity,
                                        const double* state_features, int32_t num_states,
                                        int32_t state_dim, const double* action_features,
                                        int32_t num_actions, int32_t action_dim, int32_t samples,
                                        uint64_t seed) {
  XSQ_TRY("xsq_similarity_check") {
    XSQ_CHECK_NOT_NULL(similarity);
    const xsq::Matrix xs = to_matrix(state_features, num_states, state_dim, "num_states",
                                     "state_dim", "state_features");
    const xsq::Matrix ms = to_matrix(action_features, num_actions, action_dim, "num_actions",
                                     "action_dim", "action_features");
    xsq::check_similarity(*similarity->similarity, xs, ms, check_options(samples, seed));
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_similarity_check_env(const xsq_similarity* similarity, const xsq_env* env,
                                            int32_t samples, uint64_t seed) {
  XSQ_TRY("xsq_similarity_check_env") {
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(env);
    xsq::check_similarity(*similarity->similarity, env->env->state_features(),
                          env->env->action_features(), check_options(samples, seed));
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_similarity_structure(const xsq_env* env,
                                                const xsq_similarity* similarity, double threshold,
                                                double gamma, xsq_similarity_structure* out) {
  XSQ_TRY("xsq_env_similarity_structure") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out);
    const xsq::SimilarityStructure r =
        xsq::similarity_structure(*env->env, *similarity->similarity, threshold, gamma);
    xsq_similarity_structure o{};
    o.threshold = r.threshold;
    o.value_range = r.value_range;
    o.pairs = r.pairs;
    o.similar_pairs = r.similar_pairs;
    o.has_value_gap = r.value_gap ? 1 : 0;
    o.value_gap = r.value_gap.value_or(0.0);
    o.similar_states = r.similar_states;
    o.has_action_agreement = r.action_agreement ? 1 : 0;
    o.action_agreement = r.action_agreement.value_or(0.0);
    o.mean_neighbours = r.mean_neighbours;
    o.min_neighbours = r.min_neighbours;
    o.max_neighbours = r.max_neighbours;
    o.isolated_pairs = r.isolated_pairs;
    *out = o;
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

}  // extern "C"
