/* jaccard: the Jaccard index of the pairs' sets of non-zero features (docs/similarity.md)
 *
 *     f(p, q) = |P n Q| / |P u Q|,   P = { i : feature i of p is non-zero }
 *
 * where the features of a pair are its state features followed by its action features (state
 * feature i and action feature i are distinct elements). Two empty sets give 1. The pairs may have
 * different numbers of features (missing ones count as zero). Parameters:
 *     parts=both|state|action   which features make up the set (default both)
 * No radius bound: the similarity does not bound the Euclidean distance of the states. With
 * parts=state it is the Jaccard index of the states' non-zero sets, so it declares the Jaccard
 * bound J(delta) = delta (plugin ABI 1.1), with which neighbours.index = lsh finds candidates by
 * MinHash; with both or action it declares none (the action features can make f large between
 * states with disjoint sets). */
#include "xsq_plugin_util.h"

typedef struct jaccard {
  int parts;
} jaccard;

static void* j_create(const char* params) {
  jaccard cfg;
  if (xsqp_parse_parts_only(params, &cfg.parts) != 0) return NULL;
  return xsqp_copy(&cfg, sizeof cfg);
}

/* Adds the intersection and union counts of the non-zero sets of a[0..na) and b[0..nb). */
static void j_count(const double* a, size_t na, const double* b, size_t nb, size_t* inter,
                    size_t* uni) {
  const size_t n = na > nb ? na : nb;
  size_t i;
  for (i = 0; i < n; ++i) {
    const int in_a = i < na && a[i] != 0.0;
    const int in_b = i < nb && b[i] != 0.0;
    *inter += (size_t)(in_a & in_b);
    *uni += (size_t)(in_a | in_b);
  }
}

static int j_evaluate(const void* instance, const xsq_pair* p, const xsq_pair* batch, size_t n,
                      double* out) {
  const jaccard* self = (const jaccard*)instance;
  size_t i;
  for (i = 0; i < n; ++i) {
    size_t inter = 0, uni = 0;
    if (self->parts != XSQP_PARTS_ACTION)
      j_count(p->state, p->state_len, batch[i].state, batch[i].state_len, &inter, &uni);
    if (self->parts != XSQP_PARTS_STATE)
      j_count(p->action, p->action_len, batch[i].action, batch[i].action_len, &inter, &uni);
    out[i] = uni == 0 ? 1.0 : (double)inter / (double)uni;
  }
  return 0;
}

static int j_jaccard_bound(const void* instance, double delta, double* out) {
  if (((const jaccard*)instance)->parts != XSQP_PARTS_STATE) return 0;
  *out = delta;
  return 1;
}

static const xsq_similarity_plugin descriptor = {
    XSQ_PLUGIN_ABI_VERSION,
    sizeof(xsq_similarity_plugin),
    "jaccard",
    "|P n Q| / |P u Q| over the sets of non-zero features (state then action); parts=both|state|"
    "action",
    "1.1.0",
    j_create,
    xsqp_free,
    j_evaluate,
    NULL, /* no radius bound */
    j_jaccard_bound,
};

XSQP_SINGLE_ENTRY(descriptor)
