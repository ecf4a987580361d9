/* inverse_distance: the similarity of the paper (Table 2, docs/similarity.md)
 *
 *     f(p, q) = 1 / (||x(s) - x(u)|| + ||m(a) - m(b)|| + 1)
 *
 * with Euclidean norms. Parameters:
 *     parts=both|state|action   which parts are compared (default both): "state" gives
 *                               1 / (||x(s) - x(u)|| + 1), "action" 1 / (||m(a) - m(b)|| + 1)
 *                               (QL-Smooth's norms).
 * Radius bound (when the state part is used): f >= delta implies ||x(s) - x(u)|| <= 1/delta - 1.
 * With parts=action the state distance is not bounded, so there is no radius. */
#include "xsq_plugin_util.h"

typedef struct inverse_distance {
  int parts;
} inverse_distance;

static void* id_create(const char* params) {
  inverse_distance cfg;
  if (xsqp_parse_parts_only(params, &cfg.parts) != 0) return NULL;
  return xsqp_copy(&cfg, sizeof cfg);
}

static int id_evaluate(const void* instance, const xsq_pair* p, const xsq_pair* batch, size_t n,
                       double* out) {
  const inverse_distance* self = (const inverse_distance*)instance;
  const int use_state = self->parts != XSQP_PARTS_ACTION;
  const int use_action = self->parts != XSQP_PARTS_STATE;
  size_t i;
  if (xsqp_same_lengths(p, batch, n) != 0) return -1;
  for (i = 0; i < n; ++i) {
    double d = 0.0;
    if (use_state) d += sqrt(xsqp_sqdist(p->state, batch[i].state, p->state_len));
    if (use_action) d += sqrt(xsqp_sqdist(p->action, batch[i].action, p->action_len));
    out[i] = 1.0 / (d + 1.0);
  }
  return 0;
}

static int id_radius(const void* instance, double delta, double* out_radius) {
  const inverse_distance* self = (const inverse_distance*)instance;
  if (self->parts == XSQP_PARTS_ACTION) return 0;
  /* 1/(ds + da + 1) >= delta  =>  ds <= ds + da <= 1/delta - 1 */
  *out_radius = 1.0 / delta - 1.0;
  return 1;
}

static const xsq_similarity_plugin descriptor = {
    XSQ_PLUGIN_ABI_VERSION,
    sizeof(xsq_similarity_plugin),
    "inverse_distance",
    "1 / (||x(s)-x(u)|| + ||m(a)-m(b)|| + 1), the paper's similarity; parts=both|state|action",
    "1.0.0",
    id_create,
    xsqp_free,
    id_evaluate,
    id_radius,
    NULL, /* no Jaccard bound */
};

XSQP_SINGLE_ENTRY(descriptor)
