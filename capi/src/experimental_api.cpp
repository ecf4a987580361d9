// The experimental tier of the C ABI (xsq/experimental.h): the experiment protocol's metric and
// the environment-spec parser, over the very functions the xsq-experiment runner calls.
#define XSQ_EXPERIMENTAL_API
#include "xsq/experimental.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "capi_internal.hpp"
#include "handles.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/experiment/experiment.hpp"

using xsq::ErrorCode;
using xsq::fail;
using xsq::capi::ok;

struct xsq_env_spec {
  xsq::EnvironmentSpec spec;
};

namespace {

// parse_environment_spec, its errors prefixed by the spec's text.
xsq::EnvironmentSpec parse_spec(const char* text) {
  try {
    return xsq::parse_environment_spec(text);
  } catch (const xsq::Error& e) {
    fail(e.code(), std::string("spec '") + text + "': " + e.what());
  }
}

}  // namespace

extern "C" {

XSQ_API xsq_status xsq_experimental_first_stable_maximum(const double* returns, size_t n,
                                                         int64_t eval_every, size_t window,
                                                         double* out_reward, size_t* out_index,
                                                         int64_t* out_step) {
  XSQ_TRY("xsq_experimental_first_stable_maximum") {
    XSQ_CHECK_NOT_NULL(returns);
    if (n == 0) fail(ErrorCode::InvalidArgument, "the curve is empty (n = 0)");
    for (size_t k = 0; k < n; ++k)
      if (!std::isfinite(returns[k]))
        fail(ErrorCode::Numeric, "returns[" + std::to_string(k) +
                                     "] = " + std::to_string(returns[k]) + " is not finite");
    if (eval_every < 0)
      fail(ErrorCode::OutOfRange, "eval_every = " + std::to_string(eval_every) + " is negative");
    if (n > 1 && eval_every > std::numeric_limits<int64_t>::max() / static_cast<int64_t>(n - 1))
      fail(ErrorCode::OutOfRange, "eval_every = " + std::to_string(eval_every) + " times " +
                                      std::to_string(n - 1) + " points exceeds int64_t");
    const xsq::StableMaximum m =
        xsq::first_stable_maximum(std::vector<double>(returns, returns + n), eval_every, window);
    if (out_reward != nullptr) *out_reward = m.reward;
    if (out_index != nullptr) *out_index = m.index;
    if (out_step != nullptr) *out_step = m.step;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_experimental_env_spec_parse(const char* text, xsq_env_spec** out) {
  XSQ_TRY("xsq_experimental_env_spec_parse") {
    XSQ_CHECK_NOT_NULL(text);
    XSQ_CHECK_NOT_NULL(out);
    auto h = std::make_unique<xsq_env_spec>();
    h->spec = parse_spec(text);
    *out = h.release();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_experimental_env_spec_destroy(xsq_env_spec* spec) {
  delete spec;
}

XSQ_API xsq_status xsq_experimental_env_spec_name(const xsq_env_spec* spec, const char** out) {
  XSQ_TRY("xsq_experimental_env_spec_name") {
    XSQ_CHECK_NOT_NULL(spec);
    XSQ_CHECK_NOT_NULL(out);
    *out = spec->spec.name.c_str();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_experimental_env_spec_count(const xsq_env_spec* spec, int32_t* out) {
  XSQ_TRY("xsq_experimental_env_spec_count") {
    XSQ_CHECK_NOT_NULL(spec);
    XSQ_CHECK_NOT_NULL(out);
    *out = static_cast<int32_t>(spec->spec.values.size());
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_experimental_env_spec_value(const xsq_env_spec* spec, int32_t index,
                                                   const char** out_key, const char** out_value) {
  XSQ_TRY("xsq_experimental_env_spec_value") {
    XSQ_CHECK_NOT_NULL(spec);
    const auto& values = spec->spec.values;
    if (index < 0 || static_cast<size_t>(index) >= values.size())
      fail(ErrorCode::OutOfRange, "index " + std::to_string(index) + " is outside [0, " +
                                      std::to_string(values.size()) + ")");
    if (out_key != nullptr) *out_key = values[static_cast<size_t>(index)].first.c_str();
    if (out_value != nullptr) *out_value = values[static_cast<size_t>(index)].second.c_str();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_experimental_env_create_spec(const char* text, const xsq_config* base,
                                                    xsq_env** out) {
  XSQ_TRY("xsq_experimental_env_create_spec") {
    XSQ_CHECK_NOT_NULL(text);
    XSQ_CHECK_NOT_NULL(out);
    const xsq::EnvironmentSpec spec = parse_spec(text);
    xsq::Config cfg = xsq::capi::config_or_default(base);
    for (const auto& [key, value] : spec.values) {
      xsq::Config probe;
      probe.set_from_string(key, value);
      if (cfg.is_set(key) && !(cfg.get(key) == probe.get(key)))
        fail(ErrorCode::InvalidArgument, std::string("spec '") + text + "' sets " + key + " = " +
                                             value + " but base sets it to " +
                                             xsq::value_to_string(cfg.get(key)));
      cfg.set(key, probe.get(key));
    }
    *out = xsq::capi::wrap_env(xsq::make_environment(spec.name, cfg));
    return ok();
  }
  XSQ_CATCH
}

}  // extern "C"
