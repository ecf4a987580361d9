/* Uses the custom plugin through libxsq: scans XSQ_PLUGIN_PATH, lists what it found, creates the
 * "manhattan" similarity, evaluates pairs in one batch call, asks for its radius bound and runs the
 * contract check on the features of built-in scenario 1, then trains an XSQ-Learning agent that
 * uses it (config key similarity=manhattan).
 *
 *   XSQ_PLUGIN_PATH=<folder of libxsq_manhattan.so> ./custom_plugin_demo
 *
 * Exits 0 when everything worked, 1 otherwise (with libxsq's message). */
#include <stdio.h>

#include "xsq/xsq.h"

static int failed(const char* what, xsq_status status) {
  fprintf(stderr, "custom_plugin_demo: %s: %s (%s)\n", what, xsq_last_error(),
          xsq_status_string(status));
  return 1;
}

int main(void) {
  xsq_registry* registry = NULL;
  xsq_similarity* sim = NULL;
  xsq_env* env = NULL;
  xsq_status st;
  int32_t added = 0, n = 0, i, has_radius = 0;
  double radius = 0.0;
  int rc = 1;

  /* A registry of our own, scanned from XSQ_PLUGIN_PATH (xsq_registry_default would give the
   * process-wide one that agents use). */
  if ((st = xsq_registry_create(&registry)) != XSQ_OK) return failed("registry", st);
  if ((st = xsq_registry_scan(registry, &added)) != XSQ_OK) {
    rc = failed("scan", st);
    goto done;
  }
  xsq_registry_num_loaded(registry, &n);
  printf("%d similarity function(s) found:\n", (int)n);
  for (i = 0; i < n; ++i) {
    const char *name, *description, *version, *path;
    xsq_registry_loaded(registry, i, &name, &description, &version, &path);
    printf("  %-18s %-8s %s\n  %-18s %s\n", name, version, path, "", description);
  }
  xsq_registry_num_refused(registry, &n);
  for (i = 0; i < n; ++i) {
    const char* message;
    xsq_registry_refused(registry, i, NULL, NULL, &message);
    printf("  refused: %s\n", message);
  }

  /* An instance with its parameter text; a bad parameter would fail here with its name. */
  if ((st = xsq_similarity_create(registry, "manhattan", "scale=2", &sim)) != XSQ_OK) {
    rc = failed("create manhattan", st);
    goto done;
  }

  {
    /* p = (state (0, 0), action (1, 0)) against three pairs, in one call. */
    const double s0[2] = {0.0, 0.0}, s1[2] = {1.0, 1.0}, s2[2] = {0.5, 0.0};
    const double a0[2] = {1.0, 0.0}, a1[2] = {0.0, 1.0};
    const xsq_pair p = {s0, 2, a0, 2};
    const xsq_pair batch[3] = {{s0, 2, a0, 2}, {s1, 2, a0, 2}, {s2, 2, a1, 2}};
    double f[3];
    if ((st = xsq_similarity_evaluate(sim, &p, batch, 3, f)) != XSQ_OK) {
      rc = failed("evaluate", st);
      goto done;
    }
    printf("manhattan(scale=2): f(p,p) = %.4f, f(p,q1) = %.4f, f(p,q2) = %.4f\n", f[0], f[1], f[2]);
    if (f[0] != 1.0 || f[1] != 0.5) {
      fprintf(stderr, "custom_plugin_demo: unexpected values\n");
      goto done;
    }
  }
  if ((st = xsq_similarity_radius(sim, 0.8, &has_radius, &radius)) != XSQ_OK) {
    rc = failed("radius", st);
    goto done;
  }
  printf("manhattan: radius bound R(0.8) = %.4f (%s)\n", radius, has_radius ? "declared" : "none");

  /* The contract check on scenario 1's features: f(p,p) = 1, symmetry, range, determinism. */
  /* Scenario 1 is the grid world with its defaults: the built-in map at cell size 1. */
  if ((st = xsq_env_create("grid", NULL, &env)) != XSQ_OK) {
    rc = failed("scenario 1", st);
    goto done;
  }
  if ((st = xsq_similarity_check_env(sim, env, 2000, 0)) != XSQ_OK) {
    rc = failed("check", st);
    goto done;
  }
  printf("manhattan: contract check passed on 2000 pairs of scenario 1\n");

  /* An XSQ-Learning agent that takes the plugin by name through its configuration, resolved in
   * our registry, trained with the in-library loop and evaluated greedily. */
  {
    xsq_config* cfg = NULL;
    xsq_agent* agent = NULL;
    double greedy = 0.0, optimum = 0.0;
    int64_t steps = 0;
    if ((st = xsq_config_create(&cfg)) != XSQ_OK ||
        (st = xsq_config_set_str(cfg, "similarity", "manhattan")) != XSQ_OK ||
        (st = xsq_config_set_str(cfg, "similarity.params", "scale=1")) != XSQ_OK ||
        (st = xsq_config_set_i64(cfg, "train.steps", 30000)) != XSQ_OK ||
        (st = xsq_agent_create_with_registry("xsq", env, cfg, registry, &agent)) != XSQ_OK ||
        (st = xsq_agent_train(agent, env, cfg, NULL, NULL)) != XSQ_OK ||
        (st = xsq_agent_steps(agent, &steps)) != XSQ_OK ||
        (st = xsq_agent_evaluate(agent, env, 21, 0, &greedy)) != XSQ_OK ||
        (st = xsq_env_solve(env, 0.99, NULL, 0, &optimum)) != XSQ_OK) {
      rc = failed("xsq agent with manhattan", st);
      xsq_agent_destroy(agent);
      xsq_config_destroy(cfg);
      goto done;
    }
    printf("xsq agent with similarity=manhattan: %lld steps, greedy return %.2f (optimum %.2f)\n",
           (long long)steps, greedy, optimum);
    xsq_agent_destroy(agent);
    xsq_config_destroy(cfg);
    if (steps != 30000) goto done;
  }
  rc = 0;

done:
  xsq_env_destroy(env);
  xsq_similarity_destroy(sim);
  xsq_registry_destroy(registry);
  return rc;
}
