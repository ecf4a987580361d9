/* libxsq C ABI: configurations. Included by xsq.h.
 *
 * A configuration is a set of typed key/value pairs. Every key the library knows has a type and a
 * default (see xsq_config_key_count / xsq_config_key_name and the keys reference); setting an
 * unknown key fails with XSQ_ERR_UNKNOWN_KEY, a value of another type with XSQ_ERR_WRONG_TYPE, both
 * naming the key. An integer may be given for a number key. A number outside the key's range fails
 * with XSQ_ERR_OUT_OF_RANGE and a string that is not one of the key's choices with
 * XSQ_ERR_INVALID_ARGUMENT, both naming the key and what it accepts; a failed set leaves the
 * configuration as it was.
 *
 * Thread safety: one configuration is used by one thread at a time; configurations are read,
 * never kept, by the calls they are passed to. */
#ifndef XSQ_CONFIG_H
#define XSQ_CONFIG_H

#include "xsq/common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct xsq_config xsq_config;

/* Creates an empty configuration (every key at its default). Caller owns *out; free with
 * xsq_config_destroy. */
XSQ_API xsq_status xsq_config_create(xsq_config** out);
/* Accepts NULL. */
XSQ_API void xsq_config_destroy(xsq_config* config);

XSQ_API xsq_status xsq_config_set_f64(xsq_config* config, const char* key, double value);
XSQ_API xsq_status xsq_config_set_i64(xsq_config* config, const char* key, int64_t value);
XSQ_API xsq_status xsq_config_set_bool(xsq_config* config, const char* key, int32_t value);
/* value is copied. */
XSQ_API xsq_status xsq_config_set_str(xsq_config* config, const char* key, const char* value);
/* Parses `text` by the key's type ("0.5", "80000", "true", "linear"). */
XSQ_API xsq_status xsq_config_set_from_string(xsq_config* config, const char* key,
                                              const char* text);

/* The value set, or the key's default. */
XSQ_API xsq_status xsq_config_get_f64(const xsq_config* config, const char* key, double* out);
XSQ_API xsq_status xsq_config_get_i64(const xsq_config* config, const char* key, int64_t* out);
XSQ_API xsq_status xsq_config_get_bool(const xsq_config* config, const char* key, int32_t* out);
/* Writes the value as text (any type) with its terminating NUL into the caller-allocated `buffer`
 * of `buffer_len` bytes and its length without the NUL into *out_len (if not NULL). buffer may be
 * NULL when buffer_len is 0, to query the length. A short buffer gives XSQ_ERR_BUFFER_TOO_SMALL
 * with *out_len set. */
XSQ_API xsq_status xsq_config_get_str(const xsq_config* config, const char* key, char* buffer,
                                      size_t buffer_len, size_t* out_len);

/* The schema: the number of known keys, and the name, type ("int", "f64", "str", "bool") and
 * one-line description of key `index`. The strings are static. */
XSQ_API int32_t xsq_config_key_count(void);
XSQ_API xsq_status xsq_config_key_info(int32_t index, const char** out_name, const char** out_type,
                                       const char** out_doc);

#ifdef __cplusplus
}
#endif

#endif
