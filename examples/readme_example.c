/* The worked example of docs/getting-started/first-c-program.md, kept compiling. */
#include <stdio.h>
#include "xsq/xsq.h"

static int on_eval(void* user, int64_t step, double mean_return) {
  (void)user;
  printf("%lld %.2f\n", (long long)step, mean_return);
  return 0; /* non-zero stops training */
}

int main(void) {
  xsq_env* env = NULL;
  xsq_agent* agent = NULL;
  xsq_config* cfg = NULL;
  double greedy = 0.0;
  if (xsq_config_create(&cfg) != XSQ_OK ||
      xsq_config_set_i64(cfg, "env.grid.scenario", 2) != XSQ_OK ||
      xsq_config_set_i64(cfg, "env.grid.actions", 4) != XSQ_OK ||
      xsq_config_set_f64(cfg, "alpha", 0.2) != XSQ_OK ||
      xsq_env_create("grid", cfg, &env) != XSQ_OK ||
      xsq_agent_create("q", env, cfg, &agent) != XSQ_OK ||
      xsq_agent_train(agent, env, NULL, on_eval, NULL) != XSQ_OK ||
      xsq_agent_evaluate(agent, env, 21, 0, &greedy) != XSQ_OK) {
    fprintf(stderr, "libxsq: %s\n", xsq_last_error());
  } else {
    printf("greedy return %.2f\n", greedy);
  }
  xsq_agent_destroy(agent);
  xsq_env_destroy(env);
  xsq_config_destroy(cfg);
  return 0;
}
