/* libxsq C ABI: the similarity plugin registry and similarity instances. Included by xsq.h.
 *
 * A registry finds, loads and validates similarity plugins (libxsq_*.so libraries built against
 * xsq/sys/plugin.h) and creates similarity instances from them by name and parameter text
 * ("key=value;key=value", syntax in xsq/sys/plugin.h).
 *
 * Discovery happens only when asked: xsq_registry_load (one file, any name), xsq_registry_scan (the
 * folders of XSQ_PLUGIN_PATH, ':'-separated, which replaces the defaults when set; else the folder
 * of libxsq.so, its xsq/plugins subfolder, ../lib/xsq/plugins beside it, and the install folder
 * PREFIX/lib/xsq/plugins), xsq_registry_scan_folder (one folder). A scan opens only files named
 * libxsq_*.so, in name order within a folder, and never stops at a refused file. When two plugins
 * have the same name the first one found wins and the later one is refused
 * (XSQ_ERR_PLUGIN_DUPLICATE, naming both paths).
 *
 * Refusals, each with its own status and a message that starts with the library's path:
 *   XSQ_ERR_PLUGIN_NOT_LOADABLE      the file does not exist or dlopen fails (dlerror's reason)
 *   XSQ_ERR_PLUGIN_NO_ENTRY          no xsq_plugin_entry symbol, or it returns no descriptor
 *   XSQ_ERR_PLUGIN_ABI_MISMATCH      a descriptor built for another plugin ABI major
 *   XSQ_ERR_PLUGIN_STRUCT_SIZE       a descriptor's struct_size below the 1.0 size
 *   XSQ_ERR_PLUGIN_MISSING_FUNCTION  create, destroy or evaluate is NULL (named)
 *   XSQ_ERR_PLUGIN_INVALID_NAME      a name that is not 1 to 64 characters of [a-z0-9_]
 *   XSQ_ERR_PLUGIN_DUPLICATE         a name already loaded from another library
 * A library loads completely (all its descriptors) or not at all.
 *
 * Values returned by plugins are checked: a NaN, infinite or out-of-[0, 1] similarity is
 * XSQ_ERR_NUMERIC naming the plugin, its path, the pair's index in the batch and both pairs'
 * features; it is never used.
 *
 * Lifetime: a similarity instance keeps its plugin library loaded, also after the registry that
 * created it is destroyed.
 *
 * Thread safety: a registry may be used from several threads at once (loads and scans are
 * serialised inside); a scanned registry is read-only and may be shared. Distinct similarity
 * instances may be used concurrently; one instance may be evaluated from several threads at once
 * (plugins must allow it, see xsq/sys/plugin.h; for callback similarities see below).
 *
 * Similarity instances may also come from the caller's callbacks (xsq_similarity_create_callback,
 * below) rather than from a plugin. */
#ifndef XSQ_REGISTRY_H
#define XSQ_REGISTRY_H

#include "xsq/common.h"
#include "xsq/env.h"
#include "xsq/pair.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct xsq_registry xsq_registry;
typedef struct xsq_similarity xsq_similarity;

/* An empty registry (nothing loaded, no scan done). Caller owns *out; free with
 * xsq_registry_destroy. */
XSQ_API xsq_status xsq_registry_create(xsq_registry** out);
/* Accepts NULL, and is a no-op on the process-wide registry of xsq_registry_default. Libraries stay
 * loaded while similarity instances created from them live. */
XSQ_API void xsq_registry_destroy(xsq_registry* registry);
/* The process-wide registry, scanned (xsq_registry_scan) on the first call; thread-safe. Borrowed:
 * valid for the life of the process; do not destroy it. It is the registry agents use to resolve
 * the `similarity` configuration key. Loading more plugins into it is allowed. */
XSQ_API xsq_status xsq_registry_default(xsq_registry** out);

/* Loads the library at `path` (any file name). Loading a library already loaded by this registry
 * is a no-op. On refusal returns its status (see above), the message starts with the path, and the
 * refusal is also listed by xsq_registry_refused. */
XSQ_API xsq_status xsq_registry_load(xsq_registry* registry, const char* path);
/* Scans the search path for libxsq_*.so files this registry has not seen. *out_added (may be NULL)
 * receives the number of similarity functions added. Refused files do not fail the call: they are
 * listed by xsq_registry_refused. */
XSQ_API xsq_status xsq_registry_scan(xsq_registry* registry, int32_t* out_added);
/* Scans one folder like xsq_registry_scan does (a missing folder adds nothing). */
XSQ_API xsq_status xsq_registry_scan_folder(xsq_registry* registry, const char* folder,
                                            int32_t* out_added);
/* The folders xsq_registry_scan reads, joined with ':', into the caller-allocated `buffer` of
 * `buffer_len` bytes (with its NUL); *out_len (may be NULL) receives the length without the NUL.
 * buffer may be NULL with buffer_len 0 to query; a short buffer is XSQ_ERR_BUFFER_TOO_SMALL. */
XSQ_API xsq_status xsq_registry_search_path(char* buffer, size_t buffer_len, size_t* out_len);

/* The similarity functions loaded, in load order. */
XSQ_API xsq_status xsq_registry_num_loaded(const xsq_registry* registry, int32_t* out);
/* Entry `index` (0 <= index < num_loaded, else XSQ_ERR_OUT_OF_RANGE). Every out pointer may be
 * NULL. The strings are borrowed: valid until the registry is destroyed. */
XSQ_API xsq_status xsq_registry_loaded(const xsq_registry* registry, int32_t index,
                                       const char** out_name, const char** out_description,
                                       const char** out_version, const char** out_path);
/* The libraries refused, in the order met. */
XSQ_API xsq_status xsq_registry_num_refused(const xsq_registry* registry, int32_t* out);
/* Refusal `index`: the path, the status a load returned, and the message (which starts with the
 * path). Every out pointer may be NULL; the strings are borrowed until the registry is destroyed.
 */
XSQ_API xsq_status xsq_registry_refused(const xsq_registry* registry, int32_t index,
                                        const char** out_path, xsq_status* out_status,
                                        const char** out_message);

/* A similarity instance of the function `name` with parameter text `params` (NULL or "" for the
 * defaults). An unknown name is XSQ_ERR_UNKNOWN_NAME listing the loaded names; a bad parameter is
 * XSQ_ERR_PLUGIN_CREATE with the plugin's message, which names it. Caller owns *out; free with
 * xsq_similarity_destroy. */
XSQ_API xsq_status xsq_similarity_create(const xsq_registry* registry, const char* name,
                                         const char* params, xsq_similarity** out);
/* Accepts NULL. */
XSQ_API void xsq_similarity_destroy(xsq_similarity* similarity);
/* The function's name. Borrowed: valid until the instance is destroyed. */
XSQ_API xsq_status xsq_similarity_name(const xsq_similarity* similarity, const char** out);
/* out[i] = f(*p, batch[i]) for i < n, into the caller-allocated `out` of n doubles (n may be 0).
 * Every value is checked (finite, in [0, 1]): XSQ_ERR_NUMERIC otherwise, naming the pair. A feature
 * pointer may be NULL only with length 0. A plugin's own failure (e.g. pairs of different lengths)
 * is XSQ_ERR_INVALID_ARGUMENT with its message. */
XSQ_API xsq_status xsq_similarity_evaluate(const xsq_similarity* similarity, const xsq_pair* p,
                                           const xsq_pair* batch, size_t n, double* out);
/* The radius bound R(delta), 0 < delta <= 1 (else XSQ_ERR_OUT_OF_RANGE): f(p, q) >= delta implies
 * ||x(s) - x(u)|| <= R(delta). *out_has_radius receives 1 and *out_radius (may be NULL) the bound,
 * widened against rounding to R + 1e-9 * (1 + R), when the function has one; else 0 and 0.0. */
XSQ_API xsq_status xsq_similarity_radius(const xsq_similarity* similarity, double delta,
                                         int32_t* out_has_radius, double* out_radius);
/* Since 1.1. The Jaccard bound J(delta), 0 < delta <= 1 (else XSQ_ERR_OUT_OF_RANGE): f(p, q) >=
 * delta implies that the Jaccard index of the sets of non-zero state features of p and q is at
 * least J(delta) (plugin ABI 1.1, xsq/sys/plugin.h). *out_has_bound receives 1 and *out_bound (may
 * be NULL) the bound, lowered against rounding to max(0, J - 1e-9), when the function has one
 * (the jaccard plugin with parts=state: J(delta) = delta); else 0 and 0.0. */
XSQ_API xsq_status xsq_similarity_jaccard_bound(const xsq_similarity* similarity, double delta,
                                                int32_t* out_has_bound, double* out_bound);
/* The contract check (docs/similarity.md) on `samples` random pairs drawn (from `seed`) from the
 * features given: state_features is num_states x state_dim, action_features num_actions x
 * action_dim, row-major (a dim may be 0, its pointer then NULL). Verifies range ([0, 1], finite),
 * f(p,p) = 1, symmetry and determinism within 1e-12, and returns XSQ_ERR_PLUGIN_CONTRACT on the
 * first violation with a message naming the property, the pairs (state and action ids) and the
 * values; XSQ_OK when every sample passes. */
XSQ_API xsq_status xsq_similarity_check(const xsq_similarity* similarity,
                                        const double* state_features, int32_t num_states,
                                        int32_t state_dim, const double* action_features,
                                        int32_t num_actions, int32_t action_dim, int32_t samples,
                                        uint64_t seed);
/* The same check on an environment's state and action features. */
XSQ_API xsq_status xsq_similarity_check_env(const xsq_similarity* similarity, const xsq_env* env,
                                            int32_t samples, uint64_t seed);

/* The similarity structure of an environment (docs/similarity.md, "Similarity structure"): over
 * the (state, action) pairs of its non-terminal states, with Q* from value iteration at `gamma`,
 * how far the pairs the similarity puts at or above `threshold` agree in their optimal values and
 * their states in their optimal actions, and how many neighbours each pair has. Fields as named;
 * has_value_gap / has_action_agreement are 0 (and the value 0) when there is no similar pair /
 * similar state pair. */
typedef struct xsq_similarity_structure {
  double threshold;      /* delta */
  double value_range;    /* max - min of Q* over the pairs */
  int64_t pairs;         /* pairs of non-terminal states */
  int64_t similar_pairs; /* ordered (p, q), p != q, f(p, q) >= delta */
  int32_t has_value_gap;
  double value_gap;       /* sum f |Q*(p) - Q*(q)| / (value_range sum f), in [0, 1] */
  int64_t similar_states; /* ordered (s, u), s != u, max_a f((s,a), (u,a)) >= delta */
  int32_t has_action_agreement;
  double action_agreement; /* fraction of similar states sharing an optimal action */
  double mean_neighbours;  /* neighbours per pair */
  int64_t min_neighbours, max_neighbours, isolated_pairs;
} xsq_similarity_structure;
/* Computes it for `env` (which needs an exact model: else XSQ_ERR_INVALID_ARGUMENT) under
 * `similarity`; threshold in (0, 1] and gamma in [0, 1) (else XSQ_ERR_OUT_OF_RANGE naming them).
 * A similarity error keeps its status. Costs (pairs)^2 similarity values. */
XSQ_API xsq_status xsq_env_similarity_structure(const xsq_env* env,
                                                const xsq_similarity* similarity, double threshold,
                                                double gamma, xsq_similarity_structure* out);

/* Similarity functions from callbacks: a similarity instance whose values come from the caller's
 * code (any language with C callbacks) instead of a plugin. It is used exactly like a plugin
 * instance: xsq_similarity_evaluate, _radius, _check and _check_env, and by agents through
 * xsq_agent_create_with_similarity (agent.h).
 *
 * The callbacks mirror a plugin's evaluate() and radius() (xsq/sys/plugin.h), with the caller's
 * `user` pointer in place of the plugin instance: evaluate  out[i] = f(*p, batch[i]) for i < n (n
 * >= 1, one query pair against a batch, as plugins are called); 0 on success, anything else on
 * failure. radius    optional (NULL: no bound). For 0 < delta <= 1 writes R(delta) >= 0 such that
 *             f(p, q) >= delta implies ||x(s) - x(u)|| <= R(delta) and returns 1; returns 0 when
 *             there is no bound (for every delta), or -1 on failure. Asked once at creation, with
 *             delta 0.5, whether there is a bound.
 *   destroy   optional (NULL: none). Frees `user`; called exactly once (see below).
 * A callback that fails may first call xsq_similarity_set_callback_error with what was wrong.
 *
 * The checks are those of plugin values: a NaN, infinite or out-of-[0, 1] value is
 * XSQ_ERR_NUMERIC naming the callback ("similarity callback '<name>'"), the pair's index in the
 * batch and both pairs' features, and is never used; a failing callback is XSQ_ERR_CALLBACK with
 * its message. Either stops an agent's step before any Q-value is written.
 *
 * Threads and lifetime: callbacks run on the thread that called into libxsq (libxsq starts no
 * threads). Like a plugin instance, one callback similarity may be evaluated from several threads
 * at once: when the handle, or several agents created with it, are used from several threads,
 * evaluate and radius may run concurrently with the same `user` and must allow it; otherwise use
 * it from one thread at a time (or create one per thread). Agents created with the handle share
 * it: `destroy` runs once the handle and every such agent are destroyed, on the thread that
 * destroys the last of them. */
typedef int (*xsq_similarity_evaluate_fn)(void* user, const xsq_pair* p, const xsq_pair* batch,
                                          size_t n, double* out);
typedef int (*xsq_similarity_radius_fn)(void* user, double delta, double* out_radius);
typedef void (*xsq_user_destroy_fn)(void* user);

/* A similarity instance over the callbacks, named `name` in messages and by xsq_similarity_name
 * (NULL or "": "callback"; at most 64 bytes). `evaluate` is required; `radius`, `user` and
 * `destroy` may be NULL. Ownership of `user` passes with the call: `destroy` (when not NULL) is
 * called exactly once, when the instance is freed (xsq_similarity_destroy and every agent sharing
 * it), or before this function returns when it fails: XSQ_ERR_NULL_ARGUMENT for a NULL evaluate or
 * out, XSQ_ERR_INVALID_ARGUMENT for a longer name, XSQ_ERR_CALLBACK when the radius query fails.
 * Caller owns *out; free with xsq_similarity_destroy. */
XSQ_API xsq_status xsq_similarity_create_callback(const char* name,
                                                  xsq_similarity_evaluate_fn evaluate,
                                                  xsq_similarity_radius_fn radius, void* user,
                                                  xsq_user_destroy_fn destroy,
                                                  xsq_similarity** out);
/* Records the message of a similarity callback's failure (copied), reported after the callback's
 * name in xsq_last_error(). Call it on the thread of the failing callback, before returning. */
XSQ_API void xsq_similarity_set_callback_error(const char* message);

#ifdef __cplusplus
}
#endif

#endif
