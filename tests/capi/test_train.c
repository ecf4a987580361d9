/* Training and evaluation from C: the in-library loop on scenario 1 with the protocol's defaults,
 * a user MDP given by callbacks, callback failures, early stopping, reproducibility, and
 * step-by-step learning through act/update with get_q/set_q. */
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

#include <cmocka.h>

#include "capi_check.h"
#include "xsq/xsq.h"

/* ---------------------------------------------------------------------------------------------
 * Helpers */

/* The evaluation curve, collected by the eval callback. */
typedef struct curve {
  int64_t step[256];
  double mean_return[256];
  int n;
  int stop_after; /* return non-zero on this call (1-based); 0 = never */
} curve;

static int record(void* user, int64_t step, double mean_return) {
  curve* c = user;
  if (c->n < 256) {
    c->step[c->n] = step;
    c->mean_return[c->n] = mean_return;
  }
  ++c->n;
  return (c->stop_after > 0 && c->n >= c->stop_after) ? 1 : 0;
}

static xsq_config* options(int64_t steps, int64_t eval_every, int64_t seed) {
  xsq_config* o = NULL;
  CHECK_OK(xsq_config_create(&o));
  CHECK_OK(xsq_config_set_i64(o, "train.steps", steps));
  CHECK_OK(xsq_config_set_i64(o, "train.eval_every", eval_every));
  CHECK_OK(xsq_config_set_i64(o, "train.seed", seed));
  return o;
}

static double* get_q(const xsq_agent* a, size_t* n) {
  CHECK_OK(xsq_agent_get_q(a, NULL, 0, n));
  double* q = malloc(*n * sizeof *q + 1);
  assert_non_null(q);
  CHECK_OK(xsq_agent_get_q(a, q, *n, n));
  return q;
}

static double optimum(const xsq_env* e) {
  double r = 0.0;
  CHECK_OK(xsq_env_solve(e, 0.99, NULL, 0, &r));
  return r;
}

/* A corridor MDP in C: states 0..5 in a line, start 0, goal 5 (+100, terminal), -1 a step;
 * action 0 moves left, 1 right (walls stop). Optimal return: 4 * -1 + 100 = 96. */
enum { kChain = 6 };

typedef struct chain {
  int64_t resets, steps;
  int64_t fail_step_at;  /* step call (1-based) that returns non-zero; 0 = never */
  int64_t fail_reset_at; /* reset call that returns non-zero */
  int64_t bad_state_at;  /* step call that returns an out-of-range next state */
  int32_t bad_state;
  int32_t bad_reset_state; /* != 0: reset returns this state */
  int nan_reward;          /* step returns a NaN reward */
  const char* reason;      /* != NULL: a failing callback says so (xsq_env_set_callback_error) */
  int reason_on_success;   /* every callback records `reason`, also when it succeeds */
  uint64_t randoms[64];    /* the random words given to reset */
} chain;

static int chain_reset(void* user, uint64_t random, int32_t* out_state) {
  chain* c = user;
  if (c->resets < 64) c->randoms[c->resets] = random;
  ++c->resets;
  if (c->reason != NULL && c->reason_on_success) xsq_env_set_callback_error(c->reason);
  if (c->fail_reset_at > 0 && c->resets == c->fail_reset_at) {
    if (c->reason != NULL) xsq_env_set_callback_error(c->reason);
    return -7;
  }
  *out_state = c->bad_reset_state != 0 ? c->bad_reset_state : 0;
  return 0;
}

static int chain_step(void* user, int32_t state, int32_t action, uint64_t random,
                      int32_t* out_next_state, double* out_reward, int32_t* out_terminated) {
  chain* c = user;
  (void)random;
  ++c->steps;
  if (c->reason != NULL && c->reason_on_success) xsq_env_set_callback_error(c->reason);
  if (c->fail_step_at > 0 && c->steps == c->fail_step_at) {
    if (c->reason != NULL) xsq_env_set_callback_error(c->reason);
    return 3;
  }
  int32_t next = action == 1 ? state + 1 : state - 1;
  if (next < 0) next = 0;
  if (next >= kChain) next = kChain - 1;
  *out_next_state = next;
  *out_reward = next == kChain - 1 ? 100.0 : -1.0;
  *out_terminated = next == kChain - 1;
  if (c->bad_state_at > 0 && c->steps == c->bad_state_at) *out_next_state = c->bad_state;
  if (c->nan_reward) *out_reward = NAN;
  return 0;
}

static xsq_env* chain_env(chain* c, int32_t max_steps) {
  double xs[kChain];
  for (int k = 0; k < kChain; ++k) xs[k] = k / (double)(kChain - 1);
  const double ms[2] = {-1.0, 1.0};
  xsq_env* e = NULL;
  CHECK_OK(
      xsq_env_create_callbacks(kChain, 2, xs, 1, ms, 1, max_steps, chain_reset, chain_step, c, &e));
  return e;
}

/* ---------------------------------------------------------------------------------------------
 * The in-library loop */

static void test_train_scenario1_defaults(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  curve* c = calloc(1, sizeof *c);
  assert_non_null(c);
  /* NULL options: 80,000 steps, an evaluation of 21 episodes every 500 and at the start, seed 0. */
  CHECK_OK(xsq_agent_train(a, e, NULL, record, c));
  assert_int_equal(c->n, 161);
  for (int k = 0; k < 161; ++k) {
    assert_int_equal(c->step[k], (int64_t)k * 500);
    assert_true(c->mean_return[k] >= -200.0 && c->mean_return[k] <= 100.0);
  }
  int64_t steps = 0;
  double eps = 0.0;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 80000);
  CHECK_OK(xsq_agent_epsilon(a, &eps));
  assert_float_equal(eps, 0.25, 1e-15);

  const double best = optimum(e);
  assert_float_equal(best, 94.0, 1e-9);
  assert_true(c->mean_return[0] < best); /* untrained: a random walk */
  double ret = 0.0;
  CHECK_OK(xsq_agent_evaluate(a, e, 21, 0, &ret));
  assert_float_equal(ret, best, 1e-9);
  CHECK_OK(xsq_agent_evaluate(a, e, 5, 12345, &ret));
  assert_float_equal(ret, best, 1e-9);
  assert_float_equal(c->mean_return[160], best, 1e-9);
  free(c);
  xsq_agent_destroy(a);
  xsq_env_destroy(e);
}

static void test_train_same_seed_same_table(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  xsq_agent* a[3] = {NULL, NULL, NULL};
  curve* c = calloc(3, sizeof *c);
  assert_non_null(c);
  const int64_t seeds[3] = {5, 5, 6};
  for (int k = 0; k < 3; ++k) {
    xsq_config* o = options(4000, 500, seeds[k]);
    CHECK_OK(xsq_agent_create("q", e, NULL, &a[k]));
    CHECK_OK(xsq_agent_train(a[k], e, o, record, &c[k]));
    xsq_config_destroy(o);
  }
  size_t n0 = 0, n1 = 0, n2 = 0;
  double* q0 = get_q(a[0], &n0);
  double* q1 = get_q(a[1], &n1);
  double* q2 = get_q(a[2], &n2);
  assert_int_equal(n0, S1_Q_LEN);
  assert_int_equal(n1, n0);
  assert_int_equal(n2, n0);
  assert_memory_equal(q0, q1, n0 * sizeof(double));
  assert_memory_not_equal(q0, q2, n0 * sizeof(double));
  assert_int_equal(c[0].n, 9);
  assert_int_equal(c[1].n, 9);
  assert_memory_equal(c[0].mean_return, c[1].mean_return, 9 * sizeof(double));
  /* Training again continues from the learnt table: not the same as a fresh run. */
  xsq_config* o = options(4000, 500, 5);
  CHECK_OK(xsq_agent_train(a[1], e, o, NULL, NULL));
  xsq_config_destroy(o);
  free(q1);
  q1 = get_q(a[1], &n1);
  assert_memory_not_equal(q0, q1, n0 * sizeof(double));
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(a[1], &steps));
  assert_int_equal(steps, 8000);
  free(q0);
  free(q1);
  free(q2);
  free(c);
  for (int k = 0; k < 3; ++k) xsq_agent_destroy(a[k]);
  xsq_env_destroy(e);
}

static void test_train_options(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  curve c;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));

  /* No evaluation at all. */
  memset(&c, 0, sizeof c);
  xsq_config* o = options(1000, 0, 0);
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, o, record, &c));
  assert_int_equal(c.n, 0);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);

  /* Not at the start, a budget that is not a multiple of the period. */
  memset(&c, 0, sizeof c);
  o = options(1250, 500, 0);
  CHECK_OK(xsq_config_set_bool(o, "train.eval_at_start", 0));
  CHECK_OK(xsq_config_set_i64(o, "train.eval_episodes", 1));
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, o, record, &c));
  assert_int_equal(c.n, 2);
  assert_int_equal(c.step[0], 500);
  assert_int_equal(c.step[1], 1000);
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 1250);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);

  /* Zero steps: one evaluation, nothing learnt. */
  memset(&c, 0, sizeof c);
  o = options(0, 500, 0);
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, o, record, &c));
  assert_int_equal(c.n, 1);
  assert_int_equal(c.step[0], 0);
  size_t n = 0;
  double* q = get_q(a, &n);
  for (size_t k = 0; k < n; ++k) assert_true(q[k] == 0.0);
  free(q);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);

  /* A NULL callback with evaluations on is fine. */
  o = options(1000, 100, 0);
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, o, NULL, NULL));
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 1000);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_env_destroy(e);
}

static void test_eval_callback_stops_early(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  curve c;
  memset(&c, 0, sizeof c);
  c.stop_after = 3; /* the evaluations at 0, 500, 1000; stop after the third */
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, NULL, record, &c));
  assert_int_equal(c.n, 3);
  assert_int_equal(c.step[2], 1000);
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 1000);
  xsq_agent_destroy(a);

  /* Stopping at the first (start) evaluation: no learning step at all. */
  memset(&c, 0, sizeof c);
  c.stop_after = 1;
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, NULL, record, &c));
  assert_int_equal(c.n, 1);
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 0);
  xsq_agent_destroy(a);
  xsq_env_destroy(e);
}

static void test_train_keeps_env_episode(void** state) {
  (void)state;
  /* Training and evaluation use their own episodes and streams: the handle's running episode
   * goes on as if nothing happened. */
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_f64(c, "env.grid.slip", 0.3));
  xsq_env* e1 = NULL;
  xsq_env* e2 = NULL;
  CHECK_OK(xsq_env_create_scenario(1, c, &e1));
  CHECK_OK(xsq_env_create_scenario(1, c, &e2));
  int32_t s1 = -1, s2 = -1;
  CHECK_OK(xsq_env_seed(e1, 9));
  CHECK_OK(xsq_env_seed(e2, 9));
  CHECK_OK(xsq_env_reset(e1, &s1));
  CHECK_OK(xsq_env_reset(e2, &s2));
  for (int t = 0; t < 10; ++t) {
    CHECK_OK(xsq_env_step(e1, t % 8, &s1, NULL, NULL, NULL));
    CHECK_OK(xsq_env_step(e2, t % 8, &s2, NULL, NULL, NULL));
  }
  xsq_agent* a = NULL;
  xsq_config* o = options(2000, 500, 3);
  double ret = 0.0;
  CHECK_OK(xsq_agent_create("q", e1, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e1, o, NULL, NULL));
  CHECK_OK(xsq_agent_evaluate(a, e1, 3, 1, &ret));
  for (int t = 0; t < 150; ++t) {
    int32_t d1 = 0, d2 = 0, tr1 = 0, tr2 = 0;
    CHECK_OK(xsq_env_step(e1, (t * 3) % 8, &s1, NULL, &d1, &tr1));
    CHECK_OK(xsq_env_step(e2, (t * 3) % 8, &s2, NULL, &d2, &tr2));
    assert_int_equal(s1, s2);
    assert_int_equal(d1, d2);
    assert_int_equal(tr1, tr2);
    if (d1 || tr1) {
      CHECK_OK(xsq_env_reset(e1, &s1));
      CHECK_OK(xsq_env_reset(e2, &s2));
    }
  }
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_config_destroy(c);
  xsq_env_destroy(e1);
  xsq_env_destroy(e2);
}

/* ---------------------------------------------------------------------------------------------
 * A user MDP */

static void test_callback_env_reset_step(void** state) {
  (void)state;
  chain c;
  memset(&c, 0, sizeof c);
  xsq_env* e = chain_env(&c, 50);
  int32_t v = 0;
  CHECK_OK(xsq_env_num_states(e, &v));
  assert_int_equal(v, kChain);
  CHECK_OK(xsq_env_num_actions(e, &v));
  assert_int_equal(v, 2);
  CHECK_OK(xsq_env_max_steps(e, &v));
  assert_int_equal(v, 50);
  double xs[kChain + 1];
  size_t len = 0;
  CHECK_OK(xsq_env_state_features(e, xs, kChain + 1, &len));
  assert_int_equal(len, kChain);
  assert_true(xs[0] == 0.0 && xs[5] == 1.0 && xs[2] == 0.4);

  int32_t s = -1, term = -1, trunc = -1;
  double r = 0.0;
  CHECK_OK(xsq_env_reset(e, &s));
  assert_int_equal(s, 0);
  assert_int_equal(c.resets, 1);
  for (int k = 1; k <= 5; ++k) {
    CHECK_OK(xsq_env_step(e, 1, &s, &r, &term, &trunc));
    assert_int_equal(s, k);
    assert_true(r == (k == 5 ? 100.0 : -1.0));
    assert_int_equal(term, k == 5);
    assert_int_equal(trunc, 0);
  }
  assert_int_equal(c.steps, 5);
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step");
  assert_int_equal(c.steps, 5); /* the callback was not called */
  CHECK_ERR(xsq_env_step(e, 2, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step");

  /* Truncation after max_steps. */
  CHECK_OK(xsq_env_reset(e, &s));
  for (int k = 1; k <= 50; ++k) {
    CHECK_OK(xsq_env_step(e, 0, &s, &r, &term, &trunc));
    assert_int_equal(trunc, k == 50);
  }
  CHECK_ERR(xsq_env_step(e, 0, &s, &r, &term, &trunc), XSQ_ERR_STATE, "xsq_env_step");
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_ERR(xsq_env_step(e, 2, &s, &r, &term, &trunc), XSQ_ERR_OUT_OF_RANGE, "xsq_env_step",
            "action");

  /* The random words given to the callbacks come from the handle's seeded stream. */
  memset(&c, 0, sizeof c);
  CHECK_OK(xsq_env_seed(e, 7));
  for (int k = 0; k < 4; ++k) CHECK_OK(xsq_env_reset(e, &s));
  uint64_t first[4];
  memcpy(first, c.randoms, sizeof first);
  assert_true(first[0] != first[1]);
  memset(&c, 0, sizeof c);
  CHECK_OK(xsq_env_seed(e, 7));
  for (int k = 0; k < 4; ++k) CHECK_OK(xsq_env_reset(e, &s));
  assert_memory_equal(first, c.randoms, sizeof first);
  memset(&c, 0, sizeof c);
  CHECK_OK(xsq_env_seed(e, 8));
  CHECK_OK(xsq_env_reset(e, &s));
  assert_true(c.randoms[0] != first[0]);
  xsq_env_destroy(e);
}

static void test_train_callback_env(void** state) {
  (void)state;
  chain c;
  memset(&c, 0, sizeof c);
  xsq_env* e = chain_env(&c, 50);
  xsq_agent* a = NULL;
  xsq_config* o = options(20000, 1000, 0);
  curve cv;
  memset(&cv, 0, sizeof cv);
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_train(a, e, o, record, &cv));
  assert_int_equal(cv.n, 21);
  assert_true(cv.mean_return[0] < 96.0); /* untrained: a random walk */
  assert_float_equal(cv.mean_return[20], 96.0, 1e-12);
  assert_true(c.steps >= 20000); /* training steps plus the evaluations' */
  assert_true(c.resets > 21);
  double ret = 0.0;
  CHECK_OK(xsq_agent_evaluate(a, e, 10, 99, &ret));
  assert_float_equal(ret, 96.0, 1e-12);
  /* Q prefers "right" everywhere but at the goal. */
  for (int32_t s = 0; s < kChain - 1; ++s) {
    double left = 0.0, right = 0.0;
    int32_t act = -1;
    CHECK_OK(xsq_agent_get_q_value(a, s, 0, &left));
    CHECK_OK(xsq_agent_get_q_value(a, s, 1, &right));
    assert_true(right > left);
    CHECK_OK(xsq_agent_act_greedy(a, s, &act));
    assert_int_equal(act, 1);
  }
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_env_destroy(e);
}

static void test_callback_failures(void** state) {
  (void)state;
  chain c;
  int32_t s = -1;
  double r = 0.0;
  xsq_agent* a = NULL;
  xsq_config* o = options(3000, 500, 0);

  /* A step callback returning non-zero, through step and through training. */
  memset(&c, 0, sizeof c);
  xsq_env* e = chain_env(&c, 50);
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  c.fail_step_at = 1;
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step", "callback",
            "returned 3");
  assert_int_equal(s, 0);
  c.steps = 0;
  c.fail_step_at = 200;
  CHECK_ERR(xsq_agent_train(a, e, o, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_agent_train", "callback",
            "returned 3");
  assert_int_equal(c.steps, 200); /* stopped at the failure */

  /* A failing callback's reason (xsq_env_set_callback_error) follows what failed; the next failure
   * without one has none, and a reason recorded by a callback that succeeded is not kept. */
  memset(&c, 0, sizeof c);
  c.reason = "the sensor is offline";
  c.fail_step_at = 2;
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step(e, 1, &s, &r, NULL, NULL));
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step",
            "step callback returned 3 for state 1, action 1: the sensor is offline");
  c.fail_reset_at = 2;
  CHECK_ERR(xsq_env_reset(e, &s), XSQ_ERR_CALLBACK, "xsq_env_reset",
            "reset callback returned -7: the sensor is offline");
  memset(&c, 0, sizeof c);
  c.fail_step_at = 1;
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step",
            "returned 3 for state 0, action 1");
  assert_null(strstr(xsq_last_error(), "sensor"));
  assert_true(xsq_last_error()[strlen(xsq_last_error()) - 1] == '1'); /* ends with the action */
  memset(&c, 0, sizeof c);
  c.reason = "stale";
  c.reason_on_success = 1;
  CHECK_OK(xsq_env_reset(e, &s)); /* records "stale", succeeds */
  c.reason = NULL;
  c.fail_step_at = 1;
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step", "returned 3");
  assert_null(strstr(xsq_last_error(), "stale"));
  xsq_env_set_callback_error(NULL); /* outside a callback: harmless */

  /* A reset callback returning non-zero. */
  memset(&c, 0, sizeof c);
  c.fail_reset_at = 1;
  CHECK_ERR(xsq_env_reset(e, &s), XSQ_ERR_CALLBACK, "xsq_env_reset", "callback", "-7");
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_STATE, "xsq_env_step");
  memset(&c, 0, sizeof c);
  c.fail_reset_at = 3;
  CHECK_ERR(xsq_agent_train(a, e, o, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_agent_train", "callback");
  double ret = 1.0;
  memset(&c, 0, sizeof c);
  c.fail_reset_at = 1;
  CHECK_ERR(xsq_agent_evaluate(a, e, 3, 0, &ret), XSQ_ERR_CALLBACK, "xsq_agent_evaluate",
            "callback");
  assert_true(ret == 1.0);

  /* Out-of-range states. */
  memset(&c, 0, sizeof c);
  c.bad_reset_state = kChain;
  CHECK_ERR(xsq_env_reset(e, &s), XSQ_ERR_CALLBACK, "xsq_env_reset", "reset callback", "6");
  c.bad_reset_state = -1;
  CHECK_ERR(xsq_env_reset(e, &s), XSQ_ERR_CALLBACK, "xsq_env_reset", "-1");
  CHECK_ERR(xsq_agent_train(a, e, o, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_agent_train");
  memset(&c, 0, sizeof c);
  CHECK_OK(xsq_env_reset(e, &s));
  c.bad_state_at = 1;
  c.bad_state = kChain;
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step",
            "step callback", "6");
  c.steps = 0;
  c.bad_state = -3;
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step", "-3");
  c.steps = 0;
  c.bad_state_at = 1000;
  c.bad_state = 100;
  CHECK_ERR(xsq_agent_train(a, e, o, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_agent_train", "100");

  /* A non-finite reward. */
  memset(&c, 0, sizeof c);
  c.nan_reward = 1;
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_ERR(xsq_env_step(e, 1, &s, &r, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_env_step", "reward");
  CHECK_ERR(xsq_agent_train(a, e, o, NULL, NULL), XSQ_ERR_CALLBACK, "xsq_agent_train", "reward");

  /* After the failures the environment works again. */
  memset(&c, 0, sizeof c);
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step(e, 1, &s, &r, NULL, NULL));
  assert_int_equal(s, 1);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_env_destroy(e);
}

/* ---------------------------------------------------------------------------------------------
 * Step by step */

static void test_step_by_step_training(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  int32_t ns = 0, na = 0;
  CHECK_OK(xsq_agent_num_states(a, &ns));
  CHECK_OK(xsq_agent_num_actions(a, &na));
  assert_int_equal(ns, S1_STATES);
  assert_int_equal(na, 8);
  CHECK_OK(xsq_env_seed(e, 1));
  CHECK_OK(xsq_agent_seed(a, 2));

  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  int64_t episodes = 0;
  for (int64_t t = 0; t < 80000; ++t) {
    double eps = -1.0;
    if (t == 0 || t == 25000 || t == 50000 || t == 70000) {
      CHECK_OK(xsq_agent_epsilon(a, &eps));
      const double want = t >= 50000 ? 0.25 : 1.0 - 0.75 * (double)t / 50000.0;
      assert_float_equal(eps, want, 1e-12);
      int64_t steps = -1;
      CHECK_OK(xsq_agent_steps(a, &steps));
      assert_int_equal(steps, t);
    }
    int32_t act = -1, next = -1, term = 0, trunc = 0;
    double r = 0.0;
    CHECK_OK(xsq_agent_act(a, s, &act));
    assert_true(act >= 0 && act < 8);
    CHECK_OK(xsq_env_step(e, act, &next, &r, &term, &trunc));
    /* A truncation is not a termination: it bootstraps. */
    CHECK_OK(xsq_agent_update(a, s, act, r, next, term));
    s = next;
    if (term || trunc) {
      CHECK_OK(xsq_env_reset(e, &s));
      ++episodes;
    }
  }
  assert_true(episodes > 100);
  double ret = 0.0;
  CHECK_OK(xsq_agent_evaluate(a, e, 21, 0, &ret));
  assert_float_equal(ret, optimum(e), 1e-9);

  /* act_greedy is the argmax of the table (when it is unique). */
  size_t n = 0;
  double* q = get_q(a, &n);
  for (int32_t st = 0; st < ns; ++st) {
    int32_t best = 0, ties = 0;
    for (int32_t b = 1; b < na; ++b)
      if (q[st * na + b] > q[st * na + best]) best = b;
    for (int32_t b = 0; b < na; ++b) ties += q[st * na + b] == q[st * na + best];
    if (ties != 1) continue;
    int32_t act = -1;
    CHECK_OK(xsq_agent_act_greedy(a, st, &act));
    assert_int_equal(act, best);
  }
  free(q);
  xsq_agent_destroy(a);
  xsq_env_destroy(e);
}

static void test_update_by_hand(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  xsq_config* c = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_f64(c, "alpha", 0.5));
  CHECK_OK(xsq_config_set_f64(c, "gamma", 0.9));
  CHECK_OK(xsq_agent_create("q", e, c, &a));
  double q[S1_Q_LEN];
  for (int k = 0; k < S1_Q_LEN; ++k) q[k] = 0.0;
  q[1 * 8 + 3] = 10.0; /* max of state 1 */
  q[1 * 8 + 4] = -5.0;
  CHECK_OK(xsq_agent_set_q(a, q, S1_Q_LEN));
  double v = 0.0;
  /* Not terminated (or truncated): y = r + gamma max Q(s', .) = -1 + 9 = 8; Q += 0.5 (8 - 0). */
  CHECK_OK(xsq_agent_update(a, 0, 2, -1.0, 1, 0));
  CHECK_OK(xsq_agent_get_q_value(a, 0, 2, &v));
  assert_float_equal(v, 4.0, 1e-12);
  /* Terminated: y = r. Q = 4 + 0.5 (100 - 4) = 52. */
  CHECK_OK(xsq_agent_update(a, 0, 2, 100.0, 1, 1));
  CHECK_OK(xsq_agent_get_q_value(a, 0, 2, &v));
  assert_float_equal(v, 52.0, 1e-12);
  /* Any non-zero `terminated` is true. */
  CHECK_OK(xsq_agent_update(a, 0, 2, 0.0, 1, 5));
  CHECK_OK(xsq_agent_get_q_value(a, 0, 2, &v));
  assert_float_equal(v, 26.0, 1e-12);
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 3);
  xsq_agent_destroy(a);
  xsq_config_destroy(c);
  xsq_env_destroy(e);
}

static void test_get_set_q(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  size_t n = 0;
  CHECK_OK(xsq_agent_get_q(a, NULL, 0, &n));
  assert_int_equal(n, S1_Q_LEN);
  double* zero = get_q(a, &n);
  for (size_t k = 0; k < n; ++k) assert_true(zero[k] == 0.0); /* zero-initialised */

  double in[S1_Q_LEN], out[S1_Q_LEN + 1];
  for (int k = 0; k < S1_Q_LEN; ++k) in[k] = (k % 17) * 0.25 - 1.0 + k * 1e-3;
  CHECK_OK(xsq_agent_set_q(a, in, S1_Q_LEN));
  out[S1_Q_LEN] = 123.0;
  CHECK_OK(xsq_agent_get_q(a, out, S1_Q_LEN + 1, &n));
  assert_int_equal(n, S1_Q_LEN);
  assert_memory_equal(in, out, sizeof in);
  assert_true(out[S1_Q_LEN] == 123.0);
  for (int32_t s = 0; s < S1_STATES; ++s) {
    for (int32_t b = 0; b < 8; ++b) {
      double v = 0.0;
      CHECK_OK(xsq_agent_get_q_value(a, s, b, &v));
      assert_true(v == in[s * 8 + b]); /* row-major: state-major */
    }
  }

  /* Rejected tables leave the table as it was. */
  double bad[S1_Q_LEN];
  memcpy(bad, in, sizeof bad);
  bad[3] = NAN;
  CHECK_ERR(xsq_agent_set_q(a, bad, S1_Q_LEN), XSQ_ERR_NUMERIC, "xsq_agent_set_q", "values[3]");
  bad[3] = 0.0;
  bad[300] = -INFINITY;
  CHECK_ERR(xsq_agent_set_q(a, bad, S1_Q_LEN), XSQ_ERR_NUMERIC, "xsq_agent_set_q", "values[300]");
  CHECK_ERR(xsq_agent_set_q(a, in, S1_Q_LEN - 1), XSQ_ERR_INVALID_ARGUMENT, "xsq_agent_set_q",
            "len");
  CHECK_ERR(xsq_agent_set_q(a, in, S1_Q_LEN + 1), XSQ_ERR_INVALID_ARGUMENT, "xsq_agent_set_q",
            "len");
  CHECK_ERR(xsq_agent_set_q(a, in, 0), XSQ_ERR_INVALID_ARGUMENT, "xsq_agent_set_q", "len");
  CHECK_OK(xsq_agent_get_q(a, out, S1_Q_LEN, &n));
  assert_memory_equal(in, out, sizeof in);
  free(zero);
  xsq_agent_destroy(a);
  xsq_env_destroy(e);
}

static void test_agent_seed(void** state) {
  (void)state;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  xsq_agent* b = NULL;
  xsq_config* c = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_i64(c, "seed", 11));
  CHECK_OK(xsq_agent_create("q", e, c, &a));
  CHECK_OK(xsq_agent_create("q", e, NULL, &b));
  int32_t x[200], y[200], z[200];
  /* epsilon is 1 at step 0: uniformly random actions from the agent's stream. */
  for (int k = 0; k < 200; ++k) CHECK_OK(xsq_agent_act(a, 0, &x[k]));
  CHECK_OK(xsq_agent_seed(b, 11)); /* the same as the key "seed" at creation */
  for (int k = 0; k < 200; ++k) CHECK_OK(xsq_agent_act(b, 0, &y[k]));
  assert_memory_equal(x, y, sizeof x);
  CHECK_OK(xsq_agent_seed(b, 12));
  for (int k = 0; k < 200; ++k) CHECK_OK(xsq_agent_act(b, 0, &z[k]));
  assert_memory_not_equal(x, z, sizeof x);
  int seen[8] = {0};
  for (int k = 0; k < 200; ++k) seen[x[k]] = 1;
  for (int k = 0; k < 8; ++k) assert_true(seen[k]);
  /* Greedy on an all-zero row: ties broken at random, so every action shows up. */
  int greedy_seen[8] = {0};
  for (int k = 0; k < 200; ++k) {
    int32_t act = -1;
    CHECK_OK(xsq_agent_act_greedy(a, 5, &act));
    greedy_seen[act] = 1;
  }
  for (int k = 0; k < 8; ++k) assert_true(greedy_seen[k]);
  xsq_agent_destroy(a);
  xsq_agent_destroy(b);
  xsq_config_destroy(c);
  xsq_env_destroy(e);
}

/* A seed of 2^64 - 1 given as text is the same seed as its two's-complement int64 and as
 * xsq_agent_seed(UINT64_MAX): the same actions, and the same training run. */
static void test_seed_text_is_the_uint64(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  xsq_config *text = NULL, *bits = NULL;
  CHECK_OK(xsq_config_create(&text));
  CHECK_OK(xsq_config_create(&bits));
  CHECK_OK(xsq_config_set_from_string(text, "seed", "18446744073709551615"));
  CHECK_OK(xsq_config_set_from_string(text, "train.seed", "18446744073709551615"));
  CHECK_OK(xsq_config_set_i64(bits, "seed", -1));
  CHECK_OK(xsq_config_set_i64(bits, "train.seed", -1));
  CHECK_OK(xsq_config_set_i64(text, "train.steps", 300));
  CHECK_OK(xsq_config_set_i64(bits, "train.steps", 300));
  xsq_agent *a = NULL, *b = NULL, *c = NULL;
  CHECK_OK(xsq_agent_create("q", e, text, &a));
  CHECK_OK(xsq_agent_create("q", e, bits, &b));
  CHECK_OK(xsq_agent_create("q", e, NULL, &c));
  CHECK_OK(xsq_agent_seed(c, UINT64_MAX));
  int32_t x[100], y[100], z[100];
  for (int k = 0; k < 100; ++k) {
    CHECK_OK(xsq_agent_act(a, 0, &x[k]));
    CHECK_OK(xsq_agent_act(b, 0, &y[k]));
    CHECK_OK(xsq_agent_act(c, 0, &z[k]));
  }
  assert_memory_equal(x, y, sizeof x);
  assert_memory_equal(x, z, sizeof x);
  CHECK_OK(xsq_agent_train(a, e, text, NULL, NULL));
  CHECK_OK(xsq_agent_train(b, e, bits, NULL, NULL));
  size_t n = 0, m = 0;
  double* qa = get_q(a, &n);
  double* qb = get_q(b, &m);
  assert_int_equal(n, m);
  assert_memory_equal(qa, qb, n * sizeof *qa);
  free(qa);
  free(qb);
  xsq_agent_destroy(a);
  xsq_agent_destroy(b);
  xsq_agent_destroy(c);
  xsq_config_destroy(text);
  xsq_config_destroy(bits);
  xsq_env_destroy(e);
}

/* An agent runs only on an environment of its own shape: evaluate is refused up front, as train
 * is, naming both shapes (a smaller environment used to give a return, a larger one failed
 * mid-episode on a state outside the table). */
static void test_evaluate_refuses_other_shape(void** state) {
  (void)state;
  xsq_env *s1 = NULL, *s3 = NULL, *cliff = NULL, *lake = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &s1));
  CHECK_OK(xsq_env_create_scenario(3, NULL, &s3));
  CHECK_OK(xsq_env_create("cliffwalking", NULL, &cliff));
  CHECK_OK(xsq_env_create("frozenlake", NULL, &lake));
  xsq_agent *big = NULL, *small = NULL, *walker = NULL;
  CHECK_OK(xsq_agent_create("q", s3, NULL, &big));
  CHECK_OK(xsq_agent_create("q", s1, NULL, &small));
  CHECK_OK(xsq_agent_create("q", cliff, NULL, &walker));
  double mean = 12345.0;
  CHECK_ERR(xsq_agent_evaluate(big, s1, 3, 0, &mean), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_agent_evaluate", "351 x 8", "39 states and 8 actions");
  CHECK_ERR(xsq_agent_evaluate(small, s3, 3, 0, &mean), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_agent_evaluate", "39 x 8", "351 states and 8 actions");
  CHECK_ERR(xsq_agent_evaluate(walker, lake, 3, 0, &mean), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_agent_evaluate", "48 x 4", "16 states and 4 actions");
  assert_true(mean == 12345.0); /* not written on failure */
  /* train refuses the same way. */
  CHECK_ERR(xsq_agent_train(big, s1, NULL, NULL, NULL), XSQ_ERR_INVALID_ARGUMENT, "xsq_agent_train",
            "351 x 8", "39 states and 8 actions");
  /* Its own shape still evaluates. */
  CHECK_OK(xsq_agent_evaluate(small, s1, 3, 0, &mean));
  xsq_agent_destroy(big);
  xsq_agent_destroy(small);
  xsq_agent_destroy(walker);
  xsq_env_destroy(s1);
  xsq_env_destroy(s3);
  xsq_env_destroy(cliff);
  xsq_env_destroy(lake);
}

/* Progress: called every progress_every steps; cancelling stops between two steps with
 * XSQ_ERR_CANCELLED and leaves the agent usable. The user pointer is shared by both callbacks:
 * the curve comes first, so that `record` reads it as its own. */
typedef struct progress {
  curve cv;
  int64_t step[64];
  int n;
  int cancel_at; /* return non-zero on this call (1-based); 0 = never */
} progress;

static int on_progress(void* user, int64_t step) {
  progress* p = user;
  if (p->n < 64) p->step[p->n] = step;
  ++p->n;
  return (p->cancel_at > 0 && p->n >= p->cancel_at) ? 1 : 0;
}

static void test_train_progress_and_cancel(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_scenario(1, NULL, &e));
  xsq_agent *a = NULL, *b = NULL;
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  CHECK_OK(xsq_agent_create("q", e, NULL, &b));
  xsq_config* o = options(4000, 500, 3);
  /* Not cancelled: the same table as xsq_agent_train, progress every 1000 steps. */
  progress p;
  memset(&p, 0, sizeof p);
  CHECK_OK(xsq_agent_train_progress(a, e, o, NULL, on_progress, 1000, &p));
  CHECK_OK(xsq_agent_train(b, e, o, NULL, NULL));
  assert_int_equal(p.n, 4);
  assert_int_equal(p.step[0], 1000);
  assert_int_equal(p.step[3], 4000);
  size_t na = 0, nb = 0;
  double* qa = get_q(a, &na);
  double* qb = get_q(b, &nb);
  assert_memory_equal(qa, qb, na * sizeof(double));
  free(qa);
  free(qb);
  /* No progress callback: progress_every is not read. */
  CHECK_OK(xsq_agent_train_progress(b, e, o, NULL, NULL, 0, NULL));
  /* Cancelled on the second call: after 2000 more steps, with eval callbacks still made. */
  int32_t needs = -1;
  CHECK_OK(xsq_agent_needs_next_action(a, &needs));
  assert_int_equal(needs, 0);
  progress c;
  memset(&c, 0, sizeof c);
  c.cancel_at = 2;
  CHECK_ERR(xsq_agent_train_progress(a, e, o, record, on_progress, 1000, &c), XSQ_ERR_CANCELLED,
            "xsq_agent_train_progress", "cancelled after 2000 steps");
  assert_int_equal(c.n, 2);
  assert_int_equal(c.cv.n, 5); /* at 0, 500, 1000, 1500, 2000 */
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 6000);
  int32_t action = -1;
  CHECK_OK(xsq_agent_act(a, 0, &action));
  CHECK_OK(xsq_agent_train_progress(a, e, o, NULL, on_progress, 1000, &p));
  CHECK_OK(xsq_agent_steps(a, &steps));
  assert_int_equal(steps, 10000);
  /* Errors. */
  CHECK_ERR(xsq_agent_train_progress(a, e, o, NULL, on_progress, 0, &p), XSQ_ERR_OUT_OF_RANGE,
            "xsq_agent_train_progress", "progress_every");
  CHECK_ERR(xsq_agent_train_progress(NULL, e, o, NULL, NULL, 1, NULL), XSQ_ERR_NULL_ARGUMENT,
            "'agent'");
  CHECK_ERR(xsq_agent_train_progress(a, NULL, o, NULL, NULL, 1, NULL), XSQ_ERR_NULL_ARGUMENT,
            "'env'");
  CHECK_ERR(xsq_agent_needs_next_action(NULL, &needs), XSQ_ERR_NULL_ARGUMENT, "'agent'");
  CHECK_ERR(xsq_agent_needs_next_action(a, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  xsq_config_destroy(o);
  xsq_agent_destroy(a);
  xsq_agent_destroy(b);
  xsq_env_destroy(e);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_train_scenario1_defaults),
      cmocka_unit_test(test_train_same_seed_same_table),
      cmocka_unit_test(test_train_options),
      cmocka_unit_test(test_eval_callback_stops_early),
      cmocka_unit_test(test_train_keeps_env_episode),
      cmocka_unit_test(test_callback_env_reset_step),
      cmocka_unit_test(test_train_callback_env),
      cmocka_unit_test(test_callback_failures),
      cmocka_unit_test(test_step_by_step_training),
      cmocka_unit_test(test_update_by_hand),
      cmocka_unit_test(test_get_set_q),
      cmocka_unit_test(test_agent_seed),
      cmocka_unit_test(test_evaluate_refuses_other_shape),
      cmocka_unit_test(test_seed_text_is_the_uint64),
      cmocka_unit_test(test_train_progress_and_cancel),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
