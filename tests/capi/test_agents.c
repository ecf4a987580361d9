/* The similarity-based agents from C: every algorithm by name, trained through the in-library loop
 * and step by step (with and without the next action: xsq_agent_update_next), on a built-in
 * scenario and on a callback MDP; a bad key or value named in the error; an unknown plugin name
 * named in the error; a plugin returning NaN stopping training with XSQ_ERR_NUMERIC and a message,
 * the table left as it was.
 *
 * The NaN plugin is the fixture libxsq_nan.so ("nan_fixture") of tests/plugins. Its path is
 * XSQ_TEST_NAN_PLUGIN (environment) when set, else <XSQ_TEST_PLUGIN_FIXTURE_DIR>/behave/ when that
 * macro is defined, else ../tests/plugins/fixtures/behave/ beside this executable's folder (the
 * build tree's layout); when it is not there, that test is skipped. */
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
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "capi_check.h"
#include "xsq/xsq.h"

static const char* const kAlgorithms[] = {"q", "qlsmooth_act", "qlsmooth_obs", "qs", "xsq"};
enum { kNumAlgorithms = 5 };

/* ---------------------------------------------------------------------------------------------
 * A callback MDP: a chain of 6 states, action 0 left, 1 right, 2 stay; entering state 5 gives +10
 * and terminates, every other step -1. Features: x(s) = s / 5, m(a) = the move. */

enum { kChain = 6 };

static int chain_reset(void* user, uint64_t random, int32_t* out_state) {
  (void)user;
  (void)random;
  *out_state = 0;
  return 0;
}

static int chain_step(void* user, int32_t state, int32_t action, uint64_t random, int32_t* out_next,
                      double* out_reward, int32_t* out_terminated) {
  (void)random;
  int64_t* calls = (int64_t*)user;
  ++*calls;
  int32_t next = state + (action == 0 ? -1 : action == 1 ? 1 : 0);
  if (next < 0) next = 0;
  *out_next = next;
  *out_terminated = next == kChain - 1;
  *out_reward = next == kChain - 1 ? 10.0 : -1.0;
  return 0;
}

static xsq_env* chain_env(int64_t* calls) {
  double xs[kChain];
  const double ms[3] = {-1.0, 1.0, 0.0};
  for (int i = 0; i < kChain; ++i) xs[i] = i / 5.0;
  xsq_env* env = NULL;
  CHECK_OK(
      xsq_env_create_callbacks(kChain, 3, xs, 1, ms, 1, 50, chain_reset, chain_step, calls, &env));
  return env;
}

static size_t table_size(const xsq_agent* a) {
  size_t n = 0;
  CHECK_OK(xsq_agent_get_q(a, NULL, 0, &n));
  return n;
}

/* A configuration for `algorithm` whose similarity-based agents visibly propagate. */
static xsq_config* agent_config(void) {
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_str(c, "similarity", "inverse_distance"));
  CHECK_OK(xsq_config_set_f64(c, "epsilon.start", 0.5));
  CHECK_OK(xsq_config_set_str(c, "epsilon.schedule", "constant"));
  return c;
}

/* ---------------------------------------------------------------------------------------------
 * Tests */

/* The shipped algorithms come first, in documentation order; an algorithm added later (one more
 * registered file) follows them, so this test does not change when one is added. */
static void test_algorithm_names(void** state) {
  (void)state;
  const int32_t n = xsq_agent_algorithm_count();
  assert_true(n >= kNumAlgorithms);
  for (int32_t i = 0; i < kNumAlgorithms; ++i)
    assert_string_equal(xsq_agent_algorithm_name(i), kAlgorithms[i]);
  for (int32_t i = 0; i < n; ++i) assert_non_null(xsq_agent_algorithm_name(i));
  assert_null(xsq_agent_algorithm_name(n));
  assert_null(xsq_agent_algorithm_name(-1));
}

/* Every algorithm trains through the in-library loop on scenario 1 (the protocol's defaults
 * otherwise) and gives the same table again for the same seed. */
static void test_each_algorithm_trains_on_a_scenario(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 3000));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 1000));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_episodes", 3));
  double first_tables[kNumAlgorithms][S1_Q_LEN];
  for (int i = 0; i < kNumAlgorithms; ++i) {
    for (int rep = 0; rep < 2; ++rep) {
      xsq_agent* a = NULL;
      CHECK_OK(xsq_agent_create(kAlgorithms[i], env, NULL, &a));
      CHECK_OK(xsq_agent_train(a, env, opts, NULL, NULL));
      int64_t steps = 0;
      CHECK_OK(xsq_agent_steps(a, &steps));
      assert_int_equal(steps, 3000);
      assert_int_equal(table_size(a), S1_Q_LEN);
      double q[S1_Q_LEN];
      CHECK_OK(xsq_agent_get_q(a, q, S1_Q_LEN, NULL));
      if (rep == 0) {
        memcpy(first_tables[i], q, sizeof q);
      } else {
        assert_memory_equal(first_tables[i], q, sizeof q);
      }
      xsq_agent_destroy(a);
    }
  }
  /* The algorithms differ from one another (each one is really selected). */
  for (int i = 1; i < kNumAlgorithms; ++i)
    assert_memory_not_equal(first_tables[0], first_tables[i], sizeof first_tables[0]);
  xsq_config_destroy(opts);
  xsq_env_destroy(env);
}

/* Every algorithm trains on a callback MDP, through the loop and step by step (act/update). */
static void test_each_algorithm_on_a_callback_env(void** state) {
  (void)state;
  int64_t calls = 0;
  xsq_env* env = chain_env(&calls);
  xsq_config* cfg = agent_config();
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 2000));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 500));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_episodes", 2));
  for (int i = 0; i < kNumAlgorithms; ++i) {
    xsq_agent* a = NULL;
    CHECK_OK(xsq_agent_create(kAlgorithms[i], env, cfg, &a));
    calls = 0;
    CHECK_OK(xsq_agent_train(a, env, opts, NULL, NULL));
    assert_true(calls >= 2000);
    double mean = 0.0;
    CHECK_OK(xsq_agent_evaluate(a, env, 3, 1, &mean));
    assert_true(mean == 6.0); /* 5 moves right: -1 * 4 + 10, learned by every agent */

    /* Step by step on a fresh agent through the environment's own episode. */
    xsq_agent* b = NULL;
    CHECK_OK(xsq_agent_create(kAlgorithms[i], env, cfg, &b));
    CHECK_OK(xsq_agent_seed(b, 3));
    int32_t s = 0;
    CHECK_OK(xsq_env_reset(env, &s));
    for (int t = 0; t < 500; ++t) {
      int32_t act = 0, next = 0, terminated = 0, truncated = 0;
      double r = 0.0;
      CHECK_OK(xsq_agent_act(b, s, &act));
      CHECK_OK(xsq_env_step(env, act, &next, &r, &terminated, &truncated));
      CHECK_OK(xsq_agent_update(b, s, act, r, next, terminated));
      s = next;
      if (terminated || truncated) CHECK_OK(xsq_env_reset(env, &s));
    }
    int64_t steps = 0;
    CHECK_OK(xsq_agent_steps(b, &steps));
    assert_int_equal(steps, 500);
    double q = 0.0;
    CHECK_OK(xsq_agent_get_q_value(b, 4, 1, &q));
    assert_true(q > 0.0); /* the step into the goal was learned */
    xsq_agent_destroy(b);
    xsq_agent_destroy(a);
  }
  xsq_config_destroy(opts);
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

/* xsq_agent_update_next: for every (off-policy) algorithm, the same steps with the next action
 * given (greedy or not) give the same table as xsq_agent_update; a next action out of range, a NULL
 * agent and bad ids are refused with their status and a message naming the argument, the table
 * left as it was. */
static void test_update_with_next_action(void** state) {
  (void)state;
  int64_t calls = 0;
  xsq_env* env = chain_env(&calls);
  xsq_config* cfg = agent_config();
  for (int i = 0; i < kNumAlgorithms; ++i) {
    xsq_agent* plain = NULL;
    xsq_agent* with_next = NULL;
    CHECK_OK(xsq_agent_create(kAlgorithms[i], env, cfg, &plain));
    CHECK_OK(xsq_agent_create(kAlgorithms[i], env, cfg, &with_next));
    CHECK_OK(xsq_agent_seed(plain, 5));
    int32_t s = 0;
    CHECK_OK(xsq_env_reset(env, &s));
    int32_t act = 0;
    CHECK_OK(xsq_agent_act(plain, s, &act));
    for (int t = 0; t < 300; ++t) {
      int32_t next = 0, terminated = 0, truncated = 0, next_act = -1;
      double r = 0.0;
      CHECK_OK(xsq_env_step(env, act, &next, &r, &terminated, &truncated));
      if (!terminated) CHECK_OK(xsq_agent_act(plain, next, &next_act));
      CHECK_OK(xsq_agent_update(plain, s, act, r, next, terminated));
      CHECK_OK(xsq_agent_update_next(with_next, s, act, r, next, terminated, next_act, t % 2));
      s = next;
      act = next_act;
      if (terminated || truncated) {
        CHECK_OK(xsq_env_reset(env, &s));
        CHECK_OK(xsq_agent_act(plain, s, &act));
      }
    }
    double qa[kChain * 3], qb[kChain * 3];
    CHECK_OK(xsq_agent_get_q(plain, qa, kChain * 3, NULL));
    CHECK_OK(xsq_agent_get_q(with_next, qb, kChain * 3, NULL));
    assert_memory_equal(qa, qb, sizeof qa);
    int64_t steps = 0;
    CHECK_OK(xsq_agent_steps(with_next, &steps));
    assert_int_equal(steps, 300);

    /* Errors: nothing changes. */
    CHECK_ERR(xsq_agent_update_next(with_next, 1, 1, -1.0, 2, 0, 3, 0), XSQ_ERR_OUT_OF_RANGE,
              "xsq_agent_update_next", "next_action", "3");
    CHECK_ERR(xsq_agent_update_next(with_next, 1, 1, -1.0, 2, 0, -2, 0), XSQ_ERR_OUT_OF_RANGE,
              "xsq_agent_update_next", "next_action", "-2");
    CHECK_ERR(xsq_agent_update_next(with_next, 1, 7, -1.0, 2, 0, 0, 0), XSQ_ERR_OUT_OF_RANGE,
              "xsq_agent_update_next", "action");
    CHECK_ERR(xsq_agent_update_next(with_next, 1, 1, -1.0, kChain, 0, 0, 0), XSQ_ERR_OUT_OF_RANGE,
              "xsq_agent_update_next", "next_state");
    CHECK_ERR(xsq_agent_update_next(with_next, 1, 1, NAN, 2, 0, 0, 0), XSQ_ERR_NUMERIC,
              "xsq_agent_update_next", "reward");
    CHECK_ERR(xsq_agent_update_next(NULL, 1, 1, -1.0, 2, 0, 0, 0), XSQ_ERR_NULL_ARGUMENT,
              "xsq_agent_update_next", "agent");
    CHECK_OK(xsq_agent_get_q(with_next, qb, kChain * 3, NULL));
    assert_memory_equal(qa, qb, sizeof qa);
    CHECK_OK(xsq_agent_steps(with_next, &steps));
    assert_int_equal(steps, 300);
    xsq_agent_destroy(with_next);
    xsq_agent_destroy(plain);
  }
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

/* One hand-checked XSQ step from C: on the chain with delta 0.8, a step (1, right) -> 2 with
 * reward -1 from a zero table gives y = -1 and moves (1, right) to -0.1 and its neighbours (the
 * pairs with f >= 0.8: same action, state 0 or 2, f = 1/1.2) by beta_clip * (y - 0), beta =
 * 0.1 * (1/1.2) * 1 / (1 + 1e-5). */
static void test_xsq_step_by_hand(void** state) {
  (void)state;
  int64_t calls = 0;
  xsq_env* env = chain_env(&calls);
  xsq_config* cfg = agent_config();
  CHECK_OK(xsq_config_set_str(cfg, "xsq.threshold", "constant"));
  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create("xsq", env, cfg, &a));
  CHECK_OK(xsq_agent_update(a, 1, 1, -1.0, 2, 0));
  double q[kChain * 3];
  CHECK_OK(xsq_agent_get_q(a, q, kChain * 3, NULL));
  const double beta = 0.1 * (1.0 / 1.2) * 1.0 / (1.0 + 1e-5);
  assert_true(fabs(q[1 * 3 + 1] - -0.1) < 1e-15);
  assert_true(fabs(q[0 * 3 + 1] - -beta) < 1e-12);
  assert_true(fabs(q[2 * 3 + 1] - -beta) < 1e-12);
  for (int i = 0; i < kChain * 3; ++i) {
    if (i == 1 * 3 + 1 || i == 0 * 3 + 1 || i == 2 * 3 + 1) continue;
    assert_true(q[i] == 0.0);
  }
  xsq_agent_destroy(a);
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

static void test_bad_key_or_value_is_named(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_ERR(xsq_config_set_f64(c, "xsq.sim_clip", 0.4), XSQ_ERR_UNKNOWN_KEY, "xsq.sim_clip");
  CHECK_ERR(xsq_config_set_str(c, "xsq.clip", "high"), XSQ_ERR_WRONG_TYPE, "xsq.clip");

  struct {
    const char* algorithm;
    const char* key;
    const char* text;
    xsq_status want;
  } cases[] = {
      {"xsq", "xsq.clip", "1.5", XSQ_ERR_OUT_OF_RANGE},
      {"xsq", "xsq.iota", "0", XSQ_ERR_OUT_OF_RANGE},
      {"xsq", "xsq.delta", "1.2", XSQ_ERR_OUT_OF_RANGE},
      {"xsq", "xsq.threshold", "cosine", XSQ_ERR_INVALID_ARGUMENT},
      {"xsq", "xsq.threshold.steps", "-3", XSQ_ERR_OUT_OF_RANGE},
      {"xsq", "xsq.propagation", "both", XSQ_ERR_INVALID_ARGUMENT},
      {"qs", "neighbours.mode", "kdtree", XSQ_ERR_INVALID_ARGUMENT},
      {"qs", "neighbours.cache_mb", "-1", XSQ_ERR_OUT_OF_RANGE},
      {"qlsmooth_obs", "smooth.beta", "2", XSQ_ERR_OUT_OF_RANGE},
      {"qlsmooth_act", "smooth.delta_a", "-1", XSQ_ERR_OUT_OF_RANGE},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    xsq_config* bad = NULL;
    CHECK_OK(xsq_config_create(&bad));
    /* Refused where it is set; the configuration keeps the key's default, so the agent is made. */
    CHECK_ERR(xsq_config_set_from_string(bad, cases[i].key, cases[i].text), cases[i].want,
              "xsq_config_set_from_string", cases[i].key);
    xsq_agent* a = NULL;
    CHECK_OK(xsq_agent_create(cases[i].algorithm, env, bad, &a));
    xsq_agent_destroy(a);
    xsq_config_destroy(bad);
  }
  xsq_config_destroy(c);
  xsq_env_destroy(env);
}

static void test_unknown_plugin_is_named(void** state) {
  (void)state;
  xsq_env* env = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &env));
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_str(c, "similarity", "no_such_similarity"));
  xsq_agent* a = NULL;
  CHECK_ERR(xsq_agent_create("xsq", env, c, &a), XSQ_ERR_UNKNOWN_NAME, "no_such_similarity",
            "similarity");
  assert_null(a);
  CHECK_ERR(xsq_agent_create("qs", env, c, &a), XSQ_ERR_UNKNOWN_NAME, "no_such_similarity");
  /* The algorithms without a similarity do not read the key. */
  CHECK_OK(xsq_agent_create("qlsmooth_act", env, c, &a));
  xsq_agent_destroy(a);
  /* A bad plugin parameter is the plugin's error, naming the parameter. */
  CHECK_OK(xsq_config_set_str(c, "similarity", "gaussian"));
  CHECK_OK(xsq_config_set_str(c, "similarity.params", "sigma=2"));
  a = NULL;
  CHECK_ERR(xsq_agent_create("xsq", env, c, &a), XSQ_ERR_PLUGIN_CREATE, "sigma");
  xsq_config_destroy(c);
  xsq_env_destroy(env);
}

static int nan_plugin_path(char* out, size_t len) {
  const char* env = getenv("XSQ_TEST_NAN_PLUGIN");
  if (env != NULL && env[0] != '\0') {
    snprintf(out, len, "%s", env);
    return access(out, R_OK) == 0;
  }
#ifdef XSQ_TEST_PLUGIN_FIXTURE_DIR
  snprintf(out, len, "%s/behave/libxsq_nan.so", XSQ_TEST_PLUGIN_FIXTURE_DIR);
#else
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return 0;
  exe[n] = '\0';
  char* slash = strrchr(exe, '/');
  if (slash == NULL) return 0;
  *slash = '\0';
  snprintf(out, len, "%s/../tests/plugins/fixtures/behave/libxsq_nan.so", exe);
#endif
  return access(out, R_OK) == 0;
}

/* A plugin that returns NaN: training stops with XSQ_ERR_NUMERIC naming the plugin; the table,
 * the step count and further use of the agent are intact. */
static void test_nan_plugin_stops_training(void** state) {
  (void)state;
  char path[4200];
  if (!nan_plugin_path(path, sizeof path)) {
    print_message("libxsq_nan.so not found (%s): skipped\n", path);
    skip();
  }
  xsq_registry* reg = NULL;
  CHECK_OK(xsq_registry_default(&reg));
  CHECK_OK(xsq_registry_load(reg, path));

  int64_t calls = 0;
  xsq_env* env = chain_env(&calls);
  xsq_config* cfg = agent_config();
  CHECK_OK(xsq_config_set_str(cfg, "similarity", "nan_fixture"));
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 100));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 0));
  const char* algorithms[] = {"xsq", "qs"};
  for (int i = 0; i < 2; ++i) {
    xsq_agent* a = NULL;
    CHECK_OK(xsq_agent_create(algorithms[i], env, cfg, &a));
    double before[kChain * 3];
    for (int k = 0; k < kChain * 3; ++k) before[k] = 0.25 * k;
    CHECK_OK(xsq_agent_set_q(a, before, kChain * 3));
    CHECK_ERR(xsq_agent_train(a, env, opts, NULL, NULL), XSQ_ERR_NUMERIC, "xsq_agent_train",
              "nan_fixture");
    double after[kChain * 3];
    CHECK_OK(xsq_agent_get_q(a, after, kChain * 3, NULL));
    assert_memory_equal(before, after, sizeof before);
    int64_t steps = -1;
    CHECK_OK(xsq_agent_steps(a, &steps));
    assert_int_equal(steps, 0);
    /* A single update fails the same way and changes nothing. */
    CHECK_ERR(xsq_agent_update(a, 1, 1, -1.0, 2, 0), XSQ_ERR_NUMERIC, "xsq_agent_update",
              "nan_fixture");
    CHECK_OK(xsq_agent_get_q(a, after, kChain * 3, NULL));
    assert_memory_equal(before, after, sizeof before);
    for (int k = 0; k < kChain * 3; ++k) assert_true(isfinite(after[k]));
    xsq_agent_destroy(a);
  }
  xsq_config_destroy(opts);
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

/* The one-step TD rules by name: each trains through the loop (the same table twice); SARSA by hand
 * through xsq_agent_update_next, and refused without the next action. */
static void test_td_algorithms_by_name(void** state) {
  (void)state;
  static const char* const kTd[] = {"sarsa",     "expected_sarsa",     "double_q",
                                    "xsq_sarsa", "xsq_expected_sarsa", "xsq_double_q"};
  int64_t calls = 0;
  xsq_env* env = chain_env(&calls);
  xsq_config* cfg = agent_config();
  xsq_config* opts = NULL;
  CHECK_OK(xsq_config_create(&opts));
  CHECK_OK(xsq_config_set_i64(opts, "train.steps", 500));
  CHECK_OK(xsq_config_set_i64(opts, "train.eval_every", 0));
  for (size_t i = 0; i < sizeof kTd / sizeof kTd[0]; ++i) {
    double q[2][kChain * 3];
    for (int rep = 0; rep < 2; ++rep) {
      xsq_agent* a = NULL;
      CHECK_OK(xsq_agent_create(kTd[i], env, cfg, &a));
      CHECK_OK(xsq_agent_train(a, env, opts, NULL, NULL));
      CHECK_OK(xsq_agent_get_q(a, q[rep], kChain * 3, NULL));
      xsq_agent_destroy(a);
    }
    assert_memory_equal(q[0], q[1], sizeof q[0]);
    int nonzero = 0;
    for (int k = 0; k < kChain * 3; ++k) nonzero += q[0][k] != 0.0;
    assert_true(nonzero > 0);
  }
  xsq_agent* s = NULL;
  CHECK_OK(xsq_agent_create("sarsa", env, cfg, &s));
  CHECK_ERR(xsq_agent_update(s, 1, 1, -1.0, 2, 0), XSQ_ERR_INVALID_ARGUMENT, "next_action");
  CHECK_OK(xsq_agent_update_next(s, 2, 0, 4.0, 3, 1, -1, 0)); /* terminal: Q(2,0) = 0.1 * 4 */
  CHECK_OK(xsq_agent_update_next(s, 1, 1, -1.0, 2, 0, 0, 1)); /* y = -1 + 0.99 * Q(2,0) */
  double q[kChain * 3];
  CHECK_OK(xsq_agent_get_q(s, q, kChain * 3, NULL));
  assert_true(fabs(q[2 * 3 + 0] - 0.4) < 1e-15);
  assert_true(fabs(q[1 * 3 + 1] - 0.1 * (-1.0 + 0.99 * 0.4)) < 1e-15);
  xsq_agent_destroy(s);
  xsq_config_destroy(opts);
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_algorithm_names),
      cmocka_unit_test(test_each_algorithm_trains_on_a_scenario),
      cmocka_unit_test(test_each_algorithm_on_a_callback_env),
      cmocka_unit_test(test_xsq_step_by_hand),
      cmocka_unit_test(test_update_with_next_action),
      cmocka_unit_test(test_bad_key_or_value_is_named),
      cmocka_unit_test(test_unknown_plugin_is_named),
      cmocka_unit_test(test_nan_plugin_stops_training),
      cmocka_unit_test(test_td_algorithms_by_name),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
