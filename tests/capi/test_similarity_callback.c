/* Similarity functions from callbacks (xsq_similarity_create_callback) and agents given a
 * similarity handle (xsq_agent_create_with_similarity): a callback computing inverse_distance gives
 * the plugin's values and, trained on scenario 3 with the same seed, bit-identical Q-tables for
 * XSQ-Learning and QS-Learning; the contract check runs on callbacks; the error paths (NULL
 * callback, a value out of [0, 1], NaN, a failing evaluate or radius callback) give their status
 * and a message naming the callback, and an agent's failed step writes no Q-value; the user data's
 * destroy callback runs exactly once, also on failure and when agents share the instance.
 *
 * The plugin side uses the shipped inverse_distance plugin through the process-wide registry (found
 * beside libxsq.so in the build tree). */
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
 * Callbacks. `user` is a struct probe: what the callback should do, and what it saw. */

enum behaviour { kInverseDistance, kOutOfRange, kNaN, kFail, kAsymmetric };

typedef struct probe {
  enum behaviour behaviour;
  int64_t evaluations; /* calls of evaluate */
  int destroyed;       /* calls of destroy */
  int radius_rc;       /* what radius returns: 1 (the bound), 0 (none) or -1 (failure) */
} probe;

static double sqdist(const double* a, const double* b, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return s;
}

/* inverse_distance with parts=both, written as the plugin computes it. */
static int cb_evaluate(void* user, const xsq_pair* p, const xsq_pair* batch, size_t n,
                       double* out) {
  probe* pr = (probe*)user;
  ++pr->evaluations;
  if (pr->behaviour == kFail) {
    xsq_similarity_set_callback_error("the model server is down");
    return 7;
  }
  for (size_t i = 0; i < n; ++i) {
    double d = 0.0;
    d += sqrt(sqdist(p->state, batch[i].state, p->state_len));
    d += sqrt(sqdist(p->action, batch[i].action, p->action_len));
    out[i] = 1.0 / (d + 1.0);
    if (pr->behaviour == kAsymmetric && p->state_len > 0 && p->state[0] < batch[i].state[0])
      out[i] *= 0.5;
  }
  if (n > 1 && pr->behaviour == kOutOfRange) out[1] = 1.5;
  if (n > 1 && pr->behaviour == kNaN) out[1] = NAN;
  return 0;
}

static int cb_radius(void* user, double delta, double* out_radius) {
  probe* pr = (probe*)user;
  if (pr->radius_rc < 0) {
    xsq_similarity_set_callback_error("no radius today");
    return -1;
  }
  if (pr->radius_rc == 0) return 0;
  *out_radius = 1.0 / delta - 1.0;
  return 1;
}

static void cb_destroy(void* user) {
  ++((probe*)user)->destroyed;
}

static xsq_similarity* callback_similarity(const char* name, probe* pr) {
  xsq_similarity* f = NULL;
  CHECK_OK(xsq_similarity_create_callback(name, cb_evaluate, cb_radius, pr, cb_destroy, &f));
  return f;
}

static xsq_similarity* plugin_similarity(void) {
  xsq_registry* reg = NULL;
  CHECK_OK(xsq_registry_default(&reg));
  xsq_similarity* f = NULL;
  CHECK_OK(xsq_similarity_create(reg, "inverse_distance", "", &f));
  return f;
}

/* ---------------------------------------------------------------------------------------------
 * Tests */

/* Values, name and radius bound equal the plugin's. */
static void test_values_equal_the_plugin(void** state) {
  (void)state;
  probe pr = {kInverseDistance, 0, 0, 1};
  xsq_similarity* cb = callback_similarity("my_inverse_distance", &pr);
  xsq_similarity* pl = plugin_similarity();
  const char* name = NULL;
  CHECK_OK(xsq_similarity_name(cb, &name));
  assert_string_equal(name, "my_inverse_distance");

  const double x[4][2] = {{0.0, 0.0}, {0.1, 0.2}, {1.0, -3.0}, {0.5, 0.5}};
  const double m[2] = {1.0, 0.0};
  const double m2[2] = {0.0, 1.0};
  const xsq_pair p = {x[0], 2, m, 2};
  xsq_pair batch[4];
  for (int i = 0; i < 4; ++i) {
    batch[i].state = x[i];
    batch[i].state_len = 2;
    batch[i].action = i % 2 ? m2 : m;
    batch[i].action_len = 2;
  }
  double a[4], b[4];
  CHECK_OK(xsq_similarity_evaluate(cb, &p, batch, 4, a));
  CHECK_OK(xsq_similarity_evaluate(pl, &p, batch, 4, b));
  assert_memory_equal(a, b, sizeof a);
  assert_int_equal(pr.evaluations, 1);
  CHECK_OK(xsq_similarity_evaluate(cb, &p, batch, 0, a)); /* n = 0: no call */
  assert_int_equal(pr.evaluations, 1);

  int32_t has_a = 0, has_b = 0;
  double ra = 0.0, rb = 0.0;
  CHECK_OK(xsq_similarity_radius(cb, 0.25, &has_a, &ra));
  CHECK_OK(xsq_similarity_radius(pl, 0.25, &has_b, &rb));
  assert_int_equal(has_a, 1);
  assert_int_equal(has_b, 1);
  assert_true(ra == rb); /* both widened the same way */

  xsq_similarity_destroy(pl);
  assert_int_equal(pr.destroyed, 0);
  xsq_similarity_destroy(cb);
  assert_int_equal(pr.destroyed, 1);
}

/* XSQ-Learning and QS-Learning on scenario 3, trained with the same seed: the callback similarity
 * gives the same Q-table bits as the inverse_distance plugin, by name and by handle alike. */
static void test_training_is_bit_identical_to_the_plugin(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(3, NULL, &env));
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 4000));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 0));
  CHECK_OK(xsq_config_set_i64(opts, "train.seed", 11));
  xsq_config* named = NULL; /* the plugin by name */
  CHECK_OK(xsq_config_create(&named));
  CHECK_OK(xsq_config_set_str(named, "similarity", "inverse_distance"));
  CHECK_OK(xsq_config_set_i64(named, "seed", 5));
  xsq_config* given = NULL; /* the similarity given as a handle */
  CHECK_OK(xsq_config_create(&given));
  CHECK_OK(xsq_config_set_i64(given, "seed", 5));

  size_t n = 0;
  const char* algorithms[] = {"xsq", "qs"};
  for (int k = 0; k < 2; ++k) {
    probe pr = {kInverseDistance, 0, 0, 1};
    xsq_similarity* cb = callback_similarity("cb_inverse_distance", &pr);
    xsq_similarity* pl = plugin_similarity();
    xsq_agent* agents[3] = {NULL, NULL, NULL};
    CHECK_OK(xsq_agent_create(algorithms[k], env, named, &agents[0]));
    CHECK_OK(xsq_agent_create_with_similarity(algorithms[k], env, given, pl, &agents[1]));
    CHECK_OK(xsq_agent_create_with_similarity(algorithms[k], env, given, cb, &agents[2]));
    xsq_similarity_destroy(cb); /* the agent keeps it */
    xsq_similarity_destroy(pl);
    assert_int_equal(pr.destroyed, 0);
    CHECK_OK(xsq_agent_get_q(agents[0], NULL, 0, &n));
    double* q[3];
    for (int i = 0; i < 3; ++i) {
      CHECK_OK(xsq_agent_train(agents[i], env, opts, NULL, NULL));
      q[i] = test_malloc(n * sizeof(double));
      CHECK_OK(xsq_agent_get_q(agents[i], q[i], n, NULL));
    }
    assert_true(pr.evaluations > 0);
    assert_memory_equal(q[0], q[1], n * sizeof(double));
    assert_memory_equal(q[0], q[2], n * sizeof(double));
    int moved = 0; /* training did something */
    for (size_t i = 0; i < n; ++i) moved |= q[0][i] != 0.0;
    assert_true(moved);
    for (int i = 0; i < 3; ++i) {
      test_free(q[i]);
      xsq_agent_destroy(agents[i]);
    }
    assert_int_equal(pr.destroyed, 1);
  }
  xsq_config_destroy(given);
  xsq_config_destroy(named);
  xsq_config_destroy(opts);
  xsq_env_destroy(env);
}

/* The contract check works on a callback: inverse_distance passes; an asymmetric function and one
 * out of [0, 1] are violations naming the callback. */
static void test_contract_check(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  probe good = {kInverseDistance, 0, 0, 1};
  xsq_similarity* f = callback_similarity("good", &good);
  CHECK_OK(xsq_similarity_check_env(f, env, 200, 1));
  const double xs[3] = {0.0, 0.5, 1.0}, ms[2] = {0.0, 1.0};
  CHECK_OK(xsq_similarity_check(f, xs, 3, 1, ms, 2, 1, 50, 2));
  xsq_similarity_destroy(f);

  probe asym = {kAsymmetric, 0, 0, 1};
  f = callback_similarity("lopsided", &asym);
  CHECK_ERR(xsq_similarity_check_env(f, env, 200, 1), XSQ_ERR_PLUGIN_CONTRACT,
            "xsq_similarity_check_env", "similarity callback 'lopsided'", "symmetry");
  xsq_similarity_destroy(f);

  probe high = {kOutOfRange, 0, 0, 1};
  f = callback_similarity("too_high", &high);
  CHECK_ERR(xsq_similarity_check_env(f, env, 200, 1), XSQ_ERR_PLUGIN_CONTRACT,
            "similarity callback 'too_high'", "range", "1.5");
  xsq_similarity_destroy(f);
  assert_int_equal(good.destroyed + asym.destroyed + high.destroyed, 3);
  xsq_env_destroy(env);
}

/* Refused creations: the status, a message naming the argument, and destroy called once. */
static void test_create_errors_destroy_once(void** state) {
  (void)state;
  probe pr = {kInverseDistance, 0, 0, 1};
  xsq_similarity* f = NULL;
  CHECK_ERR(xsq_similarity_create_callback("x", NULL, NULL, &pr, cb_destroy, &f),
            XSQ_ERR_NULL_ARGUMENT, "xsq_similarity_create_callback", "'evaluate'");
  assert_int_equal(pr.destroyed, 1);
  assert_null(f);
  CHECK_ERR(xsq_similarity_create_callback("x", cb_evaluate, NULL, &pr, cb_destroy, NULL),
            XSQ_ERR_NULL_ARGUMENT, "'out'");
  assert_int_equal(pr.destroyed, 2);
  char long_name[80];
  memset(long_name, 'a', sizeof long_name - 1);
  long_name[sizeof long_name - 1] = '\0';
  CHECK_ERR(xsq_similarity_create_callback(long_name, cb_evaluate, NULL, &pr, cb_destroy, &f),
            XSQ_ERR_INVALID_ARGUMENT, "'name'", "64");
  assert_int_equal(pr.destroyed, 3);
  /* A radius callback failing at creation (the bound query) fails the creation. */
  pr.radius_rc = -1;
  CHECK_ERR(xsq_similarity_create_callback("r", cb_evaluate, cb_radius, &pr, cb_destroy, &f),
            XSQ_ERR_CALLBACK, "similarity callback 'r'", "radius", "no radius today");
  assert_int_equal(pr.destroyed, 4);
  assert_null(f);
  /* Radius 0 means no bound; no radius callback means none either; NULL name and destroy. */
  pr.radius_rc = 0;
  f = callback_similarity(NULL, &pr);
  int32_t has = 1;
  double r = -1.0;
  CHECK_OK(xsq_similarity_radius(f, 0.5, &has, &r));
  assert_int_equal(has, 0);
  assert_true(r == 0.0);
  const char* name = NULL;
  CHECK_OK(xsq_similarity_name(f, &name));
  assert_string_equal(name, "callback");
  xsq_similarity_destroy(f);
  assert_int_equal(pr.destroyed, 5);
  CHECK_OK(xsq_similarity_create_callback("", cb_evaluate, NULL, NULL, NULL, &f));
  CHECK_OK(xsq_similarity_radius(f, 0.5, &has, &r));
  assert_int_equal(has, 0);
  xsq_similarity_destroy(f);
  /* A radius that declared a bound and then fails. */
  pr.radius_rc = 1;
  f = callback_similarity("flaky", &pr);
  pr.radius_rc = -1;
  CHECK_ERR(xsq_similarity_radius(f, 0.5, &has, &r), XSQ_ERR_CALLBACK, "xsq_similarity_radius",
            "similarity callback 'flaky'", "no radius today");
  pr.radius_rc = 0;
  CHECK_ERR(xsq_similarity_radius(f, 0.5, &has, &r), XSQ_ERR_PLUGIN_CONTRACT, "flaky",
            "declared a radius bound");
  xsq_similarity_destroy(f);
  assert_int_equal(pr.destroyed, 6);
}

/* Direct evaluation: out of range, NaN and a failing callback, each named. */
static void test_evaluate_errors(void** state) {
  (void)state;
  const double x0[1] = {0.0}, x1[1] = {0.25}, m[1] = {1.0};
  const xsq_pair p = {x0, 1, m, 1};
  const xsq_pair batch[2] = {{x0, 1, m, 1}, {x1, 1, m, 1}};
  double out[2];
  probe pr = {kOutOfRange, 0, 0, 1};
  xsq_similarity* f = callback_similarity("too_high", &pr);
  CHECK_ERR(xsq_similarity_evaluate(f, &p, batch, 2, out), XSQ_ERR_NUMERIC,
            "xsq_similarity_evaluate", "similarity callback 'too_high'", "returned 1.5",
            "outside [0, 1]", "pair 1 of a batch of 2", "p = (state [0], action [1])",
            "q = (state [0.25], action [1])");
  pr.behaviour = kNaN;
  CHECK_ERR(xsq_similarity_evaluate(f, &p, batch, 2, out), XSQ_ERR_NUMERIC,
            "similarity callback 'too_high' returned nan", "pair 1", "q = (state [0.25]");
  pr.behaviour = kFail;
  CHECK_ERR(xsq_similarity_evaluate(f, &p, batch, 2, out), XSQ_ERR_CALLBACK,
            "similarity callback 'too_high'", "evaluate returned 7", "p = (state [0], action [1])",
            "the model server is down");
  pr.behaviour = kInverseDistance;
  CHECK_OK(xsq_similarity_evaluate(f, &p, batch, 2, out));
  xsq_similarity_destroy(f);
  assert_int_equal(pr.destroyed, 1);
}

static int silent_failure(void* user, const xsq_pair* p, const xsq_pair* batch, size_t n,
                          double* out) {
  (void)user;
  (void)p;
  (void)batch;
  (void)n;
  (void)out;
  return -1;
}

/* A failure without a message still says who failed. */
static void test_failure_without_message(void** state) {
  (void)state;
  xsq_similarity* f = NULL;
  CHECK_OK(xsq_similarity_create_callback("mute", silent_failure, NULL, NULL, NULL, &f));
  const double x[1] = {0.0};
  const xsq_pair p = {x, 1, x, 1};
  double out[1];
  CHECK_ERR(xsq_similarity_evaluate(f, &p, &p, 1, out), XSQ_ERR_CALLBACK,
            "similarity callback 'mute'", "evaluate returned -1", "the callback gave no reason");
  xsq_similarity_destroy(f);
}

/* An agent's step with a callback that breaks the rules: XSQ_ERR_NUMERIC or XSQ_ERR_CALLBACK
 * naming the callback, the Q-table and the step count unchanged, for training and single steps. */
static void test_agent_step_stops_before_writing(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 100));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 0));
  xsq_config* brute = NULL; /* every pair scanned: the bad value is met on the first step */
  CHECK_OK(xsq_config_create(&brute));
  CHECK_OK(xsq_config_set_str(brute, "neighbours.mode", "brute"));
  const enum behaviour bad[3] = {kOutOfRange, kNaN, kFail};
  const xsq_status want[3] = {XSQ_ERR_NUMERIC, XSQ_ERR_NUMERIC, XSQ_ERR_CALLBACK};
  const char* algorithms[] = {"xsq", "qs"};
  for (int k = 0; k < 2; ++k) {
    for (int b = 0; b < 3; ++b) {
      probe pr = {bad[b], 0, 0, 1};
      xsq_similarity* f = callback_similarity("bad_one", &pr);
      xsq_agent* a = NULL;
      CHECK_OK(xsq_agent_create_with_similarity(algorithms[k], env, brute, f, &a));
      size_t n = 0;
      CHECK_OK(xsq_agent_get_q(a, NULL, 0, &n));
      double* before = test_malloc(n * sizeof(double));
      double* after = test_malloc(n * sizeof(double));
      for (size_t i = 0; i < n; ++i) before[i] = 0.001 * (double)i;
      CHECK_OK(xsq_agent_set_q(a, before, n));
      CHECK_ERR(xsq_agent_train(a, env, opts, NULL, NULL), want[b], "xsq_agent_train",
                "similarity callback 'bad_one'");
      CHECK_OK(xsq_agent_get_q(a, after, n, NULL));
      assert_memory_equal(before, after, n * sizeof(double));
      int64_t steps = -1;
      CHECK_OK(xsq_agent_steps(a, &steps));
      assert_int_equal(steps, 0);
      CHECK_ERR(xsq_agent_update(a, 3, 1, -1.0, 4, 0), want[b], "xsq_agent_update",
                "similarity callback 'bad_one'");
      CHECK_OK(xsq_agent_get_q(a, after, n, NULL));
      assert_memory_equal(before, after, n * sizeof(double));
      test_free(before);
      test_free(after);
      xsq_agent_destroy(a);
      xsq_similarity_destroy(f);
      assert_int_equal(pr.destroyed, 1);
    }
  }
  xsq_config_destroy(brute);
  xsq_config_destroy(opts);
  xsq_env_destroy(env);
}

/* xsq_agent_create_with_similarity: NULL arguments, and a configuration that also names a
 * similarity, are refused; an algorithm without a similarity ignores the handle. */
static void test_agent_create_with_similarity_errors(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  probe pr = {kInverseDistance, 0, 0, 1};
  xsq_similarity* f = callback_similarity("mine", &pr);
  xsq_agent* a = NULL;
  CHECK_ERR(xsq_agent_create_with_similarity("xsq", env, NULL, NULL, &a), XSQ_ERR_NULL_ARGUMENT,
            "xsq_agent_create_with_similarity", "'similarity'");
  CHECK_ERR(xsq_agent_create_with_similarity("xsq", env, NULL, f, NULL), XSQ_ERR_NULL_ARGUMENT,
            "'out'");
  xsq_config* cfg = NULL;
  CHECK_OK(xsq_config_create(&cfg));
  CHECK_OK(xsq_config_set_str(cfg, "similarity", "gaussian"));
  CHECK_ERR(xsq_agent_create_with_similarity("xsq", env, cfg, f, &a), XSQ_ERR_INVALID_ARGUMENT,
            "configuration key 'similarity' is set ('gaussian')", "'mine'");
  xsq_config_destroy(cfg);
  CHECK_OK(xsq_config_create(&cfg));
  CHECK_OK(xsq_config_set_str(cfg, "similarity.params", "sigma_s=2"));
  CHECK_ERR(xsq_agent_create_with_similarity("qs", env, cfg, f, &a), XSQ_ERR_INVALID_ARGUMENT,
            "'similarity.params'");
  xsq_config_destroy(cfg);
  CHECK_ERR(xsq_agent_create_with_similarity("nope", env, NULL, f, &a), XSQ_ERR_UNKNOWN_NAME,
            "nope");
  assert_null(a);
  CHECK_OK(xsq_agent_create_with_similarity("q", env, NULL, f, &a));
  xsq_agent_destroy(a);
  assert_int_equal(pr.evaluations, 0);
  xsq_similarity_destroy(f);
  assert_int_equal(pr.destroyed, 1);
  xsq_env_destroy(env);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_values_equal_the_plugin),
      cmocka_unit_test(test_training_is_bit_identical_to_the_plugin),
      cmocka_unit_test(test_contract_check),
      cmocka_unit_test(test_create_errors_destroy_once),
      cmocka_unit_test(test_evaluate_errors),
      cmocka_unit_test(test_failure_without_message),
      cmocka_unit_test(test_agent_step_stops_before_writing),
      cmocka_unit_test(test_agent_create_with_similarity_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
