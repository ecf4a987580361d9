/* Errors of the C ABI: every entry point of config.h, env.h and agent.h with each NULL pointer and
 * with invalid arguments returns its status, and xsq_last_error() names the function and the
 * argument or key at fault; destroy(NULL) is a no-op; a successful call clears the last error;
 * out-pointers are left alone on failure; xsq_status_string covers every code. */
/* This suite calls xsq_env_create_scenario (a fixture, or the function under test) and other
 * deprecated constructors, which are kept and must keep working: their warnings are silenced
 * here only. */
#define XSQ_NO_DEPRECATION_WARNINGS
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "capi_check.h"
#include "xsq/xsq.h"

/* ---------------------------------------------------------------------------------------------
 * Helpers */

/* Fails the test unless `got` is `want` and every string of the NULL-terminated `needles` occurs
 * in xsq_last_error(). */

/* A NULL argument: XSQ_ERR_NULL_ARGUMENT naming the function and 'argument'. */
#define CHECK_NULL(call, function, argument) \
  CHECK_ERR(call, XSQ_ERR_NULL_ARGUMENT, function, "'" argument "'")
/* Success, and the last error cleared. */

/* A user MDP of 3 states in a ring, 2 actions, for the calls that need a callback environment. */
static int ring_reset(void* user, uint64_t random, int32_t* out_state) {
  (void)user;
  (void)random;
  *out_state = 0;
  return 0;
}

static int ring_step(void* user, int32_t state, int32_t action, uint64_t random,
                     int32_t* out_next_state, double* out_reward, int32_t* out_terminated) {
  (void)user;
  (void)random;
  *out_next_state = (state + 1 + action) % 3;
  *out_reward = -1.0;
  *out_terminated = 0;
  return 0;
}

static const double ring_xs[3] = {0.0, 0.5, 1.0};
static const double ring_ms[2] = {1.0, 2.0};

typedef struct fixture {
  xsq_config* config;
  xsq_env* grid;    /* scenario 1: 39 states, 8 actions */
  xsq_env* ring;    /* callback environment, max_steps 10 */
  xsq_env* loop;    /* callback environment, max_steps 0 (never truncated) */
  xsq_agent* agent; /* "q" on grid */
} fixture;

static int setup(void** state) {
  static fixture f;
  memset(&f, 0, sizeof f);
  if (xsq_config_create(&f.config) != XSQ_OK) return -1;
  if (xsq_env_create_scenario(1, NULL, &f.grid) != XSQ_OK) return -1;
  if (xsq_env_create_callbacks(3, 2, ring_xs, 1, ring_ms, 1, 10, ring_reset, ring_step, NULL,
                               &f.ring) != XSQ_OK)
    return -1;
  if (xsq_env_create_callbacks(3, 2, ring_xs, 1, ring_ms, 1, 0, ring_reset, ring_step, NULL,
                               &f.loop) != XSQ_OK)
    return -1;
  if (xsq_agent_create("q", f.grid, NULL, &f.agent) != XSQ_OK) return -1;
  *state = &f;
  return 0;
}

static int teardown(void** state) {
  fixture* f = *state;
  xsq_agent_destroy(f->agent);
  xsq_env_destroy(f->loop);
  xsq_env_destroy(f->ring);
  xsq_env_destroy(f->grid);
  xsq_config_destroy(f->config);
  return 0;
}

/* ---------------------------------------------------------------------------------------------
 * NULL arguments */

static void test_null_config(void** state) {
  fixture* f = *state;
  xsq_config* c = f->config;
  double d = 0.0;
  int64_t i = 0;
  int32_t b = 0;
  char buf[32];
  size_t len = 0;

  CHECK_NULL(xsq_config_create(NULL), "xsq_config_create", "out");

  CHECK_NULL(xsq_config_set_f64(NULL, "alpha", 0.5), "xsq_config_set_f64", "config");
  CHECK_NULL(xsq_config_set_f64(c, NULL, 0.5), "xsq_config_set_f64", "key");
  CHECK_NULL(xsq_config_set_i64(NULL, "epsilon.steps", 1), "xsq_config_set_i64", "config");
  CHECK_NULL(xsq_config_set_i64(c, NULL, 1), "xsq_config_set_i64", "key");
  CHECK_NULL(xsq_config_set_bool(NULL, "train.eval_at_start", 1), "xsq_config_set_bool", "config");
  CHECK_NULL(xsq_config_set_bool(c, NULL, 1), "xsq_config_set_bool", "key");
  CHECK_NULL(xsq_config_set_str(NULL, "epsilon.schedule", "linear"), "xsq_config_set_str",
             "config");
  CHECK_NULL(xsq_config_set_str(c, NULL, "linear"), "xsq_config_set_str", "key");
  CHECK_NULL(xsq_config_set_str(c, "epsilon.schedule", NULL), "xsq_config_set_str", "value");
  CHECK_NULL(xsq_config_set_from_string(NULL, "alpha", "0.5"), "xsq_config_set_from_string",
             "config");
  CHECK_NULL(xsq_config_set_from_string(c, NULL, "0.5"), "xsq_config_set_from_string", "key");
  CHECK_NULL(xsq_config_set_from_string(c, "alpha", NULL), "xsq_config_set_from_string", "text");

  CHECK_NULL(xsq_config_get_f64(NULL, "alpha", &d), "xsq_config_get_f64", "config");
  CHECK_NULL(xsq_config_get_f64(c, NULL, &d), "xsq_config_get_f64", "key");
  CHECK_NULL(xsq_config_get_f64(c, "alpha", NULL), "xsq_config_get_f64", "out");
  CHECK_NULL(xsq_config_get_i64(NULL, "epsilon.steps", &i), "xsq_config_get_i64", "config");
  CHECK_NULL(xsq_config_get_i64(c, NULL, &i), "xsq_config_get_i64", "key");
  CHECK_NULL(xsq_config_get_i64(c, "epsilon.steps", NULL), "xsq_config_get_i64", "out");
  CHECK_NULL(xsq_config_get_bool(NULL, "train.eval_at_start", &b), "xsq_config_get_bool", "config");
  CHECK_NULL(xsq_config_get_bool(c, NULL, &b), "xsq_config_get_bool", "key");
  CHECK_NULL(xsq_config_get_bool(c, "train.eval_at_start", NULL), "xsq_config_get_bool", "out");
  CHECK_NULL(xsq_config_get_str(NULL, "alpha", buf, sizeof buf, &len), "xsq_config_get_str",
             "config");
  CHECK_NULL(xsq_config_get_str(c, NULL, buf, sizeof buf, &len), "xsq_config_get_str", "key");
  /* buffer may be NULL only together with buffer_len 0 */
  CHECK_NULL(xsq_config_get_str(c, "alpha", NULL, 8, &len), "xsq_config_get_str", "buffer");
  CHECK_OK(xsq_config_get_str(c, "alpha", NULL, 0, &len));
  CHECK_OK(xsq_config_get_str(c, "alpha", buf, sizeof buf, NULL)); /* out_len may be NULL */

  const char* name = "sentinel";
  const char* type = "sentinel";
  const char* doc = "sentinel";
  CHECK_NULL(xsq_config_key_info(0, NULL, &type, &doc), "xsq_config_key_info", "out_name");
  CHECK_NULL(xsq_config_key_info(0, &name, NULL, &doc), "xsq_config_key_info", "out_type");
  CHECK_NULL(xsq_config_key_info(0, &name, &type, NULL), "xsq_config_key_info", "out_doc");
  assert_string_equal(name, "sentinel");
  assert_string_equal(type, "sentinel");
  assert_string_equal(doc, "sentinel");
}

static void test_null_env_create(void** state) {
  fixture* f = *state;
  xsq_env* e = f->grid; /* a sentinel: must stay as it is */
  const char* file = XSQ_TEST_FIXTURES "/maps/corridor.map";

  CHECK_NULL(xsq_env_create_scenario(1, NULL, NULL), "xsq_env_create_scenario", "out");
  CHECK_NULL(xsq_env_create_map_string(NULL, NULL, &e), "xsq_env_create_map_string", "map");
  CHECK_NULL(xsq_env_create_map_string("S.G", NULL, NULL), "xsq_env_create_map_string", "out");
  CHECK_NULL(xsq_env_create_map_file(NULL, NULL, &e), "xsq_env_create_map_file", "path");
  CHECK_NULL(xsq_env_create_map_file(file, NULL, NULL), "xsq_env_create_map_file", "out");
  assert_ptr_equal(e, f->grid);

  const char* fn = "xsq_env_create_callbacks";
  CHECK_NULL(xsq_env_create_callbacks(3, 2, ring_xs, 1, ring_ms, 1, 10, NULL, ring_step, NULL, &e),
             fn, "reset");
  CHECK_NULL(xsq_env_create_callbacks(3, 2, ring_xs, 1, ring_ms, 1, 10, ring_reset, NULL, NULL, &e),
             fn, "step");
  CHECK_NULL(
      xsq_env_create_callbacks(3, 2, ring_xs, 1, ring_ms, 1, 10, ring_reset, ring_step, NULL, NULL),
      fn, "out");
  CHECK_NULL(
      xsq_env_create_callbacks(3, 2, NULL, 1, ring_ms, 1, 10, ring_reset, ring_step, NULL, &e), fn,
      "state_features");
  CHECK_NULL(
      xsq_env_create_callbacks(3, 2, ring_xs, 1, NULL, 1, 10, ring_reset, ring_step, NULL, &e), fn,
      "action_features");
  assert_ptr_equal(e, f->grid);

  /* Feature matrices may be NULL when their dimension is 0; user may be NULL. */
  xsq_env* bare = NULL;
  CHECK_OK(
      xsq_env_create_callbacks(3, 2, NULL, 0, NULL, 0, 10, ring_reset, ring_step, NULL, &bare));
  assert_non_null(bare);
  int32_t dim = -1;
  CHECK_OK(xsq_env_state_dim(bare, &dim));
  assert_int_equal(dim, 0);
  CHECK_OK(xsq_env_action_dim(bare, &dim));
  assert_int_equal(dim, 0);
  size_t len = 99;
  CHECK_OK(xsq_env_state_features(bare, NULL, 0, &len));
  assert_int_equal(len, 0);
  xsq_env_destroy(bare);
}

static void test_null_env_calls(void** state) {
  fixture* f = *state;
  xsq_env* g = f->grid;
  int32_t i = 0, j = 0;
  double d = 0.0;
  size_t len = 0;
  double buf[4];

#define CHECK_NULL_INT_GETTER(fn)       \
  CHECK_NULL(fn(NULL, &i), #fn, "env"); \
  CHECK_NULL(fn(g, NULL), #fn, "out")
  CHECK_NULL_INT_GETTER(xsq_env_num_states);
  CHECK_NULL_INT_GETTER(xsq_env_num_actions);
  CHECK_NULL_INT_GETTER(xsq_env_max_steps);
  CHECK_NULL_INT_GETTER(xsq_env_state_dim);
  CHECK_NULL_INT_GETTER(xsq_env_action_dim);
  CHECK_NULL_INT_GETTER(xsq_env_start_state);
#undef CHECK_NULL_INT_GETTER

  CHECK_NULL(xsq_env_state_features(NULL, NULL, 0, &len), "xsq_env_state_features", "env");
  CHECK_NULL(xsq_env_state_features(g, NULL, 4, &len), "xsq_env_state_features", "buffer");
  CHECK_NULL(xsq_env_action_features(NULL, NULL, 0, &len), "xsq_env_action_features", "env");
  CHECK_NULL(xsq_env_action_features(g, NULL, 4, &len), "xsq_env_action_features", "buffer");
  (void)buf;

  CHECK_NULL(xsq_env_grid_size(NULL, &i, &j), "xsq_env_grid_size", "env");
  CHECK_NULL(xsq_env_grid_size(g, NULL, &j), "xsq_env_grid_size", "out_rows");
  CHECK_NULL(xsq_env_grid_size(g, &i, NULL), "xsq_env_grid_size", "out_cols");
  CHECK_NULL(xsq_env_state_id(NULL, 1, 1, &i), "xsq_env_state_id", "env");
  CHECK_NULL(xsq_env_state_id(g, 1, 1, NULL), "xsq_env_state_id", "out");
  CHECK_NULL(xsq_env_state_coords(NULL, 0, &i, &j), "xsq_env_state_coords", "env");
  CHECK_NULL(xsq_env_state_coords(g, 0, NULL, &j), "xsq_env_state_coords", "out_row");
  CHECK_NULL(xsq_env_state_coords(g, 0, &i, NULL), "xsq_env_state_coords", "out_col");
  CHECK_NULL(xsq_env_solve(NULL, 0.99, NULL, 0, &d), "xsq_env_solve", "env");
  CHECK_NULL(xsq_env_solve(g, 0.99, NULL, S1_Q_LEN, &d), "xsq_env_solve", "q_buffer");

  CHECK_NULL(xsq_env_seed(NULL, 1), "xsq_env_seed", "env");
  CHECK_NULL(xsq_env_reset(NULL, &i), "xsq_env_reset", "env");
  CHECK_NULL(xsq_env_reset(g, NULL), "xsq_env_reset", "out_state");
  CHECK_NULL(xsq_env_step(NULL, 0, &i, &d, &j, &j), "xsq_env_step", "env");

  /* Documented optional pointers: solve's q_buffer (with q_len 0) and out_optimal_return, the
   * length out_len of a feature query, every out pointer of step. */
  CHECK_OK(xsq_env_solve(g, 0.99, NULL, 0, NULL));
  CHECK_OK(xsq_env_state_features(g, NULL, 0, NULL));
  CHECK_OK(xsq_env_reset(g, &i));
  CHECK_OK(xsq_env_step(g, 0, NULL, NULL, NULL, NULL));
}

static void test_null_agent(void** state) {
  fixture* f = *state;
  xsq_agent* a = f->agent;
  xsq_env* g = f->grid;
  xsq_agent* out = a; /* sentinel */
  int32_t i = 0;
  int64_t l = 0;
  double d = 0.0;
  size_t len = 0;
  double q[S1_Q_LEN] = {0};

  CHECK_NULL(xsq_agent_create(NULL, g, NULL, &out), "xsq_agent_create", "algorithm");
  CHECK_NULL(xsq_agent_create("q", NULL, NULL, &out), "xsq_agent_create", "env");
  CHECK_NULL(xsq_agent_create("q", g, NULL, NULL), "xsq_agent_create", "out");
  assert_ptr_equal(out, a);

  CHECK_NULL(xsq_agent_num_states(NULL, &i), "xsq_agent_num_states", "agent");
  CHECK_NULL(xsq_agent_num_states(a, NULL), "xsq_agent_num_states", "out");
  CHECK_NULL(xsq_agent_num_actions(NULL, &i), "xsq_agent_num_actions", "agent");
  CHECK_NULL(xsq_agent_num_actions(a, NULL), "xsq_agent_num_actions", "out");
  CHECK_NULL(xsq_agent_steps(NULL, &l), "xsq_agent_steps", "agent");
  CHECK_NULL(xsq_agent_steps(a, NULL), "xsq_agent_steps", "out");
  CHECK_NULL(xsq_agent_epsilon(NULL, &d), "xsq_agent_epsilon", "agent");
  CHECK_NULL(xsq_agent_epsilon(a, NULL), "xsq_agent_epsilon", "out");
  CHECK_NULL(xsq_agent_seed(NULL, 1), "xsq_agent_seed", "agent");
  CHECK_NULL(xsq_agent_act(NULL, 0, &i), "xsq_agent_act", "agent");
  CHECK_NULL(xsq_agent_act(a, 0, NULL), "xsq_agent_act", "out_action");
  CHECK_NULL(xsq_agent_act_greedy(NULL, 0, &i), "xsq_agent_act_greedy", "agent");
  CHECK_NULL(xsq_agent_act_greedy(a, 0, NULL), "xsq_agent_act_greedy", "out_action");
  CHECK_NULL(xsq_agent_update(NULL, 0, 0, -1.0, 1, 0), "xsq_agent_update", "agent");
  CHECK_NULL(xsq_agent_get_q(NULL, NULL, 0, &len), "xsq_agent_get_q", "agent");
  CHECK_NULL(xsq_agent_get_q(a, NULL, S1_Q_LEN, &len), "xsq_agent_get_q", "buffer");
  CHECK_NULL(xsq_agent_set_q(NULL, q, S1_Q_LEN), "xsq_agent_set_q", "agent");
  CHECK_NULL(xsq_agent_set_q(a, NULL, S1_Q_LEN), "xsq_agent_set_q", "values");
  CHECK_NULL(xsq_agent_get_q_value(NULL, 0, 0, &d), "xsq_agent_get_q_value", "agent");
  CHECK_NULL(xsq_agent_get_q_value(a, 0, 0, NULL), "xsq_agent_get_q_value", "out");
  CHECK_NULL(xsq_agent_train(NULL, g, NULL, NULL, NULL), "xsq_agent_train", "agent");
  CHECK_NULL(xsq_agent_train(a, NULL, NULL, NULL, NULL), "xsq_agent_train", "env");
  CHECK_NULL(xsq_agent_evaluate(NULL, g, 1, 0, &d), "xsq_agent_evaluate", "agent");
  CHECK_NULL(xsq_agent_evaluate(a, NULL, 1, 0, &d), "xsq_agent_evaluate", "env");
  CHECK_NULL(xsq_agent_evaluate(a, g, 1, 0, NULL), "xsq_agent_evaluate", "out_mean_return");

  /* Optional: get_q's out_len. */
  CHECK_OK(xsq_agent_get_q(a, q, S1_Q_LEN, NULL));
  /* Nothing above changed the agent. */
  CHECK_OK(xsq_agent_steps(a, &l));
  assert_int_equal(l, 0);
}

static void test_destroy_null_is_noop(void** state) {
  (void)state;
  /* Record an error first: destroy(NULL) neither crashes nor needs a valid last error. */
  assert_int_equal(xsq_config_create(NULL), XSQ_ERR_NULL_ARGUMENT);
  xsq_config_destroy(NULL);
  xsq_env_destroy(NULL);
  xsq_agent_destroy(NULL);
  /* and twice, for good measure */
  xsq_config_destroy(NULL);
  xsq_env_destroy(NULL);
  xsq_agent_destroy(NULL);
  assert_non_null(xsq_last_error());
}

/* ---------------------------------------------------------------------------------------------
 * Invalid arguments */

static void test_unknown_scenario(void** state) {
  (void)state;
  const int32_t bad[] = {0, 4, -1, 100};
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    xsq_env* e = NULL;
    char value[16];
    snprintf(value, sizeof value, "%d", (int)bad[k]);
    const xsq_status st = xsq_env_create_scenario(bad[k], NULL, &e);
    /* Either status fits the header; the message names the argument and the value. */
    if (st != XSQ_ERR_UNKNOWN_NAME)
      CHECK_ERR(st, XSQ_ERR_OUT_OF_RANGE, "xsq_env_create_scenario", "scenario", value);
    else
      CHECK_ERR(st, XSQ_ERR_UNKNOWN_NAME, "xsq_env_create_scenario", "scenario", value);
    assert_null(e);
  }
}

static void test_unknown_algorithm(void** state) {
  fixture* f = *state;
  xsq_agent* a = NULL;
  CHECK_ERR(xsq_agent_create("nope", f->grid, NULL, &a), XSQ_ERR_UNKNOWN_NAME, "xsq_agent_create",
            "'nope'");
  CHECK_ERR(xsq_agent_create("Q", f->grid, NULL, &a), XSQ_ERR_UNKNOWN_NAME, "xsq_agent_create",
            "'Q'");
  CHECK_ERR(xsq_agent_create("", f->grid, NULL, &a), XSQ_ERR_UNKNOWN_NAME, "xsq_agent_create",
            "''");
  assert_null(a);

  /* The listed names are all creatable; out-of-range indices give NULL. */
  const int32_t n = xsq_agent_algorithm_count();
  assert_true(n >= 1);
  int have_q = 0;
  for (int32_t k = 0; k < n; ++k) {
    const char* name = xsq_agent_algorithm_name(k);
    assert_non_null(name);
    if (strcmp(name, "q") == 0) have_q = 1;
  }
  assert_true(have_q);
  assert_null(xsq_agent_algorithm_name(-1));
  assert_null(xsq_agent_algorithm_name(n));
  assert_null(xsq_agent_algorithm_name(INT32_MAX));
  CHECK_OK(xsq_agent_create("q", f->grid, NULL, &a));
  xsq_agent_destroy(a);
}

static void test_bad_agent_config(void** state) {
  fixture* f = *state;
  struct {
    const char* key;
    double value;
  } bad[] = {{"alpha", 0.0},        {"alpha", 1.5},         {"gamma", 1.5},
             {"gamma", -0.1},       {"epsilon.start", 2.0}, {"epsilon.start", -0.5},
             {"epsilon.end", 1.01}, {"epsilon.end", -1.0}};
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    xsq_config* c = NULL;
    CHECK_OK(xsq_config_create(&c));
    CHECK_ERR(xsq_config_set_f64(c, bad[k].key, bad[k].value), XSQ_ERR_OUT_OF_RANGE,
              "xsq_config_set_f64", bad[k].key);
    CHECK_ERR(xsq_config_set_from_string(c, bad[k].key, "7.5"), XSQ_ERR_OUT_OF_RANGE,
              "xsq_config_set_from_string", bad[k].key);
    double kept = -1.0;
    CHECK_OK(xsq_config_get_f64(c, bad[k].key, &kept)); /* the default, not the refused value */
    assert_true(kept != bad[k].value && kept >= 0.0 && kept <= 1.0);
    xsq_config_destroy(c);
  }
  xsq_config* c = NULL;
  xsq_agent* a = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_ERR(xsq_config_set_i64(c, "epsilon.steps", -1), XSQ_ERR_OUT_OF_RANGE, "xsq_config_set_i64",
            "epsilon.steps");
  CHECK_OK(xsq_config_set_i64(c, "epsilon.steps", 10));
  CHECK_ERR(xsq_config_set_str(c, "epsilon.schedule", "cosine"), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_config_set_str", "epsilon.schedule", "cosine");
  CHECK_OK(xsq_config_set_str(c, "epsilon.schedule", "constant"));
  CHECK_OK(xsq_agent_create("q", f->grid, c, &a));
  xsq_agent_destroy(a);
  xsq_config_destroy(c);
}

static void test_ids_out_of_range(void** state) {
  fixture* f = *state;
  xsq_agent* a = f->agent;
  xsq_env* g = f->grid;
  int32_t i = 77, j = 77;
  double d = 77.0;

  CHECK_ERR(xsq_agent_act(a, -1, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_act", "state", "-1");
  CHECK_ERR(xsq_agent_act(a, S1_STATES, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_act", "state", "39");
  CHECK_ERR(xsq_agent_act_greedy(a, S1_STATES, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_act_greedy",
            "state", "39");
  CHECK_ERR(xsq_agent_act_greedy(a, INT32_MIN, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_act_greedy",
            "state");
  assert_int_equal(i, 77);

  CHECK_ERR(xsq_agent_update(a, S1_STATES, 0, -1.0, 0, 0), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_update",
            "state", "39");
  CHECK_ERR(xsq_agent_update(a, 0, 8, -1.0, 0, 0), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_update",
            "action", "8");
  CHECK_ERR(xsq_agent_update(a, 0, -1, -1.0, 0, 0), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_update",
            "action", "-1");
  CHECK_ERR(xsq_agent_update(a, 0, 0, -1.0, S1_STATES, 0), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_update",
            "next_state", "39");
  CHECK_ERR(xsq_agent_update(a, 0, 0, NAN, 1, 0), XSQ_ERR_NUMERIC, "xsq_agent_update", "reward");
  CHECK_ERR(xsq_agent_update(a, 0, 0, INFINITY, 1, 0), XSQ_ERR_NUMERIC, "xsq_agent_update",
            "reward");
  int64_t steps = -1;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 0); /* no failed update was counted */

  CHECK_ERR(xsq_agent_get_q_value(a, S1_STATES, 0, &d), XSQ_ERR_OUT_OF_RANGE,
            "xsq_agent_get_q_value", "state", "39");
  CHECK_ERR(xsq_agent_get_q_value(a, 0, 8, &d), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_get_q_value",
            "action", "8");
  CHECK_ERR(xsq_agent_get_q_value(a, 0, -1, &d), XSQ_ERR_OUT_OF_RANGE, "xsq_agent_get_q_value",
            "action", "-1");
  assert_true(d == 77.0);

  CHECK_ERR(xsq_env_state_coords(g, S1_STATES, &i, &j), XSQ_ERR_OUT_OF_RANGE,
            "xsq_env_state_coords", "state", "39");
  CHECK_ERR(xsq_env_state_coords(g, -1, &i, &j), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_coords",
            "state", "-1");
  CHECK_ERR(xsq_env_state_id(g, -1, 0, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id", "row");
  CHECK_ERR(xsq_env_state_id(g, 7, 0, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id", "row");
  CHECK_ERR(xsq_env_state_id(g, 0, -1, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id", "col");
  CHECK_ERR(xsq_env_state_id(g, 0, 7, &i), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id", "col");
  assert_int_equal(i, 77);
  assert_int_equal(j, 77);

  int32_t s = -1;
  CHECK_OK(xsq_env_reset(g, &s));
  CHECK_ERR(xsq_env_step(g, 8, &i, &d, &j, &j), XSQ_ERR_OUT_OF_RANGE, "xsq_env_step", "action",
            "8");
  CHECK_ERR(xsq_env_step(g, -1, &i, &d, &j, &j), XSQ_ERR_OUT_OF_RANGE, "xsq_env_step", "action",
            "-1");
  assert_int_equal(i, 77);
  /* A bad action does not end the episode. */
  CHECK_OK(xsq_env_step(g, 0, &i, &d, &j, NULL));
}

static void test_negative_sizes(void** state) {
  fixture* f = *state;
  const char* fn = "xsq_env_create_callbacks";
  xsq_env* e = NULL;
  double d = 0.0;
  CHECK_ERR(xsq_env_create_callbacks(0, 2, NULL, 0, NULL, 0, 10, ring_reset, ring_step, NULL, &e),
            XSQ_ERR_OUT_OF_RANGE, fn, "num_states");
  CHECK_ERR(xsq_env_create_callbacks(-3, 2, NULL, 0, NULL, 0, 10, ring_reset, ring_step, NULL, &e),
            XSQ_ERR_OUT_OF_RANGE, fn, "num_states");
  CHECK_ERR(xsq_env_create_callbacks(3, 0, NULL, 0, NULL, 0, 10, ring_reset, ring_step, NULL, &e),
            XSQ_ERR_OUT_OF_RANGE, fn, "num_actions");
  CHECK_ERR(xsq_env_create_callbacks(3, -2, NULL, 0, NULL, 0, 10, ring_reset, ring_step, NULL, &e),
            XSQ_ERR_OUT_OF_RANGE, fn, "num_actions");
  CHECK_ERR(
      xsq_env_create_callbacks(3, 2, ring_xs, -1, NULL, 0, 10, ring_reset, ring_step, NULL, &e),
      XSQ_ERR_OUT_OF_RANGE, fn, "state_dim");
  CHECK_ERR(
      xsq_env_create_callbacks(3, 2, NULL, 0, ring_ms, -1, 10, ring_reset, ring_step, NULL, &e),
      XSQ_ERR_OUT_OF_RANGE, fn, "action_dim");
  CHECK_ERR(xsq_env_create_callbacks(3, 2, NULL, 0, NULL, 0, -1, ring_reset, ring_step, NULL, &e),
            XSQ_ERR_OUT_OF_RANGE, fn, "max_steps");
  assert_null(e);

  /* Non-finite features. */
  const double nan_xs[3] = {0.0, NAN, 1.0};
  const double inf_ms[2] = {1.0, INFINITY};
  CHECK_ERR(
      xsq_env_create_callbacks(3, 2, nan_xs, 1, ring_ms, 1, 10, ring_reset, ring_step, NULL, &e),
      XSQ_ERR_NUMERIC, fn, "state_features");
  CHECK_ERR(
      xsq_env_create_callbacks(3, 2, ring_xs, 1, inf_ms, 1, 10, ring_reset, ring_step, NULL, &e),
      XSQ_ERR_NUMERIC, fn, "action_features");
  assert_null(e);

  CHECK_ERR(xsq_agent_evaluate(f->agent, f->grid, 0, 0, &d), XSQ_ERR_OUT_OF_RANGE,
            "xsq_agent_evaluate", "episodes");
  CHECK_ERR(xsq_agent_evaluate(f->agent, f->grid, -5, 0, &d), XSQ_ERR_OUT_OF_RANGE,
            "xsq_agent_evaluate", "episodes");
  assert_true(d == 0.0);
}

static void test_bad_train_options(void** state) {
  fixture* f = *state;
  struct {
    const char* key;
    int64_t value;
  } bad[] = {{"train.steps", -1}, {"train.eval_every", -1}, {"train.eval_episodes", 0}};
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    xsq_config* o = NULL;
    CHECK_OK(xsq_config_create(&o));
    CHECK_OK(xsq_config_set_i64(o, "train.steps", 10));
    CHECK_ERR(xsq_config_set_i64(o, bad[k].key, bad[k].value), XSQ_ERR_OUT_OF_RANGE,
              "xsq_config_set_i64", bad[k].key);
    xsq_config_destroy(o);
  }
  int64_t steps = -1;
  CHECK_OK(xsq_agent_steps(f->agent, &steps));
  assert_int_equal(steps, 0);

  /* An agent for another environment's sizes. */
  xsq_env* s2 = NULL;
  CHECK_OK(xsq_env_create_scenario(2, NULL, &s2));
  CHECK_ERR(xsq_agent_train(f->agent, s2, NULL, NULL, NULL), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_agent_train", "39", "156");
  xsq_env_destroy(s2);

  /* Greedy evaluation of an environment that never truncates. */
  xsq_agent* a = NULL;
  double d = 5.0;
  CHECK_OK(xsq_agent_create("q", f->loop, NULL, &a));
  CHECK_ERR(xsq_agent_evaluate(a, f->loop, 1, 0, &d), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_agent_evaluate", "max_steps");
  assert_true(d == 5.0);
  xsq_agent_destroy(a);
}

static void test_buffer_too_small(void** state) {
  fixture* f = *state;
  double buf[400];
  for (size_t k = 0; k < 400; ++k) buf[k] = -7.0;
  size_t len = 0;

  CHECK_ERR(xsq_env_state_features(f->grid, buf, 5, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_state_features", "buffer_len", "78");
  assert_int_equal(len, S1_FEATURE_LEN);
  CHECK_ERR(xsq_env_state_features(f->grid, buf, 75, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_state_features", "buffer_len");
  assert_int_equal(len, S1_FEATURE_LEN);
  CHECK_ERR(xsq_env_action_features(f->grid, buf, 15, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_action_features", "buffer_len", "16");
  assert_int_equal(len, 16);
  CHECK_ERR(xsq_agent_get_q(f->agent, buf, 303, &len), XSQ_ERR_BUFFER_TOO_SMALL, "xsq_agent_get_q",
            "buffer_len", "312");
  assert_int_equal(len, S1_Q_LEN);
  CHECK_ERR(xsq_env_solve(f->grid, 0.99, buf, 303, NULL), XSQ_ERR_BUFFER_TOO_SMALL, "xsq_env_solve",
            "q_len", "312");
  /* Nothing was written into a short buffer. */
  for (size_t k = 0; k < 400; ++k) assert_true(buf[k] == -7.0);

  char text[4] = "xyz";
  CHECK_ERR(xsq_config_get_str(f->config, "epsilon.schedule", text, sizeof text, &len),
            XSQ_ERR_BUFFER_TOO_SMALL, "xsq_config_get_str", "buffer_len");
  assert_int_equal(len, strlen("linear"));
  assert_string_equal(text, "xyz");

  /* Exact sizes work. */
  CHECK_OK(xsq_env_state_features(f->grid, buf, S1_FEATURE_LEN, &len));
  CHECK_OK(xsq_env_action_features(f->grid, buf, 16, &len));
  CHECK_OK(xsq_agent_get_q(f->agent, buf, S1_Q_LEN, &len));
  CHECK_OK(xsq_env_solve(f->grid, 0.99, buf, S1_Q_LEN, NULL));
}

static void test_bad_gamma_for_solve(void** state) {
  fixture* f = *state;
  double d = 3.0;
  CHECK_ERR(xsq_env_solve(f->grid, 1.0001, NULL, 0, &d), XSQ_ERR_OUT_OF_RANGE, "xsq_env_solve",
            "gamma");
  CHECK_ERR(xsq_env_solve(f->grid, -0.1, NULL, 0, &d), XSQ_ERR_OUT_OF_RANGE, "xsq_env_solve",
            "gamma");
  CHECK_ERR(xsq_env_solve(f->grid, NAN, NULL, 0, &d), XSQ_ERR_OUT_OF_RANGE, "xsq_env_solve",
            "gamma");
  assert_true(d == 3.0);
}

static void test_step_out_of_order(void** state) {
  (void)state;
  xsq_env* e = NULL;
  int32_t s = 99, term = 99, trunc = 99;
  double r = 99.0;
  CHECK_OK(xsq_env_create_map_string("S.G\n", NULL, &e));
  /* Before the first reset. */
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step", "reset");
  assert_int_equal(s, 99);
  assert_true(r == 99.0);
  assert_int_equal(term, 99);
  assert_int_equal(trunc, 99);

  /* After termination: S . G, two steps east. */
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step(e, 1, &s, &r, &term, &trunc));
  assert_int_equal(term, 0);
  CHECK_OK(xsq_env_step(e, 1, &s, &r, &term, &trunc));
  assert_int_equal(term, 1);
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step");
  CHECK_ERR(xsq_env_step(e, 0, NULL, NULL, NULL, NULL), XSQ_ERR_STATE, "xsq_env_step");
  xsq_env_destroy(e);

  /* After truncation. */
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_i64(c, "env.grid.max_steps", 2));
  CHECK_OK(xsq_env_create_map_string("S.G\n", c, &e));
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step(e, 3, &s, &r, &term, &trunc)); /* west: a wall */
  assert_int_equal(trunc, 0);
  CHECK_OK(xsq_env_step(e, 3, &s, &r, &term, &trunc));
  assert_int_equal(trunc, 1);
  assert_int_equal(term, 0);
  s = 99;
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step");
  assert_int_equal(s, 99);
  /* A reset starts the next episode. */
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step(e, 1, &s, &r, &term, &trunc));
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

static void test_grid_only_calls_on_callback_env(void** state) {
  fixture* f = *state;
  xsq_env* r = f->ring;
  int32_t i = 5, j = 5;
  double d = 5.0;
  double q[6];
  CHECK_ERR(xsq_env_grid_size(r, &i, &j), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_grid_size", "grid");
  CHECK_ERR(xsq_env_state_id(r, 0, 0, &i), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_state_id", "grid");
  CHECK_ERR(xsq_env_state_coords(r, 0, &i, &j), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_state_coords",
            "grid");
  CHECK_ERR(xsq_env_start_state(r, &i), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_start_state", "grid");
  CHECK_ERR(xsq_env_solve(r, 0.99, q, 6, &d), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_solve", "grid");
  assert_int_equal(i, 5);
  assert_int_equal(j, 5);
  assert_true(d == 5.0);
  /* The generic calls work on it. */
  CHECK_OK(xsq_env_num_states(r, &i));
  assert_int_equal(i, 3);
  CHECK_OK(xsq_env_max_steps(r, &i));
  assert_int_equal(i, 10);
}

/* ---------------------------------------------------------------------------------------------
 * Last error and out-pointers */

static void test_success_clears_last_error(void** state) {
  fixture* f = *state;
  int32_t i = 0;
  int64_t l = 0;
  double d = 0.0;
  xsq_config* c = NULL;

  assert_int_equal(xsq_config_create(NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_true(strlen(xsq_last_error()) > 0);
  CHECK_OK(xsq_config_create(&c));

  assert_int_equal(xsq_config_set_f64(c, "no.such.key", 1.0), XSQ_ERR_UNKNOWN_KEY);
  assert_true(strlen(xsq_last_error()) > 0);
  CHECK_OK(xsq_config_set_f64(c, "alpha", 0.5));

  assert_int_equal(xsq_env_num_states(NULL, &i), XSQ_ERR_NULL_ARGUMENT);
  CHECK_OK(xsq_env_num_states(f->grid, &i));

  assert_int_equal(xsq_agent_act(f->agent, -1, &i), XSQ_ERR_OUT_OF_RANGE);
  CHECK_OK(xsq_agent_steps(f->agent, &l));

  assert_int_equal(xsq_env_solve(f->grid, 2.0, NULL, 0, &d), XSQ_ERR_OUT_OF_RANGE);
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.5);

  /* A failure replaces the previous message. */
  assert_int_equal(xsq_config_get_f64(c, "first.unknown", &d), XSQ_ERR_UNKNOWN_KEY);
  assert_int_equal(xsq_config_get_f64(c, "second.unknown", &d), XSQ_ERR_UNKNOWN_KEY);
  assert_non_null(strstr(xsq_last_error(), "second.unknown"));
  assert_null(strstr(xsq_last_error(), "first.unknown"));
  xsq_config_destroy(c);
}

static void test_out_pointers_untouched_on_failure(void** state) {
  fixture* f = *state;
  xsq_env* e = f->ring; /* sentinels: real handles that must come back unchanged */
  xsq_agent* a = f->agent;
  xsq_config* c = f->config;
  int32_t i = 1234, j = 4321;
  int64_t l = 1234;
  double d = 12.5;
  const char* name = "sentinel";
  const char* type = "sentinel";
  const char* doc = "sentinel";

  assert_int_equal(xsq_env_create_scenario(4, NULL, &e), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_env_create_map_string("S.X", NULL, &e), XSQ_ERR_PARSE);
  assert_int_equal(xsq_env_create_map_file("/nonexistent/xsq.map", NULL, &e), XSQ_ERR_IO);
  assert_int_equal(
      xsq_env_create_callbacks(0, 1, NULL, 0, NULL, 0, 1, ring_reset, ring_step, NULL, &e),
      XSQ_ERR_OUT_OF_RANGE);
  assert_ptr_equal(e, f->ring);
  assert_int_equal(xsq_agent_create("nope", f->grid, NULL, &a), XSQ_ERR_UNKNOWN_NAME);
  assert_ptr_equal(a, f->agent);
  assert_int_equal(xsq_config_create(NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_ptr_equal(c, f->config);

  assert_int_equal(xsq_config_get_f64(f->config, "no.key", &d), XSQ_ERR_UNKNOWN_KEY);
  assert_int_equal(xsq_config_get_f64(f->config, "epsilon.schedule", &d), XSQ_ERR_WRONG_TYPE);
  assert_int_equal(xsq_config_get_i64(f->config, "alpha", &l), XSQ_ERR_WRONG_TYPE);
  assert_int_equal(xsq_config_get_bool(f->config, "alpha", &i), XSQ_ERR_WRONG_TYPE);
  assert_int_equal(xsq_config_key_info(-1, &name, &type, &doc), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_config_key_info(xsq_config_key_count(), &name, &type, &doc),
                   XSQ_ERR_OUT_OF_RANGE);
  assert_string_equal(name, "sentinel");
  assert_string_equal(type, "sentinel");
  assert_string_equal(doc, "sentinel");

  assert_int_equal(xsq_env_grid_size(f->ring, &i, &j), XSQ_ERR_INVALID_ARGUMENT);
  assert_int_equal(xsq_env_state_coords(f->grid, 99, &i, &j), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_env_state_id(f->grid, 99, 0, &i), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_env_start_state(f->ring, &i), XSQ_ERR_INVALID_ARGUMENT);
  assert_int_equal(xsq_agent_act(f->agent, 99, &i), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_agent_get_q_value(f->agent, 0, 99, &d), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_agent_evaluate(f->agent, f->grid, 0, 0, &d), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_env_solve(f->grid, 1.5, NULL, 0, &d), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(i, 1234);
  assert_int_equal(j, 4321);
  assert_int_equal(l, 1234);
  assert_true(d == 12.5);
}

static void test_status_strings(void** state) {
  (void)state;
  const char* seen[XSQ_ERR_CANCELLED + 1];
  for (int k = XSQ_OK; k <= XSQ_ERR_CANCELLED; ++k) {
    const char* s = xsq_status_string((xsq_status)k);
    assert_non_null(s);
    assert_true(strlen(s) > 0);
    assert_string_not_equal(s, "unknown status");
    for (int m = 0; m < k; ++m) assert_string_not_equal(s, seen[m]);
    seen[k] = s;
    assert_ptr_equal(xsq_status_string((xsq_status)k), s); /* static */
  }
  /* The numbering is fixed (append-only). */
  assert_int_equal(XSQ_OK, 0);
  assert_int_equal(XSQ_ERR_NULL_ARGUMENT, 1);
  assert_int_equal(XSQ_ERR_BUFFER_TOO_SMALL, 8);
  assert_int_equal(XSQ_ERR_UNKNOWN_NAME, 11);
  assert_int_equal(XSQ_ERR_STATE, 23);
  assert_int_equal(XSQ_ERR_CANCELLED, 24);
  assert_string_equal(xsq_status_string(XSQ_OK), "ok");
  const int unknown[] = {XSQ_ERR_CANCELLED + 1, 31, 1000, -1};
  for (size_t k = 0; k < sizeof unknown / sizeof unknown[0]; ++k)
    assert_string_equal(xsq_status_string((xsq_status)unknown[k]), "unknown status");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_null_config),
      cmocka_unit_test(test_null_env_create),
      cmocka_unit_test(test_null_env_calls),
      cmocka_unit_test(test_null_agent),
      cmocka_unit_test(test_destroy_null_is_noop),
      cmocka_unit_test(test_unknown_scenario),
      cmocka_unit_test(test_unknown_algorithm),
      cmocka_unit_test(test_bad_agent_config),
      cmocka_unit_test(test_ids_out_of_range),
      cmocka_unit_test(test_negative_sizes),
      cmocka_unit_test(test_bad_train_options),
      cmocka_unit_test(test_buffer_too_small),
      cmocka_unit_test(test_bad_gamma_for_solve),
      cmocka_unit_test(test_step_out_of_order),
      cmocka_unit_test(test_grid_only_calls_on_callback_env),
      cmocka_unit_test(test_success_clears_last_error),
      cmocka_unit_test(test_out_pointers_untouched_on_failure),
      cmocka_unit_test(test_status_strings),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
