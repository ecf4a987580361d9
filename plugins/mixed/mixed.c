/* mixed: a weighted sum of component similarities over chosen columns (docs/similarity.md; the
 * paper's w1 * Gaussian(position) + w2 * ExactMatch(category) example, Section 2.2)
 *
 *     f(p, q) = sum_i w_i f_i(p, q) / sum_i w_i
 *
 * The columns of a pair are its state features followed by its action features: with d_s state
 * features, column c is state feature c for c < d_s and action feature c - d_s otherwise.
 * Parameters: one item per component, at least one, in any order; a kind may appear several
 * times:
 *     gaussian=COLUMNS[:sigma=S][:w=W]   exp(-||y_C - z_C||^2 / (2 S^2)), S > 0 (default 1)
 *     match=COLUMNS[:w=W]                1 when y_c == z_c for every listed column c, else 0
 *     jaccard=COLUMNS[:w=W]              |P n Q| / |P u Q| of the non-zero listed columns
 *                                        (two empty sets give 1)
 * COLUMNS is a comma-separated list of column numbers and inclusive ranges a-b ("0,1", "0-3,7");
 * a column may not repeat within one component. W > 0 (default 1); the weights are normalised to
 * sum 1. Example: "gaussian=0,1:sigma=0.5:w=2;match=2;jaccard=3-5".
 * A column beyond the pair's features is an error of evaluate(). No radius bound. */
#include "xsq_plugin_util.h"

#define MIXED_MAX_COMPONENTS 64
#define MIXED_MAX_COLUMNS 4096
#define MIXED_MAX_COLUMN 1000000L

enum { MIXED_GAUSSIAN = 0, MIXED_MATCH = 1, MIXED_JACCARD = 2 };
static const char* const mixed_kind_name[] = {"gaussian", "match", "jaccard"};

typedef struct component {
  int kind;
  double weight;
  double c; /* gaussian: 1 / (2 sigma^2) */
  size_t num_columns;
  size_t max_column;
  size_t* columns;
} component;

typedef struct mixed {
  size_t num_components;
  double total_weight;
  size_t max_column;
  component components[MIXED_MAX_COMPONENTS];
} mixed;

static void mixed_free(mixed* self) {
  size_t i;
  if (self == NULL) return;
  for (i = 0; i < self->num_components; ++i) free(self->components[i].columns);
  free(self);
}

/* Parses COLUMNS (text[0..len)) into comp. Returns 0, or -1 after xsqp_fail. */
static int mixed_columns(const char* what, const char* text, size_t len, component* comp) {
  size_t i = 0;
  size_t cap = 16;
  comp->columns = (size_t*)malloc(cap * sizeof(size_t));
  if (comp->columns == NULL) {
    xsqp_fail("out of memory");
    return -1;
  }
  comp->num_columns = 0;
  comp->max_column = 0;
  if (len == 0) {
    xsqp_fail("%s: no columns given (e.g. 0,1 or 0-3)", what);
    return -1;
  }
  while (i < len) {
    long lo, hi, c;
    size_t j = i, k;
    char buf[32];
    char* end;
    const char* dash;
    while (j < len && text[j] != ',') ++j;
    /* item text[i..j) */
    if (j == i || j - i >= sizeof buf) {
      xsqp_fail("%s: bad column list '%.*s' (an empty or overlong item)", what, (int)len, text);
      return -1;
    }
    memcpy(buf, text + i, j - i);
    buf[j - i] = '\0';
    dash = strchr(buf, '-');
    if (buf[0] < '0' || buf[0] > '9') {
      xsqp_fail("%s: bad column '%s' in '%.*s' (columns are numbers >= 0 or ranges a-b)", what, buf,
                (int)len, text);
      return -1;
    }
    lo = strtol(buf, &end, 10);
    if (dash != NULL) {
      if (end != dash || dash[1] < '0' || dash[1] > '9') {
        xsqp_fail("%s: bad column range '%s' in '%.*s'", what, buf, (int)len, text);
        return -1;
      }
      hi = strtol(dash + 1, &end, 10);
    } else {
      hi = lo;
    }
    if (*end != '\0') {
      xsqp_fail("%s: bad column '%s' in '%.*s' (columns are numbers >= 0 or ranges a-b)", what, buf,
                (int)len, text);
      return -1;
    }
    if (lo > hi) {
      xsqp_fail("%s: empty column range '%s' (%ld > %ld)", what, buf, lo, hi);
      return -1;
    }
    if (hi > MIXED_MAX_COLUMN) {
      xsqp_fail("%s: column %ld is too large (at most %ld)", what, hi, MIXED_MAX_COLUMN);
      return -1;
    }
    for (c = lo; c <= hi; ++c) {
      for (k = 0; k < comp->num_columns; ++k) {
        if (comp->columns[k] == (size_t)c) {
          xsqp_fail("%s: column %ld is listed twice", what, c);
          return -1;
        }
      }
      if (comp->num_columns == MIXED_MAX_COLUMNS) {
        xsqp_fail("%s: more than %d columns", what, MIXED_MAX_COLUMNS);
        return -1;
      }
      if (comp->num_columns == cap) {
        size_t* grown = (size_t*)realloc(comp->columns, 2 * cap * sizeof(size_t));
        if (grown == NULL) {
          xsqp_fail("out of memory");
          return -1;
        }
        comp->columns = grown;
        cap *= 2;
      }
      comp->columns[comp->num_columns++] = (size_t)c;
      if ((size_t)c > comp->max_column) comp->max_column = (size_t)c;
    }
    i = j + 1;
    if (j + 1 == len) {
      xsqp_fail("%s: bad column list '%.*s' (ends with ',')", what, (int)len, text);
      return -1;
    }
  }
  return 0;
}

/* Parses one component "COLUMNS[:opt=value]..." of kind `kind`. */
static int mixed_component(mixed* self, int kind, const char* value) {
  char what[96];
  component* comp;
  const char* seg;
  const char* colon;
  int seen_sigma = 0, seen_w = 0;
  double sigma = 1.0;
  if (self->num_components == MIXED_MAX_COMPONENTS) {
    xsqp_fail("more than %d components", MIXED_MAX_COMPONENTS);
    return -1;
  }
  comp = &self->components[self->num_components++];
  memset(comp, 0, sizeof *comp);
  comp->kind = kind;
  comp->weight = 1.0;
  snprintf(what, sizeof what, "component %zu (%s)", self->num_components, mixed_kind_name[kind]);

  colon = strchr(value, ':');
  if (mixed_columns(what, value, colon != NULL ? (size_t)(colon - value) : strlen(value), comp) !=
      0)
    return -1;
  seg = colon;
  while (seg != NULL) {
    char opt[XSQP_VALUE_MAX + 1];
    const char* next = strchr(seg + 1, ':');
    const size_t len = next != NULL ? (size_t)(next - seg - 1) : strlen(seg + 1);
    char* eq;
    char label[160];
    memcpy(opt, seg + 1, len);
    opt[len] = '\0';
    eq = strchr(opt, '=');
    if (eq == NULL) {
      xsqp_fail("%s: option '%.64s' is not name=value", what, opt);
      return -1;
    }
    *eq = '\0';
    snprintf(label, sizeof label, "%s: option '%.32s'", what, opt);
    if (strcmp(opt, "w") == 0) {
      if (seen_w++) {
        xsqp_fail("%s: option 'w' is given twice", what);
        return -1;
      }
      if (xsqp_positive(label, eq + 1, &comp->weight) != 0) return -1;
    } else if (strcmp(opt, "sigma") == 0 && kind == MIXED_GAUSSIAN) {
      if (seen_sigma++) {
        xsqp_fail("%s: option 'sigma' is given twice", what);
        return -1;
      }
      if (xsqp_positive(label, eq + 1, &sigma) != 0) return -1;
    } else {
      xsqp_fail("%s: unknown option '%.64s' (known: %s)", what, opt,
                kind == MIXED_GAUSSIAN ? "sigma, w" : "w");
      return -1;
    }
    seg = next;
  }
  comp->c = 1.0 / (2.0 * sigma * sigma);
  if (!isfinite(comp->c)) {
    xsqp_fail("%s: option 'sigma' is too small", what);
    return -1;
  }
  return 0;
}

static void* m_create(const char* params) {
  mixed* self = (mixed*)calloc(1, sizeof(mixed));
  xsqp_item item;
  int rc;
  size_t i;
  if (self == NULL) {
    xsqp_fail("out of memory");
    return NULL;
  }
  while ((rc = xsqp_next(&params, &item)) > 0) {
    int kind;
    if (strcmp(item.key, "gaussian") == 0) {
      kind = MIXED_GAUSSIAN;
    } else if (strcmp(item.key, "match") == 0) {
      kind = MIXED_MATCH;
    } else if (strcmp(item.key, "jaccard") == 0) {
      kind = MIXED_JACCARD;
    } else {
      xsqp_unknown(item.key, "gaussian, match, jaccard");
      mixed_free(self);
      return NULL;
    }
    if (mixed_component(self, kind, item.value) != 0) {
      mixed_free(self);
      return NULL;
    }
  }
  if (rc < 0) {
    mixed_free(self);
    return NULL;
  }
  if (self->num_components == 0) {
    xsqp_fail(
        "no component given: say e.g. \"gaussian=0,1:sigma=0.5:w=2;match=2\" (kinds: gaussian, "
        "match, jaccard)");
    mixed_free(self);
    return NULL;
  }
  self->total_weight = 0.0;
  for (i = 0; i < self->num_components; ++i) {
    self->total_weight += self->components[i].weight;
    if (self->components[i].max_column > self->max_column)
      self->max_column = self->components[i].max_column;
  }
  if (!isfinite(self->total_weight)) {
    xsqp_fail("the weights sum to infinity");
    mixed_free(self);
    return NULL;
  }
  return self;
}

static void m_destroy(void* instance) {
  mixed_free((mixed*)instance);
}

static double column(const xsq_pair* p, size_t c) {
  return c < p->state_len ? p->state[c] : p->action[c - p->state_len];
}

static double m_one(const mixed* self, const xsq_pair* p, const xsq_pair* q) {
  double sum = 0.0;
  size_t i, k;
  for (i = 0; i < self->num_components; ++i) {
    const component* comp = &self->components[i];
    double f;
    if (comp->kind == MIXED_GAUSSIAN) {
      double d2 = 0.0;
      for (k = 0; k < comp->num_columns; ++k) {
        const double d = column(p, comp->columns[k]) - column(q, comp->columns[k]);
        d2 += d * d;
      }
      f = exp(-comp->c * d2);
    } else if (comp->kind == MIXED_MATCH) {
      f = 1.0;
      for (k = 0; k < comp->num_columns; ++k) {
        if (column(p, comp->columns[k]) != column(q, comp->columns[k])) {
          f = 0.0;
          break;
        }
      }
    } else {
      size_t inter = 0, uni = 0;
      for (k = 0; k < comp->num_columns; ++k) {
        const int a = column(p, comp->columns[k]) != 0.0;
        const int b = column(q, comp->columns[k]) != 0.0;
        inter += (size_t)(a & b);
        uni += (size_t)(a | b);
      }
      f = uni == 0 ? 1.0 : (double)inter / (double)uni;
    }
    sum += comp->weight * f;
  }
  /* Dividing by the sum of the weights taken in the same order makes f(p, p) exactly 1. */
  return sum / self->total_weight;
}

static int m_evaluate(const void* instance, const xsq_pair* p, const xsq_pair* batch, size_t n,
                      double* out) {
  const mixed* self = (const mixed*)instance;
  const size_t columns = p->state_len + p->action_len;
  size_t i;
  if (self->max_column >= columns) {
    xsqp_fail("column %zu is used but the pairs have only %zu columns (%zu state + %zu action)",
              self->max_column, columns, p->state_len, p->action_len);
    return -1;
  }
  if (xsqp_same_lengths(p, batch, n) != 0) return -1;
  for (i = 0; i < n; ++i) out[i] = m_one(self, p, &batch[i]);
  return 0;
}

static const xsq_similarity_plugin descriptor = {
    XSQ_PLUGIN_ABI_VERSION,
    sizeof(xsq_similarity_plugin),
    "mixed",
    "weighted sum of gaussian / match / jaccard components over columns, e.g. "
    "gaussian=0,1:sigma=0.5:w=2;match=2",
    "1.0.0",
    m_create,
    m_destroy,
    m_evaluate,
    NULL, /* no radius bound */
    NULL, /* no Jaccard bound */
};

XSQP_SINGLE_ENTRY(descriptor)
