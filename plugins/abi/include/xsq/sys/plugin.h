/* libxsq similarity plugin ABI: the only header a similarity plugin needs (with xsq/pair.h, which
 * it includes). It lives under xsq/sys/, apart from the client's xsq/xsq.h, which does not include
 * it; the old spelling xsq/plugin.h still includes it.
 *
 * A plugin is a shared library named libxsq_<anything>.so that exports one symbol,
 * xsq_plugin_entry (see below), and nothing else. It includes only this header and does not link
 * libxsq: everything it needs from the host comes through the xsq_plugin_host table passed to the
 * entry. Build it with hidden visibility, export only the entry (a linker version script
 * `{ global: xsq_plugin_entry; local: *; };`) and link it with -Wl,-z,defs.
 *
 * A similarity function compares two state-action pairs p = (x(s), m(a)) and q = (x(u), m(b))
 * (docs/similarity.md). Its contract, checked by the host on what the plugin returns: every value
 * is finite and in [0, 1], f(p, p) = 1, f(p, q) = f(q, p), and f is deterministic. A value that is
 * NaN, infinite or outside [0, 1] is an error naming the plugin and the pair; it is never used.
 *
 * Parameter text. create() receives the instance's parameters as one NUL-terminated string, the
 * same syntax for every plugin:
 *
 *     key=value;key=value
 *
 * Items are separated by ';'. Each item is key=value; keys are [a-z0-9_]+; blanks (space, tab)
 * around keys and values are ignored, as are empty items (so "" and "a=1;" are valid). The value
 * is everything after the first '=' up to the next ';', so values cannot contain ';'. Numbers are
 * C-locale decimal (strtod). Unless a plugin documents otherwise a key may appear once. An unknown
 * key, a repeated key or a bad value makes create() fail with a message that names the key.
 *
 * Threads. The host never calls the entry from two threads at once (loads are serialised across the
 * process, also between registries), and calls it once per process: a library whose entry has run
 * stays loaded until the process exits, so the services table a plugin keeps in a static is written
 * once, before any of its instances exists. The host may call evaluate(), radius() and
 * jaccard_bound() on one
 * instance from several threads at once (they take a const instance and must not modify it);
 * create() and destroy() of distinct instances may also run concurrently. None of the functions may
 * throw (C++ plugins catch everything), abort or exit.
 *
 * Crashes. Before a host loads a file for the first time it probes it in a separate process
 * (xsq-plugin-probe): dlopen, the entry, every descriptor, and create(""), evaluate() on sample
 * pairs, radius(), jaccard_bound() and destroy(). A file that crashes, aborts, exits or hangs there
 * is refused. After that the plugin runs inside the host: a plugin that crashes, aborts or exits in
 * evaluate() (or anywhere) on other inputs ends the host process, as any shared library would.
 *
 * Versioning. XSQ_PLUGIN_ABI_VERSION is (major << 16) | minor. The host refuses a descriptor whose
 * major differs from its own. Within one major the descriptor only grows at the end: new members
 * are optional, and the host reads only the first struct_size bytes (members beyond them count as
 * NULL), so a plugin built against an older minor keeps working with a newer host and the other
 * way round. The offsets below are pinned by static assertions. */
#ifndef XSQ_SYS_PLUGIN_H
#define XSQ_SYS_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#include "xsq/pair.h"

#ifdef __cplusplus
extern "C" {
#endif

#define XSQ_PLUGIN_ABI_MAJOR 1
#define XSQ_PLUGIN_ABI_MINOR 1
#define XSQ_PLUGIN_ABI_VERSION ((uint32_t)((XSQ_PLUGIN_ABI_MAJOR << 16) | XSQ_PLUGIN_ABI_MINOR))
#define XSQ_PLUGIN_ABI_VERSION_MAJOR(v) ((uint32_t)(v) >> 16)
#define XSQ_PLUGIN_ABI_VERSION_MINOR(v) ((uint32_t)(v)&0xffffu)

/* The name of the one symbol a plugin library exports. */
#define XSQ_PLUGIN_ENTRY_SYMBOL "xsq_plugin_entry"

/* Marks the entry symbol as exported when a plugin is compiled with hidden visibility. */
#if defined(__GNUC__) || defined(__clang__)
#define XSQ_PLUGIN_EXPORT __attribute__((visibility("default")))
#else
#define XSQ_PLUGIN_EXPORT
#endif

/* xsq_pair, the state-action pair evaluate() compares, is in xsq/pair.h. */

/* Services of the host, passed to the entry. The table and its functions stay valid for as long as
 * the library is loaded; a plugin may keep the pointer (typically in a static variable). */
typedef struct xsq_plugin_host {
  uint32_t abi_version; /* the host's XSQ_PLUGIN_ABI_VERSION */
  uint32_t struct_size; /* sizeof(xsq_plugin_host) of the host */
  /* Records the message of a failure about to be reported (create() returning NULL, evaluate() or
   * radius() returning non-zero). Copied; call it on the thread of the failing call, before
   * returning. The host prefixes it with the plugin's name and path, so the message need only say
   * what was wrong ("unknown parameter 'sigma' (known: sigma_s, sigma_a)"). */
  void (*set_error)(const char* message);
} xsq_plugin_host;

/* The descriptor of one similarity function. Lives in the plugin (usually a static const) and
 * must stay valid while the library is loaded. */
typedef struct xsq_similarity_plugin {
  /* Must be XSQ_PLUGIN_ABI_VERSION and sizeof(xsq_similarity_plugin) as seen by the plugin. */
  uint32_t abi_version;
  uint32_t struct_size;
  /* Required: the stable name users select it by, [a-z0-9_]+, at most 64 characters, unique among
   * the loaded plugins (the first one found wins). */
  const char* name;
  /* One line of text and a version string ("1.0.0"); NULL is read as "". */
  const char* description;
  const char* version;

  /* Required. Creates an instance from the parameter text (never NULL; "" for the defaults).
   * Returns NULL on failure after calling host->set_error with a message naming the parameter. */
  void* (*create)(const char* params);
  /* Required. Frees an instance (never called with NULL). */
  void (*destroy)(void* instance);
  /* Required. out[i] = f(*p, batch[i]) for i < n (n >= 1). Returns 0 on success; non-zero after
   * host->set_error on failure (e.g. feature vectors of different lengths). */
  int (*evaluate)(const void* instance, const xsq_pair* p, const xsq_pair* batch, size_t n,
                  double* out);

  /* Optional (NULL: none). A radius bound: for 0 < delta <= 1, writes R(delta) >= 0 such that
   * f(p, q) >= delta implies ||x(s) - x(u)|| <= R(delta) (Euclidean norm of the state parts) and
   * returns 1. Returns 0 when this instance has no such bound (for every delta), or -1 after
   * host->set_error on failure. The host asks once after create() whether there is a bound. */
  int (*radius)(const void* instance, double delta, double* out_radius);
  /* Since ABI 1.1. Optional (NULL, or a struct_size that ends before it: none). A Jaccard bound:
   * for 0 < delta <= 1, writes J(delta) in [0, 1] such that f(p, q) >= delta implies
   * |Z(s) n Z(u)| / |Z(s) u Z(u)| >= J(delta), where Z(s) = { i : x_i(s) != 0 } is the set of
   * the non-zero state features of p's state (two empty sets: 1; vectors of different lengths:
   * missing features count as zero), and returns 1. Returns 0 when this instance has no such
   * bound (for every delta), or -1 after host->set_error on failure. The host asks once after
   * create() whether there is a bound; with one, neighbours.index = lsh finds candidate states by
   * MinHash (docs/performance.md). The jaccard plugin with parts=state has J(delta) = delta. */
  int (*jaccard_bound)(const void* instance, double delta, double* out_jaccard);
} xsq_similarity_plugin;

/* The size of the version 1.0 descriptor: a smaller struct_size is refused. */
#define XSQ_SIMILARITY_PLUGIN_SIZE_1_0 \
  (offsetof(xsq_similarity_plugin, radius) + sizeof(int (*)(const void*, double, double*)))
/* The size of the version 1.1 descriptor (with jaccard_bound). */
#define XSQ_SIMILARITY_PLUGIN_SIZE_1_1 \
  (offsetof(xsq_similarity_plugin, jaccard_bound) + sizeof(int (*)(const void*, double, double*)))

/* The entry, exported by every plugin library under the name XSQ_PLUGIN_ENTRY_SYMBOL. The host
 * calls it with its own XSQ_PLUGIN_ABI_VERSION, index 0, 1, 2, ... until it returns NULL (one
 * library may carry several similarity functions), and its services table. The returned
 * descriptors must stay valid while the library is loaded. A plugin may return NULL for index 0
 * when it cannot work with host_abi_version; the host then refuses the library. */
typedef const xsq_similarity_plugin* (*xsq_plugin_entry_fn)(uint32_t host_abi_version,
                                                            uint32_t index,
                                                            const xsq_plugin_host* host);

XSQ_PLUGIN_EXPORT const xsq_similarity_plugin* xsq_plugin_entry(uint32_t host_abi_version,
                                                                uint32_t index,
                                                                const xsq_plugin_host* host);

/* Offsets of the 1.0 and 1.1 layouts, pinned (LP64 and ILP32: pointers after two uint32_t). */
#if defined(__cplusplus) && __cplusplus >= 201103L
#define XSQ_PLUGIN_STATIC_ASSERT(c, m) static_assert(c, m)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define XSQ_PLUGIN_STATIC_ASSERT(c, m) _Static_assert(c, m)
#else /* C99: a negative array size fails to compile */
#define XSQ_PLUGIN_STATIC_ASSERT_CAT2(a, b) a##b
#define XSQ_PLUGIN_STATIC_ASSERT_CAT(a, b) XSQ_PLUGIN_STATIC_ASSERT_CAT2(a, b)
#define XSQ_PLUGIN_STATIC_ASSERT(c, m) \
  typedef char XSQ_PLUGIN_STATIC_ASSERT_CAT(xsq_plugin_static_assert_, __LINE__)[(c) ? 1 : -1]
#endif

XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, abi_version) == 0, "abi_version at 0");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, struct_size) == 4, "struct_size at 4");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, name) == 8, "name at 8");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, description) == 8 + sizeof(void*),
                         "description");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, version) == 8 + 2 * sizeof(void*),
                         "version");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, create) == 8 + 3 * sizeof(void*),
                         "create");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, destroy) == 8 + 4 * sizeof(void*),
                         "destroy");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, evaluate) == 8 + 5 * sizeof(void*),
                         "evaluate");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, radius) == 8 + 6 * sizeof(void*),
                         "radius");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_similarity_plugin, jaccard_bound) == 8 + 7 * sizeof(void*),
                         "jaccard_bound");
XSQ_PLUGIN_STATIC_ASSERT(XSQ_SIMILARITY_PLUGIN_SIZE_1_0 == 8 + 7 * sizeof(void*), "1.0 size");
XSQ_PLUGIN_STATIC_ASSERT(sizeof(xsq_similarity_plugin) == XSQ_SIMILARITY_PLUGIN_SIZE_1_1,
                         "1.1 size");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_plugin_host, set_error) == 8, "set_error at 8");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_pair, state) == 0, "pair.state");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_pair, state_len) == sizeof(void*), "pair.state_len");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_pair, action) == 2 * sizeof(void*), "pair.action");
XSQ_PLUGIN_STATIC_ASSERT(offsetof(xsq_pair, action_len) == 3 * sizeof(void*), "pair.action_len");

#ifdef __cplusplus
}
#endif

#endif
