/* libxsq C ABI, experimental tier: calls that are not frozen yet. Not included by xsq.h.
 *
 * The promise (docs/abi.md): unlike the stable xsq.h, whose functions never change or go away
 * within libxsq.so.1, everything declared here MAY CHANGE OR GO AWAY IN ANY MINOR RELEASE. A
 * changed signature gets a new name; a removed function is named in CHANGELOG.md. The functions
 * are exported by libxsq.so under the prefix xsq_experimental_, so a program that uses one fails to
 * link (rather than misbehaving) against a libxsq without it.
 *
 * Opting in: define XSQ_EXPERIMENTAL_API before including this header (or with -D). Without it the
 * header stops the compilation with an error that says so, so that no one depends on this tier by
 * accident.
 *
 * What is here: the experiment protocol's metric (the first stable maximum of docs/protocol.md)
 * and the environment-spec parser ("name:param=value,..."), the very code of the xsq-experiment
 * runner, so that the bindings (Python's xsq.tune) reuse them instead of writing their own.
 *
 * Conventions and thread safety are those of xsq.h: every fallible call returns xsq_status with a
 * message in xsq_last_error() naming the function and the argument; out-pointers are written only
 * on success; distinct handles may be used concurrently. */
#ifndef XSQ_EXPERIMENTAL_H
#define XSQ_EXPERIMENTAL_H

#ifndef XSQ_EXPERIMENTAL_API
#error \
    "xsq/experimental.h is libxsq's experimental tier, which may change or go away in any minor release (docs/abi.md): define XSQ_EXPERIMENTAL_API before including it to opt in"
#endif

#include "xsq/common.h"
#include "xsq/config.h"
#include "xsq/env.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The first stable maximum of an evaluation curve R_0..R_K (n = K + 1 points, docs/protocol.md):
 * H_k = min(R_k..R_K), M = max_k H_k, and its index, the first k with H_k = M. With window W > 0,
 * H_k = min(R_k..R_min(k+W-1, K)) (W points, fewer at the end); W = 0, or W >= n, is the metric to
 * the end of the curve, and W = 1 gives the curve's first maximum. Writes M to *out_reward, the
 * index to *out_index and eval_every * index to *out_step (each may be NULL). `returns` (n values,
 * borrowed for the call) is required: NULL is XSQ_ERR_NULL_ARGUMENT; n = 0 is
 * XSQ_ERR_INVALID_ARGUMENT; a NaN or infinite value is XSQ_ERR_NUMERIC naming its index
 * ("returns[3]"); eval_every < 0, or a step beyond int64_t, is XSQ_ERR_OUT_OF_RANGE. This is the
 * metric the xsq-experiment runner reports, bit for bit. */
XSQ_API xsq_status xsq_experimental_first_stable_maximum(const double* returns, size_t n,
                                                         int64_t eval_every, size_t window,
                                                         double* out_reward, size_t* out_index,
                                                         int64_t* out_step);

/* A parsed environment spec: the text "name" or "name:param=value,param=value", as the runner's
 * --env takes it. A parameter is one of the environment's keys, written without its prefix
 * ("slip" for the grid's env.slip, "max_steps" for env.cliffwalking.max_steps) or in full. */
typedef struct xsq_env_spec xsq_env_spec;

/* Parses `text` (required) against the registered environments and their keys. An unknown
 * environment is XSQ_ERR_UNKNOWN_NAME listing the known ones; an unknown parameter
 * XSQ_ERR_UNKNOWN_KEY listing the environment's; a parameter given twice or an item that is not
 * PARAM=VALUE XSQ_ERR_INVALID_ARGUMENT; a value that is not of the key's type or out of its range
 * the status xsq_config_set_from_string gives. Every message names the spec text and the key or
 * item. Caller owns *out; free with xsq_experimental_env_spec_destroy. */
XSQ_API xsq_status xsq_experimental_env_spec_parse(const char* text, xsq_env_spec** out);
/* Accepts NULL. */
XSQ_API void xsq_experimental_env_spec_destroy(xsq_env_spec* spec);
/* The environment's name ("grid"). Borrowed: valid until the spec is destroyed. */
XSQ_API xsq_status xsq_experimental_env_spec_name(const xsq_env_spec* spec, const char** out);
/* The number of parameters the text gives (0 for a bare name). */
XSQ_API xsq_status xsq_experimental_env_spec_count(const xsq_env_spec* spec, int32_t* out);
/* Parameter `index` (0 <= index < count, else XSQ_ERR_OUT_OF_RANGE), in the order of the text:
 * its full key ("env.slip") and its value text as written ("0.1"), ready for
 * xsq_config_set_from_string. Either out pointer may be NULL; the strings are borrowed until the
 * spec is destroyed. */
XSQ_API xsq_status xsq_experimental_env_spec_value(const xsq_env_spec* spec, int32_t index,
                                                   const char** out_key, const char** out_value);

/* The environment of a spec: xsq_env_create(name, c) where c holds the keys set in `base` (may be
 * NULL) and the spec's values. A key that both set must agree: base setting one of the spec's keys
 * to another value is XSQ_ERR_INVALID_ARGUMENT naming the spec, the key and both values (so a
 * value is never silently replaced, whichever side it came from; values compare as the key's type
 * holds them, so 0 and 0.0 agree on a number key). The parse errors are those of
 * xsq_experimental_env_spec_parse, the construction errors those of xsq_env_create. Caller owns
 * *out; free with xsq_env_destroy. */
XSQ_API xsq_status xsq_experimental_env_create_spec(const char* text, const xsq_config* base,
                                                    xsq_env** out);

#ifdef __cplusplus
}
#endif

#endif
