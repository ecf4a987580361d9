/* The experimental tier, xsq/experimental.h: the first stable maximum against hand-computed
 * curves, the environment-spec parser and xsq_experimental_env_create_spec, and their errors. */
#define XSQ_EXPERIMENTAL_API
#include "xsq/experimental.h"

#include <math.h>

#include "capi_check.h"

/* The metric of a curve: M, its index and its step, checked against the values given. */
static void check_fsm(const double* r, size_t n, int64_t every, size_t window, double want_m,
                      size_t want_index, int64_t want_step) {
  double m = -1.0;
  size_t index = 99;
  int64_t step = -1;
  CHECK_OK(xsq_experimental_first_stable_maximum(r, n, every, window, &m, &index, &step));
  assert_true(m == want_m);
  assert_int_equal(index, want_index);
  assert_int_equal(step, want_step);
}

static void test_first_stable_maximum_by_hand(void** state) {
  (void)state;
  /* H = suffix minima [-200, 50, 80, 80, 94, 94]: M = 94, first reached at point 4. */
  const double climb[] = {-200, 50, 94, 80, 94, 94};
  check_fsm(climb, 6, 500, 0, 94.0, 4, 2000);
  /* H = [-200, 90, 90, 90]: the dip at the end holds the maximum at 90 from point 1. */
  const double dip[] = {-200, 94, 94, 90};
  check_fsm(dip, 4, 500, 0, 90.0, 1, 500);
  /* Flat from the start: point 0, step 0. */
  const double flat[] = {5, 5, 5};
  check_fsm(flat, 3, 500, 0, 5.0, 0, 0);
  const double one[] = {-3.5};
  check_fsm(one, 1, 500, 0, -3.5, 0, 0);
}

static void test_first_stable_maximum_windows(void** state) {
  (void)state;
  const double r[] = {0, 10, 9, 1, 5};
  /* To the end: H = [0, 1, 1, 1, 5]. */
  check_fsm(r, 5, 250, 0, 5.0, 4, 1000);
  /* W = 2: H = [0, 9, 1, 1, 5]: the early plateau wins. */
  check_fsm(r, 5, 250, 2, 9.0, 1, 250);
  /* W = 1: the curve's first maximum. */
  check_fsm(r, 5, 250, 1, 10.0, 1, 250);
  /* W = 3: H = [0, 1, 1, 1, 5]. */
  check_fsm(r, 5, 250, 3, 5.0, 4, 1000);
  /* W >= n is the metric to the end. */
  check_fsm(r, 5, 250, 5, 5.0, 4, 1000);
  check_fsm(r, 5, 250, 99, 5.0, 4, 1000);
  /* eval_every 0: every step is 0. */
  check_fsm(r, 5, 0, 2, 9.0, 1, 0);
  /* Every out pointer may be NULL. */
  double m = 0.0;
  CHECK_OK(xsq_experimental_first_stable_maximum(r, 5, 250, 2, &m, NULL, NULL));
  assert_true(m == 9.0);
  CHECK_OK(xsq_experimental_first_stable_maximum(r, 5, 250, 2, NULL, NULL, NULL));
}

static void test_first_stable_maximum_errors(void** state) {
  (void)state;
  double m = 7.0;
  size_t index = 7;
  int64_t step = 7;
  const double r[] = {1, 2, NAN, 4};
  CHECK_ERR(xsq_experimental_first_stable_maximum(NULL, 3, 500, 0, &m, &index, &step),
            XSQ_ERR_NULL_ARGUMENT, "xsq_experimental_first_stable_maximum", "'returns'");
  CHECK_ERR(xsq_experimental_first_stable_maximum(r, 0, 500, 0, &m, &index, &step),
            XSQ_ERR_INVALID_ARGUMENT, "xsq_experimental_first_stable_maximum", "empty", "n = 0");
  CHECK_ERR(xsq_experimental_first_stable_maximum(r, 4, 500, 0, &m, &index, &step), XSQ_ERR_NUMERIC,
            "xsq_experimental_first_stable_maximum", "returns[2]", "not finite");
  const double inf[] = {1, 2, 3, -INFINITY};
  CHECK_ERR(xsq_experimental_first_stable_maximum(inf, 4, 500, 0, &m, &index, &step),
            XSQ_ERR_NUMERIC, "returns[3]");
  /* The non-finite value is found even where the metric would not look (past the window). */
  CHECK_ERR(xsq_experimental_first_stable_maximum(inf, 4, 500, 1, &m, &index, &step),
            XSQ_ERR_NUMERIC, "returns[3]");
  CHECK_ERR(xsq_experimental_first_stable_maximum(r, 2, -1, 0, &m, &index, &step),
            XSQ_ERR_OUT_OF_RANGE, "xsq_experimental_first_stable_maximum", "eval_every = -1");
  /* Steps up to eval_every * (n - 1) must fit in int64_t: 2 points do at INT64_MAX, 3 do not. */
  const double rising[] = {1, 2, 3};
  CHECK_ERR(xsq_experimental_first_stable_maximum(rising, 3, INT64_MAX, 0, &m, &index, &step),
            XSQ_ERR_OUT_OF_RANGE, "eval_every", "int64_t");
  CHECK_OK(xsq_experimental_first_stable_maximum(rising, 2, INT64_MAX, 0, &m, &index, &step));
  assert_true(m == 2.0);
  assert_true(step == INT64_MAX);
  /* Out-pointers are written only on success. */
  m = 7.0, index = 7, step = 7;
  assert_int_equal(xsq_experimental_first_stable_maximum(r, 4, 500, 0, &m, &index, &step),
                   XSQ_ERR_NUMERIC);
  assert_true(m == 7.0);
  assert_int_equal(index, 7);
  assert_int_equal(step, 7);
}

static void test_spec_parse(void** state) {
  (void)state;
  xsq_env_spec* spec = NULL;
  const char* name = NULL;
  const char* key = NULL;
  const char* value = NULL;
  int32_t count = -1;
  CHECK_OK(xsq_experimental_env_spec_parse("cliffwalking", &spec));
  CHECK_OK(xsq_experimental_env_spec_name(spec, &name));
  assert_string_equal(name, "cliffwalking");
  CHECK_OK(xsq_experimental_env_spec_count(spec, &count));
  assert_int_equal(count, 0);
  CHECK_ERR(xsq_experimental_env_spec_value(spec, 0, &key, &value), XSQ_ERR_OUT_OF_RANGE,
            "xsq_experimental_env_spec_value", "index 0", "[0, 0)");
  xsq_experimental_env_spec_destroy(spec);

  /* A parameter without the prefix and one in full, in the order of the text. */
  CHECK_OK(xsq_experimental_env_spec_parse("frozenlake:slippery=false,env.frozenlake.max_steps=60",
                                           &spec));
  CHECK_OK(xsq_experimental_env_spec_name(spec, &name));
  assert_string_equal(name, "frozenlake");
  CHECK_OK(xsq_experimental_env_spec_count(spec, &count));
  assert_int_equal(count, 2);
  CHECK_OK(xsq_experimental_env_spec_value(spec, 0, &key, &value));
  assert_string_equal(key, "env.frozenlake.slippery");
  assert_string_equal(value, "false");
  CHECK_OK(xsq_experimental_env_spec_value(spec, 1, &key, NULL));
  assert_string_equal(key, "env.frozenlake.max_steps");
  CHECK_OK(xsq_experimental_env_spec_value(spec, 1, NULL, &value));
  assert_string_equal(value, "60");
  CHECK_ERR(xsq_experimental_env_spec_value(spec, 2, &key, &value), XSQ_ERR_OUT_OF_RANGE, "index 2",
            "[0, 2)");
  CHECK_ERR(xsq_experimental_env_spec_value(spec, -1, &key, &value), XSQ_ERR_OUT_OF_RANGE,
            "index -1");
  xsq_experimental_env_spec_destroy(spec);
  xsq_experimental_env_spec_destroy(NULL);

  /* The grid: its key, whatever its prefix, is one a configuration takes, and it makes the
   * environment at that cell size (scenario 2's states). */
  CHECK_OK(xsq_experimental_env_spec_parse("grid:cell_size=2", &spec));
  CHECK_OK(xsq_experimental_env_spec_value(spec, 0, &key, &value));
  xsq_config* cfg = NULL;
  xsq_env* env = NULL;
  int32_t n = 0;
  CHECK_OK(xsq_config_create(&cfg));
  CHECK_OK(xsq_config_set_from_string(cfg, key, value));
  CHECK_OK(xsq_env_create("grid", cfg, &env));
  CHECK_OK(xsq_env_num_states(env, &n));
  assert_int_equal(n, S2_STATES);
  xsq_env_destroy(env);
  xsq_config_destroy(cfg);
  xsq_experimental_env_spec_destroy(spec);
}

static void test_spec_parse_errors(void** state) {
  (void)state;
  xsq_env_spec* spec = (xsq_env_spec*)&spec; /* not overwritten on failure */
  xsq_env_spec* const sentinel = spec;
  CHECK_ERR(xsq_experimental_env_spec_parse(NULL, &spec), XSQ_ERR_NULL_ARGUMENT,
            "xsq_experimental_env_spec_parse", "'text'");
  CHECK_ERR(xsq_experimental_env_spec_parse("grid", NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  CHECK_ERR(xsq_experimental_env_spec_parse("nowhere:x=1", &spec), XSQ_ERR_UNKNOWN_NAME,
            "xsq_experimental_env_spec_parse", "spec 'nowhere:x=1'", "unknown environment",
            "cliffwalking");
  CHECK_ERR(xsq_experimental_env_spec_parse("cliffwalking:speed=3", &spec), XSQ_ERR_UNKNOWN_KEY,
            "spec 'cliffwalking:speed=3'", "speed", "max_steps");
  CHECK_ERR(xsq_experimental_env_spec_parse("cliffwalking:max_steps", &spec),
            XSQ_ERR_INVALID_ARGUMENT, "spec 'cliffwalking:max_steps'", "PARAM=VALUE");
  CHECK_ERR(xsq_experimental_env_spec_parse("cliffwalking:max_steps=5,max_steps=6", &spec),
            XSQ_ERR_INVALID_ARGUMENT, "max_steps", "twice");
  CHECK_ERR(xsq_experimental_env_spec_parse("cliffwalking:max_steps=abc", &spec),
            XSQ_ERR_WRONG_TYPE, "spec 'cliffwalking:max_steps=abc'", "env.cliffwalking.max_steps",
            "abc");
  assert_ptr_equal(spec, sentinel);
  const char* name = NULL;
  int32_t count = 0;
  CHECK_ERR(xsq_experimental_env_spec_name(NULL, &name), XSQ_ERR_NULL_ARGUMENT,
            "xsq_experimental_env_spec_name", "'spec'");
  CHECK_ERR(xsq_experimental_env_spec_count(NULL, &count), XSQ_ERR_NULL_ARGUMENT,
            "xsq_experimental_env_spec_count", "'spec'");
  CHECK_ERR(xsq_experimental_env_spec_value(NULL, 0, NULL, NULL), XSQ_ERR_NULL_ARGUMENT,
            "xsq_experimental_env_spec_value", "'spec'");
  xsq_env_spec* ok = NULL;
  CHECK_OK(xsq_experimental_env_spec_parse("taxi", &ok));
  CHECK_ERR(xsq_experimental_env_spec_name(ok, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  CHECK_ERR(xsq_experimental_env_spec_count(ok, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  xsq_experimental_env_spec_destroy(ok);
}

static int32_t max_steps_of(const xsq_env* env) {
  int32_t n = -1;
  CHECK_OK(xsq_env_max_steps(env, &n));
  return n;
}

static void test_env_create_spec(void** state) {
  (void)state;
  xsq_env* env = NULL;
  xsq_env* same = NULL;
  xsq_config* base = NULL;
  /* No base: the spec's values over the defaults, the same as xsq_env_create with them set. */
  CHECK_OK(xsq_experimental_env_create_spec("cliffwalking:max_steps=50", NULL, &env));
  assert_int_equal(max_steps_of(env), 50);
  CHECK_OK(xsq_config_create(&base));
  CHECK_OK(xsq_config_set_i64(base, "env.cliffwalking.max_steps", 50));
  CHECK_OK(xsq_env_create("cliffwalking", base, &same));
  int32_t a = 0, b = 0;
  CHECK_OK(xsq_env_num_states(env, &a));
  CHECK_OK(xsq_env_num_states(same, &b));
  assert_int_equal(a, b);
  xsq_env_destroy(env);
  xsq_env_destroy(same);
  /* A base that agrees, and a base's own keys, which apply. */
  CHECK_OK(xsq_experimental_env_create_spec("cliffwalking:max_steps=50", base, &env));
  assert_int_equal(max_steps_of(env), 50);
  xsq_env_destroy(env);
  CHECK_OK(xsq_experimental_env_create_spec("cliffwalking", base, &env));
  assert_int_equal(max_steps_of(env), 50);
  xsq_env_destroy(env);
  /* A base that disagrees: refused, naming the spec, the key and both values. */
  env = (xsq_env*)&env;
  xsq_env* const sentinel = env;
  CHECK_ERR(xsq_experimental_env_create_spec("cliffwalking:max_steps=60", base, &env),
            XSQ_ERR_INVALID_ARGUMENT, "xsq_experimental_env_create_spec",
            "spec 'cliffwalking:max_steps=60'", "env.cliffwalking.max_steps = 60",
            "base sets it to 50");
  assert_ptr_equal(env, sentinel);
  xsq_config_destroy(base);
  /* An integer set on a double key agrees with the same number written in the spec. */
  xsq_env_spec* spec = NULL;
  const char* slip = NULL;
  CHECK_OK(xsq_experimental_env_spec_parse("grid:slip=0", &spec));
  CHECK_OK(xsq_experimental_env_spec_value(spec, 0, &slip, NULL));
  CHECK_OK(xsq_config_create(&base));
  CHECK_OK(xsq_config_set_i64(base, slip, 0));
  CHECK_OK(xsq_experimental_env_create_spec("grid:slip=0", base, &env));
  xsq_env_destroy(env);
  CHECK_OK(xsq_config_set_f64(base, slip, 0.25));
  CHECK_ERR(xsq_experimental_env_create_spec("grid:slip=0", base, &env), XSQ_ERR_INVALID_ARGUMENT,
            "slip", "base sets it to 0.25");
  xsq_config_destroy(base);
  xsq_experimental_env_spec_destroy(spec);
  /* The parse errors and xsq_env_create's own. */
  CHECK_ERR(xsq_experimental_env_create_spec("cliffwalking:speed=3", NULL, &env),
            XSQ_ERR_UNKNOWN_KEY, "xsq_experimental_env_create_spec", "spec 'cliffwalking:speed=3'");
  CHECK_ERR(xsq_experimental_env_create_spec("mdp", NULL, &env), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_experimental_env_create_spec", "env.mdp.file");
  CHECK_ERR(xsq_experimental_env_create_spec(NULL, NULL, &env), XSQ_ERR_NULL_ARGUMENT, "'text'");
  CHECK_ERR(xsq_experimental_env_create_spec("grid", NULL, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_first_stable_maximum_by_hand),
      cmocka_unit_test(test_first_stable_maximum_windows),
      cmocka_unit_test(test_first_stable_maximum_errors),
      cmocka_unit_test(test_spec_parse),
      cmocka_unit_test(test_spec_parse_errors),
      cmocka_unit_test(test_env_create_spec),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
