#include <cstdint>
#include <new>
#include <string>
#include <variant>

#include "capi_internal.hpp"
#include "handles.hpp"

using xsq::capi::ok;

extern "C" {

XSQ_API xsq_status xsq_config_create(xsq_config** out) {
  XSQ_TRY("xsq_config_create") {
    XSQ_CHECK_NOT_NULL(out);
    *out = new xsq_config();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_config_destroy(xsq_config* config) {
  delete config;
}

#define XSQ_CONFIG_SETTER(fn, ctype, expr)                                  \
  XSQ_API xsq_status fn(xsq_config* config, const char* key, ctype value) { \
    XSQ_TRY(#fn) {                                                          \
      XSQ_CHECK_NOT_NULL(config);                                           \
      XSQ_CHECK_NOT_NULL(key);                                              \
      config->config.set(key, expr);                                        \
      return ok();                                                          \
    }                                                                       \
    XSQ_CATCH                                                               \
  }

XSQ_CONFIG_SETTER(xsq_config_set_f64, double, xsq::Value(value))
XSQ_CONFIG_SETTER(xsq_config_set_i64, int64_t, xsq::Value(value))
XSQ_CONFIG_SETTER(xsq_config_set_bool, int32_t, xsq::Value(value != 0))

XSQ_API xsq_status xsq_config_set_str(xsq_config* config, const char* key, const char* value) {
  XSQ_TRY("xsq_config_set_str") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    XSQ_CHECK_NOT_NULL(value);
    config->config.set(key, xsq::Value(std::string(value)));
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_config_set_from_string(xsq_config* config, const char* key,
                                              const char* text) {
  XSQ_TRY("xsq_config_set_from_string") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    XSQ_CHECK_NOT_NULL(text);
    config->config.set_from_string(key, text);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_config_get_f64(const xsq_config* config, const char* key, double* out) {
  XSQ_TRY("xsq_config_get_f64") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    XSQ_CHECK_NOT_NULL(out);
    const xsq::KeySpec* spec = xsq::find_key(key);
    if (spec != nullptr && spec->type != xsq::ValueType::Double)
      xsq::fail(xsq::ErrorCode::WrongType, std::string("configuration key '") + key + "' holds " +
                                               xsq::value_type_name(spec->type) + ", not a number");
    *out = config->config.get_double(key);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_config_get_i64(const xsq_config* config, const char* key, int64_t* out) {
  XSQ_TRY("xsq_config_get_i64") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    XSQ_CHECK_NOT_NULL(out);
    *out = config->config.get_int(key);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_config_get_bool(const xsq_config* config, const char* key, int32_t* out) {
  XSQ_TRY("xsq_config_get_bool") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    XSQ_CHECK_NOT_NULL(out);
    *out = config->config.get_bool(key) ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_config_get_str(const xsq_config* config, const char* key, char* buffer,
                                      size_t buffer_len, size_t* out_len) {
  XSQ_TRY("xsq_config_get_str") {
    XSQ_CHECK_NOT_NULL(config);
    XSQ_CHECK_NOT_NULL(key);
    const xsq::Value v = config->config.get(key);
    const xsq::KeySpec* spec = xsq::find_key(key);
    // A seed's text is its uint64, the text xsq_config_set_from_string takes back.
    const std::string text = spec != nullptr && xsq::is_seed_key(*spec)
                                 ? std::to_string(static_cast<uint64_t>(std::get<int64_t>(v)))
                                 : xsq::value_to_string(v);
    xsq::capi::copy_string(text, buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API int32_t xsq_config_key_count(void) {
  return static_cast<int32_t>(xsq::config_schema().size());
}

XSQ_API xsq_status xsq_config_key_info(int32_t index, const char** out_name, const char** out_type,
                                       const char** out_doc) {
  XSQ_TRY("xsq_config_key_info") {
    XSQ_CHECK_NOT_NULL(out_name);
    XSQ_CHECK_NOT_NULL(out_type);
    XSQ_CHECK_NOT_NULL(out_doc);
    const auto& schema = xsq::config_schema();
    if (index < 0 || static_cast<size_t>(index) >= schema.size())
      xsq::fail(xsq::ErrorCode::OutOfRange, "index " + std::to_string(index) + " outside [0, " +
                                                std::to_string(schema.size()) + ")");
    const xsq::KeySpec& k = schema[static_cast<size_t>(index)];
    static const char* const type_names[] = {"int", "f64", "str", "bool"};
    *out_name = k.key.c_str();
    *out_type = type_names[static_cast<int>(k.type)];
    *out_doc = k.doc.c_str();
    return ok();
  }
  XSQ_CATCH
}

}  // extern "C"
