/* Helpers shared by the similarity plugins shipped with libxsq (header-only, C99, everything
 * static): the host pointer and error reporting, the parameter-text reader of the syntax
 * documented in xsq/sys/plugin.h, number parsing, and the distance kernels. A plugin of your own
 * may copy this file; it depends on nothing but xsq/sys/plugin.h and the C library. */
#ifndef XSQ_PLUGIN_UTIL_H
#define XSQ_PLUGIN_UTIL_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xsq/sys/plugin.h"

#if defined(__GNUC__) || defined(__clang__)
#define XSQP_UNUSED __attribute__((unused))
#define XSQP_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define XSQP_UNUSED
#define XSQP_PRINTF(f, a)
#endif

#define XSQP_KEY_MAX 64
#define XSQP_VALUE_MAX 2048
#define XSQP_ERROR_MAX 512

/* The host's services, kept by xsqp_entry_host() when the host calls the entry. */
static const xsq_plugin_host* xsqp_host XSQP_UNUSED = NULL;

static XSQP_UNUSED void xsqp_entry_host(const xsq_plugin_host* host) {
  if (host != NULL && host->struct_size >= sizeof(xsq_plugin_host)) xsqp_host = host;
}

/* Formats a message and hands it to the host's set_error. */
static XSQP_UNUSED XSQP_PRINTF(1, 2) void xsqp_fail(const char* format, ...) {
  char message[XSQP_ERROR_MAX];
  va_list args;
  va_start(args, format);
  vsnprintf(message, sizeof message, format, args);
  va_end(args);
  if (xsqp_host != NULL && xsqp_host->set_error != NULL) xsqp_host->set_error(message);
}

/* One key=value item of a parameter text. */
typedef struct xsqp_item {
  char key[XSQP_KEY_MAX + 1];
  char value[XSQP_VALUE_MAX + 1];
} xsqp_item;

static XSQP_UNUSED int xsqp_blank(char c) {
  return c == ' ' || c == '\t';
}

/* Reads the next item of the parameter text at *cursor and advances it. Returns 1 with *item
 * filled, 0 at the end of the text, -1 after xsqp_fail (an item without '=', an empty or bad key, a
 * key or value too long). */
static XSQP_UNUSED int xsqp_next(const char** cursor, xsqp_item* item) {
  const char* p = *cursor;
  for (;;) {
    const char *start, *end, *eq, *k0, *k1, *v0, *v1;
    size_t i;
    while (xsqp_blank(*p)) ++p;
    if (*p == '\0') {
      *cursor = p;
      return 0;
    }
    if (*p == ';') { /* empty item */
      ++p;
      continue;
    }
    start = p;
    end = strchr(start, ';');
    if (end == NULL) end = start + strlen(start);
    *cursor = *end == ';' ? end + 1 : end;
    eq = (const char*)memchr(start, '=', (size_t)(end - start));
    if (eq == NULL) {
      xsqp_fail("parameter item '%.*s' is not key=value", (int)(end - start), start);
      return -1;
    }
    k0 = start;
    k1 = eq;
    while (k1 > k0 && xsqp_blank(k1[-1])) --k1;
    v0 = eq + 1;
    while (v0 < end && xsqp_blank(*v0)) ++v0;
    v1 = end;
    while (v1 > v0 && xsqp_blank(v1[-1])) --v1;
    if (k1 == k0) {
      xsqp_fail("parameter item '%.*s' has an empty key", (int)(end - start), start);
      return -1;
    }
    if ((size_t)(k1 - k0) > XSQP_KEY_MAX) {
      xsqp_fail("parameter key '%.*s...' is longer than %d characters", 16, k0, XSQP_KEY_MAX);
      return -1;
    }
    for (i = 0; k0 + i < k1; ++i) {
      const char c = k0[i];
      if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) {
        xsqp_fail("parameter key '%.*s' is not [a-z0-9_]+", (int)(k1 - k0), k0);
        return -1;
      }
    }
    if ((size_t)(v1 - v0) > XSQP_VALUE_MAX) {
      xsqp_fail("the value of parameter '%.*s' is longer than %d characters", (int)(k1 - k0), k0,
                XSQP_VALUE_MAX);
      return -1;
    }
    memcpy(item->key, k0, (size_t)(k1 - k0));
    item->key[k1 - k0] = '\0';
    memcpy(item->value, v0, (size_t)(v1 - v0));
    item->value[v1 - v0] = '\0';
    return 1;
  }
}

/* Parses text as a finite C-locale number. Returns 0, or -1 after xsqp_fail naming `what`. */
static XSQP_UNUSED int xsqp_number(const char* what, const char* text, double* out) {
  char* end = NULL;
  double v;
  if (*text == '\0') {
    xsqp_fail("%s has no value", what);
    return -1;
  }
  v = strtod(text, &end);
  if (end == text || *end != '\0') {
    /* "sigma_s=0.1,sigma_a=1" (the separator of environment parameters) for a top-level
     * parameter: name the right separator (a mixed component's options have their own, ':') */
    if (*end == ',' && strchr(end, '=') != NULL && strncmp(what, "parameter '", 11) == 0)
      xsqp_fail("%s: '%s' is not a number (parameters are separated by ';', not ',')", what, text);
    else
      xsqp_fail("%s: '%s' is not a number", what, text);
    return -1;
  }
  if (!isfinite(v)) {
    xsqp_fail("%s: '%s' is not finite", what, text);
    return -1;
  }
  *out = v;
  return 0;
}

/* A number > 0 (bandwidths, weights). */
static XSQP_UNUSED int xsqp_positive(const char* what, const char* text, double* out) {
  if (xsqp_number(what, text, out) != 0) return -1;
  if (!(*out > 0.0)) {
    xsqp_fail("%s must be > 0, got %s", what, text);
    return -1;
  }
  return 0;
}

/* Which parts of a pair a plugin uses: the `parts` parameter. */
enum { XSQP_PARTS_BOTH = 0, XSQP_PARTS_STATE = 1, XSQP_PARTS_ACTION = 2 };

static XSQP_UNUSED int xsqp_parts(const char* text, int* out) {
  if (strcmp(text, "both") == 0) {
    *out = XSQP_PARTS_BOTH;
  } else if (strcmp(text, "state") == 0) {
    *out = XSQP_PARTS_STATE;
  } else if (strcmp(text, "action") == 0) {
    *out = XSQP_PARTS_ACTION;
  } else {
    xsqp_fail("parameter 'parts': '%s' is not one of both, state, action", text);
    return -1;
  }
  return 0;
}

/* The error for a key the plugin does not know. */
static XSQP_UNUSED int xsqp_unknown(const char* key, const char* known) {
  xsqp_fail("unknown parameter '%s' (known: %s)", key, known);
  return -1;
}

static XSQP_UNUSED int xsqp_repeated(const char* key) {
  xsqp_fail("parameter '%s' is given twice", key);
  return -1;
}

/* Parses parameter text whose only key is `parts` (inverse_distance, jaccard). Returns 0, or -1
 * after xsqp_fail naming the key at fault. */
static XSQP_UNUSED int xsqp_parse_parts_only(const char* params, int* parts) {
  int seen = 0, rc;
  xsqp_item item;
  *parts = XSQP_PARTS_BOTH;
  while ((rc = xsqp_next(&params, &item)) > 0) {
    if (strcmp(item.key, "parts") != 0) return xsqp_unknown(item.key, "parts");
    if (seen++) return xsqp_repeated(item.key);
    if (xsqp_parts(item.value, parts) != 0) return -1;
  }
  return rc < 0 ? -1 : 0;
}

/* A heap copy of a plugin's parsed configuration, its instance (NULL after xsqp_fail when out of
 * memory). Instances made so are freed by xsqp_free. */
static XSQP_UNUSED void* xsqp_copy(const void* config, size_t size) {
  void* self = malloc(size);
  if (self == NULL) {
    xsqp_fail("out of memory");
    return NULL;
  }
  memcpy(self, config, size);
  return self;
}

static XSQP_UNUSED void xsqp_free(void* instance) {
  free(instance);
}

/* Defines the entry of a library that carries one similarity function, `descriptor`. */
#define XSQP_SINGLE_ENTRY(descriptor)                                           \
  XSQ_PLUGIN_EXPORT const xsq_similarity_plugin* xsq_plugin_entry(              \
      uint32_t host_abi_version, uint32_t index, const xsq_plugin_host* host) { \
    (void)host_abi_version;                                                     \
    xsqp_entry_host(host);                                                      \
    return index == 0 ? &(descriptor) : NULL;                                   \
  }

/* Squared Euclidean distance of two vectors of n values. */
static XSQP_UNUSED double xsqp_sqdist(const double* a, const double* b, size_t n) {
  double s = 0.0;
  size_t i;
  for (i = 0; i < n; ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return s;
}

/* Checks that every pair of the batch has p's feature lengths. Returns 0, or -1 after xsqp_fail. */
static XSQP_UNUSED int xsqp_same_lengths(const xsq_pair* p, const xsq_pair* batch, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) {
    if (batch[i].state_len != p->state_len || batch[i].action_len != p->action_len) {
      xsqp_fail(
          "pair %zu of the batch has %zu state and %zu action features, the first pair %zu and "
          "%zu",
          i, batch[i].state_len, batch[i].action_len, p->state_len, p->action_len);
      return -1;
    }
  }
  return 0;
}

#endif
