/* gaussian: a Gaussian kernel on the state and action parts (docs/similarity.md)
 *
 *     f(p, q) = exp(-(||x(s) - x(u)||^2 / (2 sigma_s^2) + ||m(a) - m(b)||^2 / (2 sigma_a^2)))
 *
 * Parameters (numbers > 0, default 1):
 *     sigma_s   bandwidth of the state part
 *     sigma_a   bandwidth of the action part
 * Radius bound: f >= delta implies ||x(s) - x(u)|| <= sigma_s * sqrt(-2 ln delta). */
#include "xsq_plugin_util.h"

typedef struct gaussian {
  double sigma_s, sigma_a;
  double cs, ca; /* 1 / (2 sigma^2) */
} gaussian;

static void* g_create(const char* params) {
  gaussian cfg = {1.0, 1.0, 0.0, 0.0};
  int seen_s = 0, seen_a = 0;
  xsqp_item item;
  int rc;
  while ((rc = xsqp_next(&params, &item)) > 0) {
    if (strcmp(item.key, "sigma_s") == 0) {
      if (seen_s++) return xsqp_repeated(item.key), NULL;
      if (xsqp_positive("parameter 'sigma_s'", item.value, &cfg.sigma_s) != 0) return NULL;
    } else if (strcmp(item.key, "sigma_a") == 0) {
      if (seen_a++) return xsqp_repeated(item.key), NULL;
      if (xsqp_positive("parameter 'sigma_a'", item.value, &cfg.sigma_a) != 0) return NULL;
    } else {
      return xsqp_unknown(item.key, "sigma_s, sigma_a"), NULL;
    }
  }
  if (rc < 0) return NULL;
  cfg.cs = 1.0 / (2.0 * cfg.sigma_s * cfg.sigma_s);
  cfg.ca = 1.0 / (2.0 * cfg.sigma_a * cfg.sigma_a);
  if (!isfinite(cfg.cs) || !isfinite(cfg.ca)) {
    xsqp_fail(
        "parameters 'sigma_s' and 'sigma_a' must be large enough that 1/(2 sigma^2) is finite");
    return NULL;
  }
  return xsqp_copy(&cfg, sizeof cfg);
}

static int g_evaluate(const void* instance, const xsq_pair* p, const xsq_pair* batch, size_t n,
                      double* out) {
  const gaussian* self = (const gaussian*)instance;
  size_t i;
  if (xsqp_same_lengths(p, batch, n) != 0) return -1;
  for (i = 0; i < n; ++i) {
    const double e = self->cs * xsqp_sqdist(p->state, batch[i].state, p->state_len) +
                     self->ca * xsqp_sqdist(p->action, batch[i].action, p->action_len);
    out[i] = exp(-e);
  }
  return 0;
}

static int g_radius(const void* instance, double delta, double* out_radius) {
  const gaussian* self = (const gaussian*)instance;
  /* exp(-(ds^2 cs + da^2 ca)) >= delta  =>  ds^2 / (2 sigma_s^2) <= -ln delta */
  double r = self->sigma_s * sqrt(-2.0 * log(delta));
  *out_radius = r > 0.0 ? r : 0.0; /* -0.0 at delta = 1 */
  return 1;
}

static const xsq_similarity_plugin descriptor = {
    XSQ_PLUGIN_ABI_VERSION,
    sizeof(xsq_similarity_plugin),
    "gaussian",
    "exp(-(||x(s)-x(u)||^2/(2 sigma_s^2) + ||m(a)-m(b)||^2/(2 sigma_a^2))); sigma_s, sigma_a",
    "1.0.0",
    g_create,
    xsqp_free,
    g_evaluate,
    g_radius,
    NULL, /* no Jaccard bound */
};

XSQP_SINGLE_ENTRY(descriptor)
