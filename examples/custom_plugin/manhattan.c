/* A minimal similarity plugin: the Manhattan (L1) similarity
 *
 *     f(p, q) = 1 / (1 + (|x(s) - x(u)|_1 + |m(a) - m(b)|_1) / scale)
 *
 * with one parameter, scale > 0 (default 1): "scale=2". It satisfies the contract libxsq checks
 * (finite, in [0, 1], f(p, p) = 1, symmetric, deterministic) and declares a radius bound: since
 * the Euclidean norm is at most the L1 norm, f >= delta implies
 * ||x(s) - x(u)|| <= |x(s) - x(u)|_1 <= scale * (1/delta - 1).
 *
 * Everything a plugin needs is in xsq/sys/plugin.h; it does not link libxsq. Build it as
 * libxsq_<name>.so with hidden visibility and export only xsq_plugin_entry (see CMakeLists.txt),
 * then put the folder holding it in XSQ_PLUGIN_PATH. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xsq/sys/plugin.h"

/* The host's services, given to the entry; set_error explains a failure to the user. */
static const xsq_plugin_host* host = NULL;

static void report(const char* message) {
  if (host != NULL) host->set_error(message);
}

typedef struct manhattan {
  double scale;
} manhattan;

/* Parameters arrive as "key=value;key=value" (the syntax of xsq/sys/plugin.h). This plugin knows
 * one key; anything else is an error that names it. */
static void* manhattan_create(const char* params) {
  manhattan cfg = {1.0};
  const char* p = params;
  char message[256];
  while (*p != '\0') {
    const char* end = strchr(p, ';');
    size_t len = end != NULL ? (size_t)(end - p) : strlen(p);
    if (len > 0) {
      char item[128];
      char* eq;
      char* tail = NULL;
      if (len >= sizeof item) {
        report("parameter text item too long");
        return NULL;
      }
      memcpy(item, p, len);
      item[len] = '\0';
      eq = strchr(item, '=');
      if (eq == NULL) {
        snprintf(message, sizeof message, "parameter item '%s' is not key=value", item);
        report(message);
        return NULL;
      }
      *eq = '\0';
      if (strcmp(item, "scale") != 0) {
        snprintf(message, sizeof message, "unknown parameter '%s' (known: scale)", item);
        report(message);
        return NULL;
      }
      cfg.scale = strtod(eq + 1, &tail);
      if (tail == eq + 1 || *tail != '\0' || !isfinite(cfg.scale) || !(cfg.scale > 0.0)) {
        snprintf(message, sizeof message, "parameter 'scale': '%s' is not a number > 0", eq + 1);
        report(message);
        return NULL;
      }
    }
    p += len;
    if (*p == ';') ++p;
  }
  {
    manhattan* self = (manhattan*)malloc(sizeof *self);
    if (self == NULL) {
      report("out of memory");
      return NULL;
    }
    *self = cfg;
    return self;
  }
}

static void manhattan_destroy(void* instance) {
  free(instance);
}

static double l1(const double* a, const double* b, size_t n) {
  double s = 0.0;
  size_t i;
  for (i = 0; i < n; ++i) s += fabs(a[i] - b[i]);
  return s;
}

/* One pair p against a batch: out[i] = f(p, batch[i]). Return 0, or non-zero after report(). */
static int manhattan_evaluate(const void* instance, const xsq_pair* p, const xsq_pair* batch,
                              size_t n, double* out) {
  const manhattan* self = (const manhattan*)instance;
  size_t i;
  for (i = 0; i < n; ++i) {
    if (batch[i].state_len != p->state_len || batch[i].action_len != p->action_len) {
      report("pairs of different feature lengths");
      return 1;
    }
    out[i] = 1.0 / (1.0 + (l1(p->state, batch[i].state, p->state_len) +
                           l1(p->action, batch[i].action, p->action_len)) /
                              self->scale);
  }
  return 0;
}

/* Optional: the radius bound R(delta), used to find neighbours by a radius search. */
static int manhattan_radius(const void* instance, double delta, double* out_radius) {
  const manhattan* self = (const manhattan*)instance;
  *out_radius = self->scale * (1.0 / delta - 1.0);
  return 1;
}

static const xsq_similarity_plugin descriptor = {
    XSQ_PLUGIN_ABI_VERSION,        /* abi_version: the header's, checked by the host */
    sizeof(xsq_similarity_plugin), /* struct_size */
    "manhattan",                   /* name: [a-z0-9_]+, how users select it */
    "1 / (1 + L1 distance / scale); scale > 0 (default 1)",
    "1.0.0",
    manhattan_create,
    manhattan_destroy,
    manhattan_evaluate,
    manhattan_radius, /* may be NULL */
    NULL,             /* jaccard_bound (ABI 1.1): may be NULL */
};

/* The one exported symbol. The host calls it with index 0, 1, ... until it returns NULL. */
XSQ_PLUGIN_EXPORT const xsq_similarity_plugin* xsq_plugin_entry(uint32_t host_abi_version,
                                                                uint32_t index,
                                                                const xsq_plugin_host* h) {
  (void)host_abi_version; /* the host refuses a descriptor of another ABI major */
  host = h;
  return index == 0 ? &descriptor : NULL;
}
