/* Trains XSQ-Learning on built-in scenario 3 with the paper's settings (docs/protocol.md) and
 * prints every number exactly: the learning curve (mean greedy test return every 500 steps), the
 * final greedy return and a checksum of the Q-table, each double as its IEEE-754 bits in hex with
 * a readable %.17g beside it in parentheses. The Rust and Go examples (bindings/rust,
 * bindings/go) print the same lines, and ctest checks that the three agree bit for bit.
 *
 *   xsq_train_xsq [seed] [steps]
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xsq/xsq.h"

static void check(xsq_status st) {
  if (st != XSQ_OK) {
    fprintf(stderr, "xsq_train_xsq: %s (%s)\n", xsq_last_error(), xsq_status_string(st));
    exit(1);
  }
}

static uint64_t bits_of(double x) {
  uint64_t bits = 0;
  memcpy(&bits, &x, sizeof bits);
  return bits;
}

static int print_point(void* user, int64_t step, double mean_return) {
  (void)user;
  printf("eval %" PRId64 " %016" PRIx64 " (%.17g)\n", step, bits_of(mean_return), mean_return);
  return 0; /* go on */
}

/* FNV-1a 64 over the Q-values' bits, each value's 8 bytes least significant first. */
static uint64_t fnv1a64(const double* values, size_t n) {
  uint64_t h = 0xcbf29ce484222325u;
  for (size_t i = 0; i < n; ++i) {
    const uint64_t bits = bits_of(values[i]);
    for (int byte = 0; byte < 8; ++byte) {
      h ^= (bits >> (8 * byte)) & 0xffu;
      h *= 0x100000001b3u;
    }
  }
  return h;
}

int main(int argc, char** argv) {
  const uint64_t seed = argc > 1 ? strtoull(argv[1], NULL, 10) : 0;
  const int64_t steps = argc > 2 ? strtoll(argv[2], NULL, 10) : 80000;

  xsq_env* env = NULL;
  xsq_config* world = NULL; /* scenario 3: the grid world with env.grid.scenario = 3 */
  check(xsq_config_create(&world));
  check(xsq_config_set_i64(world, "env.grid.scenario", 3));
  check(xsq_env_create("grid", world, &env));
  xsq_config_destroy(world);
  xsq_agent* agent = NULL;
  check(xsq_agent_create("xsq", env, NULL, &agent)); /* defaults: the paper's XSQ settings */
  xsq_config* options = NULL;
  check(xsq_config_create(&options));
  check(xsq_config_set_i64(options, "train.steps", steps));
  check(xsq_config_set_i64(options, "train.seed", (int64_t)seed));

  int32_t states = 0, actions = 0;
  check(xsq_env_num_states(env, &states));
  check(xsq_env_num_actions(env, &actions));
  printf("xsq on scenario 3: %d states, %d actions, seed %" PRIu64 ", %" PRId64 " steps\n",
         (int)states, (int)actions, seed, steps);
  check(xsq_agent_train(agent, env, options, print_point, NULL));

  double greedy = 0.0;
  check(xsq_agent_evaluate(agent, env, 21, seed, &greedy));
  printf("greedy %016" PRIx64 " (%.17g)\n", bits_of(greedy), greedy);
  size_t n = 0;
  check(xsq_agent_get_q(agent, NULL, 0, &n));
  double* q = malloc(n * sizeof *q);
  if (q == NULL) {
    fprintf(stderr, "xsq_train_xsq: out of memory\n");
    return 1;
  }
  check(xsq_agent_get_q(agent, q, n, NULL));
  printf("q %zu values, fnv1a64 %016" PRIx64 "\n", n, fnv1a64(q, n));

  free(q);
  xsq_config_destroy(options);
  xsq_agent_destroy(agent);
  xsq_env_destroy(env);
  return 0;
}
