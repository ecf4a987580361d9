/* The exact model through the C ABI (xsq_env_has_model, xsq_env_is_terminal,
 * xsq_env_start_distribution, xsq_env_outcomes), the finite-horizon optimum
 * (xsq_env_finite_horizon_value) and undiscounted value iteration (xsq_env_solve with gamma 1),
 * against hand-computed values of Gymnasium's toy-text tasks, and every error path. */
#include <math.h>
#include <stdlib.h>

#include "capi_check.h"

static xsq_env* create(const char* name, const char* key, const char* value) {
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  if (key != NULL) CHECK_OK(xsq_config_set_str(c, key, value));
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create(name, c, &e));
  xsq_config_destroy(c);
  return e;
}

static xsq_env* mdp(const char* text) {
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_mdp_string(text, NULL, &e));
  return e;
}

/* FrozenLake 4x4 (slippery): from state 0 (top-left), LEFT (0) is UP, LEFT, DOWN each with 1/3
 * (Gymnasium's order (a - 1) mod 4, a, (a + 1) mod 4): 0, 0, 4, reward 0, none terminating. From
 * state 14 RIGHT (2) is DOWN (into the wall: 14), RIGHT (the goal 15: reward 1, terminating), UP
 * (10). */
static void test_frozenlake_outcomes(void** state) {
  (void)state;
  xsq_env* e = create("frozenlake", NULL, NULL);
  int32_t has = -1;
  CHECK_OK(xsq_env_has_model(e, &has));
  assert_int_equal(has, 1);
  size_t n = 99;
  CHECK_OK(xsq_env_outcomes(e, 0, 0, NULL, NULL, NULL, NULL, 0, &n));
  assert_int_equal(n, 3);
  int32_t next[3], term[3];
  double p[3], r[3];
  CHECK_OK(xsq_env_outcomes(e, 0, 0, next, p, r, term, 3, &n));
  const int32_t want_next[3] = {0, 0, 4};
  for (int i = 0; i < 3; ++i) {
    assert_int_equal(next[i], want_next[i]);
    assert_true(p[i] == 1.0 / 3.0);
    assert_true(r[i] == 0.0);
    assert_int_equal(term[i], 0);
  }
  /* Some arrays only. */
  double only_r[3] = {7, 7, 7};
  CHECK_OK(xsq_env_outcomes(e, 14, 2, NULL, NULL, only_r, NULL, 3, NULL));
  CHECK_OK(xsq_env_outcomes(e, 14, 2, next, p, NULL, term, 3, &n));
  assert_int_equal(n, 3);
  assert_int_equal(next[0], 14);
  assert_int_equal(next[1], 15);
  assert_int_equal(next[2], 10);
  assert_true(only_r[0] == 0.0 && only_r[1] == 1.0 && only_r[2] == 0.0);
  assert_int_equal(term[0], 0);
  assert_int_equal(term[1], 1);
  assert_int_equal(term[2], 0);
  /* Holes (5, 7, 11, 12) and the goal (15) are terminal. */
  for (int32_t s = 0; s < 16; ++s) {
    int32_t t = -1;
    CHECK_OK(xsq_env_is_terminal(e, s, &t));
    assert_int_equal(t, (s == 5 || s == 7 || s == 11 || s == 12 || s == 15) ? 1 : 0);
  }
  int32_t st = -1;
  double sp = 0.0;
  CHECK_OK(xsq_env_start_distribution(e, NULL, NULL, 0, &n));
  assert_int_equal(n, 1);
  CHECK_OK(xsq_env_start_distribution(e, &st, &sp, 1, &n));
  assert_int_equal(st, 0);
  assert_true(sp == 1.0);
  xsq_env_destroy(e);
}

/* Taxi: 300 start states (passenger at one of the 4 locations, destination another, taxi in any
 * of the 25 cells), each 1/300; deterministic outcomes. */
static void test_taxi_start_distribution(void** state) {
  (void)state;
  xsq_env* e = create("taxi", NULL, NULL);
  size_t n = 0;
  CHECK_OK(xsq_env_start_distribution(e, NULL, NULL, 0, &n));
  assert_int_equal(n, 300);
  int32_t* s = malloc(n * sizeof(int32_t));
  double* p = malloc(n * sizeof(double));
  assert_non_null(s);
  assert_non_null(p);
  CHECK_OK(xsq_env_start_distribution(e, s, p, n, &n));
  double total = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const int32_t dest = s[i] % 4, pass = (s[i] / 4) % 5;
    assert_true(pass < 4 && pass != dest);
    assert_true(p[i] == 1.0 / 300.0);
    total += p[i];
  }
  assert_true(fabs(total - 1.0) < 1e-12);
  free(s);
  free(p);
  /* Taxi at (0, 0), passenger at R (0), destination G (1): state ((0 * 5 + 0) * 5 + 0) * 4 + 1 =
   * 1; pickup (4) puts the passenger in the taxi (index 4): state 17, reward -1. */
  int32_t next = -1, term = -1;
  double prob = 0.0, r = 0.0;
  CHECK_OK(xsq_env_outcomes(e, 1, 4, &next, &prob, &r, &term, 1, &n));
  assert_int_equal(n, 1);
  assert_int_equal(next, 17);
  assert_true(prob == 1.0 && r == -1.0);
  assert_int_equal(term, 0);
  xsq_env_destroy(e);
}

/* The runner's optima (docs/reference/environments.md): FrozenLake 4x4 0.7442 within 100 steps, 8x8
 * 0.9132 within 200; a deterministic lake reaches the goal in 6 (4x4) and 14 (8x8) steps, not
 * fewer. */
static void test_finite_horizon_value(void** state) {
  (void)state;
  xsq_env* small = create("frozenlake", NULL, NULL);
  xsq_env* big = create("frozenlake", "env.frozenlake.map", "8x8");
  double v = -1.0;
  CHECK_OK(xsq_env_finite_horizon_value(small, 100, &v));
  assert_true(fabs(v - 0.7442) < 5e-5);
  CHECK_OK(xsq_env_finite_horizon_value(big, 200, &v));
  assert_true(fabs(v - 0.9132) < 5e-5);
  CHECK_OK(xsq_env_finite_horizon_value(small, 0, &v));
  assert_true(v == 0.0);
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_bool(c, "env.frozenlake.slippery", 0));
  xsq_env* dry = NULL;
  CHECK_OK(xsq_env_create("frozenlake", c, &dry));
  CHECK_OK(xsq_env_finite_horizon_value(dry, 6, &v));
  assert_true(v == 1.0);
  CHECK_OK(xsq_env_finite_horizon_value(dry, 5, &v));
  assert_true(v == 0.0);
  /* Errors: a negative horizon, NULL out, no model. */
  v = 3.0;
  CHECK_ERR(xsq_env_finite_horizon_value(small, -1, &v), XSQ_ERR_OUT_OF_RANGE,
            "xsq_env_finite_horizon_value", "horizon", "-1");
  assert_true(v == 3.0);
  CHECK_ERR(xsq_env_finite_horizon_value(small, 10, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  xsq_env* car = create("mountaincar", NULL, NULL);
  CHECK_ERR(xsq_env_finite_horizon_value(car, 10, &v), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_env_finite_horizon_value", "no exact model");
  xsq_env_destroy(car);
  xsq_env_destroy(dry);
  xsq_config_destroy(c);
  xsq_env_destroy(small);
  xsq_env_destroy(big);
}

/* gamma = 1 on the proper built-ins: CliffWalking -13, Taxi 7.93 (2379 / 300), the grid world's
 * scenario 1 94; FrozenLake's Q* at gamma 1 is the chance of ever reaching the goal. */
static void test_solve_undiscounted(void** state) {
  (void)state;
  double ret = 0.0;
  xsq_env* cliff = create("cliffwalking", NULL, NULL);
  CHECK_OK(xsq_env_solve(cliff, 1.0, NULL, 0, &ret));
  assert_true(ret == -13.0);
  xsq_env_destroy(cliff);
  xsq_env* taxi = create("taxi", NULL, NULL);
  CHECK_OK(xsq_env_solve(taxi, 1.0, NULL, 0, &ret));
  assert_true(fabs(ret - 2379.0 / 300.0) < 1e-9);
  xsq_env_destroy(taxi);
  xsq_env* grid = create("grid", "env.grid.features", "unit");
  CHECK_OK(xsq_env_solve(grid, 1.0, NULL, 0, &ret));
  assert_true(ret == 94.0);
  xsq_env_destroy(grid);
  xsq_env* lake = create("frozenlake", NULL, NULL);
  double q[16 * 4];
  CHECK_OK(xsq_env_solve(lake, 1.0, q, 64, &ret));
  /* From state 14, RIGHT: 1/3 goal, 1/3 back to 14, 1/3 to 10; the values are probabilities. */
  for (int i = 0; i < 64; ++i) assert_true(q[i] >= 0.0 && q[i] <= 1.0 + 1e-12);
  assert_true(q[14 * 4 + 2] > 0.9);
  assert_true(ret > 0.7 && ret <= 1.0);
  xsq_env_destroy(lake);
}

/* Improper problems at gamma 1: a loop that pays +1 for ever, and a state that can never end
 * its episode but pays -1. Both are refused before iterating, naming the state; gamma < 1 works. */
static void test_solve_improper(void** state) {
  (void)state;
  xsq_env* loop =
      mdp("xsq-mdp 1\nstates 2 0\nactions 2 0\nmax_steps 10\nterminal 1\nstart 0 1\n"
          "t 0 0 1 0 1 0\nt 0 1 1 1 0 1\n");
  double ret = 0.0;
  CHECK_ERR(xsq_env_solve(loop, 1.0, NULL, 0, &ret), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_solve",
            "gamma = 1 needs a proper problem", "state 0, action 0", "reward 1");
  CHECK_OK(xsq_env_solve(loop, 0.5, NULL, 0, &ret));
  assert_true(ret == 10.0); /* the greedy policy loops: 10 steps of +1 */
  xsq_env_destroy(loop);
  xsq_env* stuck =
      mdp("xsq-mdp 1\nstates 3 0\nactions 1 0\nmax_steps 10\nterminal 2\nstart 0 1\n"
          "t 0 0 0.5 1 0 0 0.5 2 0 1\nt 1 0 1 1 -1 0\n");
  CHECK_ERR(xsq_env_solve(stuck, 1.0, NULL, 0, &ret), XSQ_ERR_INVALID_ARGUMENT,
            "gamma = 1 needs a proper problem", "from state 1", "no policy ever ends");
  xsq_env_destroy(stuck);
  /* A zero-reward loop is proper: values stay finite (here 5 for taking the exit). */
  xsq_env* idle =
      mdp("xsq-mdp 1\nstates 2 0\nactions 2 0\nmax_steps 10\nterminal 1\nstart 0 1\n"
          "t 0 0 1 0 0 0\nt 0 1 1 1 5 1\n");
  double q[4];
  CHECK_OK(xsq_env_solve(idle, 1.0, q, 4, &ret));
  assert_true(q[0] == 5.0 && q[1] == 5.0);
  xsq_env_destroy(idle);
}

static void test_model_errors(void** state) {
  (void)state;
  xsq_env* e = create("frozenlake", NULL, NULL);
  int32_t next[3], t = 7;
  double p[3];
  size_t n = 0;
  CHECK_ERR(xsq_env_outcomes(e, 16, 0, next, p, NULL, NULL, 3, &n), XSQ_ERR_OUT_OF_RANGE,
            "xsq_env_outcomes", "state", "16");
  CHECK_ERR(xsq_env_outcomes(e, -1, 0, next, p, NULL, NULL, 3, &n), XSQ_ERR_OUT_OF_RANGE,
            "xsq_env_outcomes", "state", "-1");
  CHECK_ERR(xsq_env_outcomes(e, 0, 4, next, p, NULL, NULL, 3, &n), XSQ_ERR_OUT_OF_RANGE,
            "xsq_env_outcomes", "action", "4");
  n = 0;
  CHECK_ERR(xsq_env_outcomes(e, 0, 0, next, p, NULL, NULL, 2, &n), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_outcomes", "len is 2", "3 entries");
  assert_int_equal(n, 3);
  CHECK_ERR(xsq_env_outcomes(NULL, 0, 0, next, p, NULL, NULL, 3, &n), XSQ_ERR_NULL_ARGUMENT,
            "'env'");
  CHECK_ERR(xsq_env_is_terminal(e, 16, &t), XSQ_ERR_OUT_OF_RANGE, "xsq_env_is_terminal", "state");
  CHECK_ERR(xsq_env_is_terminal(e, 0, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  assert_int_equal(t, 7);
  int32_t s0[1];
  CHECK_ERR(xsq_env_start_distribution(e, s0, NULL, 0, &n), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_start_distribution", "len is 0");
  CHECK_ERR(xsq_env_has_model(NULL, &t), XSQ_ERR_NULL_ARGUMENT, "'env'");
  CHECK_ERR(xsq_env_has_model(e, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  xsq_env_destroy(e);
  /* No model: classic control. */
  xsq_env* car = create("cartpole", NULL, NULL);
  CHECK_OK(xsq_env_has_model(car, &t));
  assert_int_equal(t, 0);
  CHECK_ERR(xsq_env_outcomes(car, 0, 0, next, p, NULL, NULL, 3, &n), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_env_outcomes", "no exact model");
  CHECK_ERR(xsq_env_is_terminal(car, 0, &t), XSQ_ERR_INVALID_ARGUMENT, "no exact model");
  CHECK_ERR(xsq_env_start_distribution(car, NULL, NULL, 0, &n), XSQ_ERR_INVALID_ARGUMENT,
            "no exact model");
  xsq_env_destroy(car);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_frozenlake_outcomes),  cmocka_unit_test(test_taxi_start_distribution),
      cmocka_unit_test(test_finite_horizon_value), cmocka_unit_test(test_solve_undiscounted),
      cmocka_unit_test(test_solve_improper),       cmocka_unit_test(test_model_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
