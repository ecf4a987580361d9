/* Trains Q-learning on built-in scenario 1 with the paper's settings (docs/protocol.md), prints
 * the learning curve (mean greedy test return every 500 steps) and the final greedy return next to
 * the optimum from value iteration.
 *
 *   xsq_train_q [scenario] [seed] [steps]
 */
#include <stdio.h>
#include <stdlib.h>

#include "xsq/xsq.h"

static int check(xsq_status st) {
  if (st != XSQ_OK) {
    fprintf(stderr, "xsq_train_q: %s (%s)\n", xsq_last_error(), xsq_status_string(st));
    exit(1);
  }
  return 0;
}

static int print_point(void* user, int64_t step, double mean_return) {
  (void)user;
  printf("%8lld  %8.2f\n", (long long)step, mean_return);
  return 0; /* go on */
}

int main(int argc, char** argv) {
  const int scenario = argc > 1 ? atoi(argv[1]) : 1;
  const long long seed = argc > 2 ? atoll(argv[2]) : 0;
  const long long steps = argc > 3 ? atoll(argv[3]) : 80000;
  if (xsq_abi_version() != XSQ_ABI_VERSION) {
    fprintf(stderr, "libxsq ABI %d loaded, headers are ABI %d\n", (int)xsq_abi_version(),
            XSQ_ABI_VERSION);
    return 1;
  }

  xsq_env* env = NULL;
  xsq_config* world = NULL; /* scenario k: the grid world with env.grid.scenario = k */
  check(xsq_config_create(&world));
  check(xsq_config_set_i64(world, "env.grid.scenario", scenario));
  check(xsq_env_create("grid", world, &env));
  xsq_config_destroy(world);
  xsq_agent* agent = NULL;
  check(xsq_agent_create("q", env, NULL, &agent)); /* defaults: alpha 0.1, gamma 0.99, ... */

  xsq_config* options = NULL;
  check(xsq_config_create(&options));
  check(xsq_config_set_i64(options, "train.steps", steps));
  check(xsq_config_set_i64(options, "train.seed", seed));

  int32_t states = 0, actions = 0;
  check(xsq_env_num_states(env, &states));
  check(xsq_env_num_actions(env, &actions));
  printf("libxsq %s: Q-learning on scenario %d (%d states, %d actions), seed %lld\n",
         xsq_version_string(), scenario, (int)states, (int)actions, seed);
  printf("%8s  %8s\n", "step", "return");
  check(xsq_agent_train(agent, env, options, print_point, NULL));

  double greedy = 0.0, optimum = 0.0;
  check(xsq_agent_evaluate(agent, env, 21, (uint64_t)seed, &greedy));
  check(xsq_env_solve(env, 0.99, NULL, 0, &optimum));
  printf("greedy return %.2f, optimal return %.2f (value iteration)\n", greedy, optimum);

  xsq_config_destroy(options);
  xsq_agent_destroy(agent);
  xsq_env_destroy(env);
  return 0;
}
