/* libxsq C ABI: export macro, status codes, errors and versions. Included by xsq.h.
 *
 * Thread safety: the last error is per thread. Everything in this header may be called from any
 * thread at any time. */
#ifndef XSQ_COMMON_H
#define XSQ_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "xsq/version.h"

#if defined(XSQ_BUILDING_LIBRARY)
#define XSQ_API __attribute__((visibility("default")))
#else
#define XSQ_API
#endif

/* Marks a function that is kept (symbols only grow within an ABI major, docs/abi.md) but that a
 * newer call replaces; `msg` names the replacement. GCC and Clang warn where it is used
 * (-Wdeprecated-declarations); other compilers see nothing. Define XSQ_NO_DEPRECATION_WARNINGS
 * before including any libxsq header to silence every such warning. */
#if defined(XSQ_NO_DEPRECATION_WARNINGS) || defined(XSQ_BUILDING_LIBRARY)
#define XSQ_DEPRECATED(msg)
#elif defined(__GNUC__) || defined(__clang__)
#define XSQ_DEPRECATED(msg) __attribute__((deprecated(msg)))
#else
#define XSQ_DEPRECATED(msg)
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. XSQ_OK is 0; codes are append-only and never renumbered. */
typedef enum xsq_status {
  XSQ_OK = 0,
  XSQ_ERR_NULL_ARGUMENT = 1,    /* a required pointer argument was NULL */
  XSQ_ERR_INVALID_ARGUMENT = 2, /* an argument or configuration value is not acceptable */
  XSQ_ERR_OUT_OF_RANGE = 3,     /* an index, id or size outside its range */
  XSQ_ERR_UNKNOWN_KEY = 4,      /* a configuration key the library does not know */
  XSQ_ERR_WRONG_TYPE = 5,       /* a configuration value of the wrong type */
  XSQ_ERR_PARSE = 6,            /* a map or parameter text that does not parse (line, column) */
  XSQ_ERR_IO = 7,               /* a file that cannot be read or written (path) */
  XSQ_ERR_BUFFER_TOO_SMALL = 8, /* a caller-allocated buffer is too short; the length is reported */
  XSQ_ERR_CALLBACK = 9,         /* a user callback failed or returned something invalid */
  XSQ_ERR_NUMERIC = 10,         /* a NaN, infinite or out-of-range number (e.g. from a plugin) */
  XSQ_ERR_UNKNOWN_NAME = 11,    /* an algorithm, scenario or plugin name that is not known */
  XSQ_ERR_OUT_OF_MEMORY = 12,
  XSQ_ERR_INTERNAL = 13,                /* a bug in libxsq: please report it */
  XSQ_ERR_PLUGIN_NOT_LOADABLE = 14,     /* dlopen failed */
  XSQ_ERR_PLUGIN_NO_ENTRY = 15,         /* the library has no xsq_plugin_entry symbol */
  XSQ_ERR_PLUGIN_ABI_MISMATCH = 16,     /* the plugin was built for another plugin ABI major */
  XSQ_ERR_PLUGIN_STRUCT_SIZE = 17,      /* the descriptor's struct_size is too small */
  XSQ_ERR_PLUGIN_MISSING_FUNCTION = 18, /* a required function pointer is NULL */
  XSQ_ERR_PLUGIN_INVALID_NAME = 19,     /* the plugin name is not [a-z0-9_]+ */
  XSQ_ERR_PLUGIN_DUPLICATE = 20,        /* a plugin of that name was already loaded */
  XSQ_ERR_PLUGIN_CREATE = 21,           /* the plugin's create() failed (bad parameters) */
  XSQ_ERR_PLUGIN_CONTRACT = 22,         /* the plugin broke the similarity contract */
  XSQ_ERR_STATE = 23,                   /* a call out of order (e.g. step before reset) */
  XSQ_ERR_CANCELLED = 24                /* a callback asked to stop */
} xsq_status;

/* The message of the last failed call on this thread ("" if none since the last success of a call
 * that clears it). Borrowed: valid until the next libxsq call on this thread. Never NULL. */
XSQ_API const char* xsq_last_error(void);
/* Fixed text for a status ("unknown status" for a value that is not one). Static; never NULL. */
XSQ_API const char* xsq_status_string(xsq_status status);

/* Versions of the library actually loaded, to compare with the XSQ_VERSION_* and XSQ_ABI_VERSION
 * macros of the headers compiled against. */
XSQ_API int32_t xsq_version_number(void);
XSQ_API const char* xsq_version_string(void); /* static */
XSQ_API int32_t xsq_abi_version(void);

#ifdef __cplusplus
}
#endif

#endif
