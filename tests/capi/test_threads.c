/* Threads: the last error is per thread, distinct handles train concurrently with the same
 * results as one after the other, and so do agents on several threads sharing one callback
 * similarity (whose callback then runs concurrently). cmocka's asserts are used on the main thread
 * only: the worker threads record what they saw and the main thread checks it after joining them.
 */
/* This suite calls xsq_env_create_scenario (a fixture, or the function under test) and other
 * deprecated constructors, which are kept and must keep working: their warnings are silenced
 * here only. */
#define XSQ_NO_DEPRECATION_WARNINGS
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "capi_check.h"
#include "xsq/xsq.h"

/* ---------------------------------------------------------------------------------------------
 * The last error, per thread */

static pthread_barrier_t barrier;

typedef struct probe {
  int role;               /* 0: unknown key, 1: bad scenario, 2: no error at all */
  xsq_status status;      /* of the failing call */
  char after_error[256];  /* own message right after the error */
  char after_others[256]; /* own message after every thread made its error */
  char after_clear[256];  /* after the role-0 thread's successful call */
} probe;

static void copy_message(char* dst) {
  snprintf(dst, 256, "%s", xsq_last_error());
}

static void* error_thread(void* arg) {
  probe* p = arg;
  xsq_config* c = NULL;
  xsq_env* e = NULL;
  if (xsq_config_create(&c) != XSQ_OK) return NULL;
  pthread_barrier_wait(&barrier); /* 1: all threads ready */
  if (p->role == 0) {
    p->status = xsq_config_set_f64(c, "key.of.thread.a", 1.0);
  } else if (p->role == 1) {
    p->status = xsq_env_create_scenario(77, NULL, &e);
  } else {
    p->status = XSQ_OK;
  }
  copy_message(p->after_error);
  pthread_barrier_wait(&barrier); /* 2: every error made */
  copy_message(p->after_others);
  pthread_barrier_wait(&barrier); /* 3: every thread has read its message */
  if (p->role == 0) {
    double d = 0.0;
    (void)xsq_config_get_f64(c, "alpha", &d); /* succeeds: clears thread A's error only */
  }
  pthread_barrier_wait(&barrier); /* 4: thread A cleared */
  copy_message(p->after_clear);
  xsq_env_destroy(e);
  xsq_config_destroy(c);
  return NULL;
}

static void test_errors_stay_per_thread(void** state) {
  (void)state;
  /* The main thread has an error of its own, which the threads must not touch. */
  assert_int_equal(xsq_agent_create(NULL, NULL, NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  char main_msg[256];
  snprintf(main_msg, sizeof main_msg, "%s", xsq_last_error());
  assert_non_null(strstr(main_msg, "xsq_agent_create"));

  probe probes[3];
  pthread_t threads[3];
  memset(probes, 0, sizeof probes);
  assert_int_equal(pthread_barrier_init(&barrier, NULL, 3), 0);
  for (int k = 0; k < 3; ++k) {
    probes[k].role = k;
    assert_int_equal(pthread_create(&threads[k], NULL, error_thread, &probes[k]), 0);
  }
  for (int k = 0; k < 3; ++k) assert_int_equal(pthread_join(threads[k], NULL), 0);
  pthread_barrier_destroy(&barrier);

  /* Thread A: its unknown key, before and after thread B's error, then cleared by a success. */
  assert_int_equal(probes[0].status, XSQ_ERR_UNKNOWN_KEY);
  assert_non_null(strstr(probes[0].after_error, "xsq_config_set_f64"));
  assert_non_null(strstr(probes[0].after_error, "key.of.thread.a"));
  assert_string_equal(probes[0].after_others, probes[0].after_error);
  assert_string_equal(probes[0].after_clear, "");
  /* Thread B: its scenario, untouched by A's error and by A's clearing. */
  assert_true(probes[1].status == XSQ_ERR_OUT_OF_RANGE || probes[1].status == XSQ_ERR_UNKNOWN_NAME);
  assert_non_null(strstr(probes[1].after_error, "xsq_env_create_scenario"));
  assert_non_null(strstr(probes[1].after_error, "77"));
  assert_null(strstr(probes[1].after_error, "key.of.thread.a"));
  assert_string_equal(probes[1].after_others, probes[1].after_error);
  assert_string_equal(probes[1].after_clear, probes[1].after_error);
  /* Thread C made only successful calls: it sees "". */
  assert_string_equal(probes[2].after_error, "");
  assert_string_equal(probes[2].after_others, "");
  assert_string_equal(probes[2].after_clear, "");
  /* And the main thread still has its own. */
  assert_string_equal(xsq_last_error(), main_msg);
}

/* Many threads failing and succeeding in a loop, each with its own key in the message. */
enum { kHammerThreads = 4, kHammerRounds = 2000 };

typedef struct hammer {
  int id;
  int mismatches;
} hammer;

static void* hammer_thread(void* arg) {
  hammer* h = arg;
  xsq_config* c = NULL;
  if (xsq_config_create(&c) != XSQ_OK) {
    h->mismatches = -1;
    return NULL;
  }
  char key[64];
  snprintf(key, sizeof key, "unknown.key.of.thread.%d", h->id);
  for (int r = 0; r < kHammerRounds; ++r) {
    if (xsq_config_set_i64(c, key, r) != XSQ_ERR_UNKNOWN_KEY) ++h->mismatches;
    const char* msg = xsq_last_error();
    /* Must be exactly this thread's key ("...thread.1" is a prefix of "...thread.10"). */
    const char* hit = strstr(msg, key);
    if (hit == NULL || hit[strlen(key)] != '\'') ++h->mismatches;
    if (xsq_config_set_i64(c, "train.steps", r) != XSQ_OK) ++h->mismatches;
    if (xsq_last_error()[0] != '\0') ++h->mismatches;
  }
  xsq_config_destroy(c);
  return NULL;
}

static void test_errors_under_contention(void** state) {
  (void)state;
  pthread_t threads[kHammerThreads];
  hammer h[kHammerThreads];
  for (int k = 0; k < kHammerThreads; ++k) {
    h[k].id = k;
    h[k].mismatches = 0;
    assert_int_equal(pthread_create(&threads[k], NULL, hammer_thread, &h[k]), 0);
  }
  for (int k = 0; k < kHammerThreads; ++k) {
    assert_int_equal(pthread_join(threads[k], NULL), 0);
    assert_int_equal(h[k].mismatches, 0);
  }
}

/* ---------------------------------------------------------------------------------------------
 * Concurrent training */

/* A small user MDP (a corridor of 8 states, start 0, goal 7, slippery through `random`) so that a
 * callback environment is trained concurrently too. */
static int corridor_reset(void* user, uint64_t random, int32_t* out_state) {
  (void)user;
  (void)random;
  *out_state = 0;
  return 0;
}

static int corridor_step(void* user, int32_t state, int32_t action, uint64_t random,
                         int32_t* out_next_state, double* out_reward, int32_t* out_terminated) {
  (void)user;
  int32_t move = action == 1 ? 1 : -1;
  if (random % 10 == 0) move = -move; /* 10 % slip, reproducible from libxsq's stream */
  int32_t next = state + move;
  if (next < 0) next = 0;
  if (next > 7) next = 7;
  *out_next_state = next;
  *out_reward = next == 7 ? 10.0 : -1.0;
  *out_terminated = next == 7;
  return 0;
}

typedef struct job {
  int kind; /* 1..3: that scenario; 0: the corridor */
  int64_t seed;
  /* results */
  xsq_status status;
  double* q;
  size_t n;
  double curve[64];
  int points;
  double final_return;
} job;

static int record_point(void* user, int64_t step, double mean_return) {
  job* j = user;
  (void)step;
  if (j->points < 64) j->curve[j->points] = mean_return;
  ++j->points;
  return 0;
}

static void* run_job(void* arg) {
  job* j = arg;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  xsq_config* o = NULL;
  xsq_config* ac = NULL;
  j->status = XSQ_ERR_INTERNAL;
  if (j->kind > 0) {
    if (xsq_env_create_scenario(j->kind, NULL, &e) != XSQ_OK) goto done;
  } else {
    const double xs[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    const double ms[2] = {-1, 1};
    if (xsq_env_create_callbacks(8, 2, xs, 1, ms, 1, 40, corridor_reset, corridor_step, NULL, &e) !=
        XSQ_OK)
      goto done;
  }
  if (xsq_config_create(&o) != XSQ_OK || xsq_config_create(&ac) != XSQ_OK) goto done;
  if (xsq_config_set_i64(o, "train.steps", 15000) != XSQ_OK) goto done;
  if (xsq_config_set_i64(o, "train.eval_every", 1000) != XSQ_OK) goto done;
  if (xsq_config_set_i64(o, "train.seed", j->seed) != XSQ_OK) goto done;
  if (xsq_config_set_i64(ac, "epsilon.steps", 10000) != XSQ_OK) goto done;
  if (xsq_agent_create("q", e, ac, &a) != XSQ_OK) goto done;
  j->status = xsq_agent_train(a, e, o, record_point, j);
  if (j->status != XSQ_OK) goto done;
  j->status = xsq_agent_evaluate(a, e, 7, (uint64_t)j->seed, &j->final_return);
  if (j->status != XSQ_OK) goto done;
  j->status = xsq_agent_get_q(a, NULL, 0, &j->n);
  if (j->status != XSQ_OK) goto done;
  j->q = malloc(j->n * sizeof(double));
  if (j->q == NULL) {
    j->status = XSQ_ERR_OUT_OF_MEMORY;
    goto done;
  }
  j->status = xsq_agent_get_q(a, j->q, j->n, &j->n);
done:
  xsq_agent_destroy(a);
  xsq_config_destroy(ac);
  xsq_config_destroy(o);
  xsq_env_destroy(e);
  return NULL;
}

static void test_concurrent_training_matches_sequential(void** state) {
  (void)state;
  enum { kJobs = 4 };
  const int kinds[kJobs] = {1, 2, 0, 1};
  const int64_t seeds[kJobs] = {3, 4, 5, 6};
  job seq[kJobs], par[kJobs];
  memset(seq, 0, sizeof seq);
  memset(par, 0, sizeof par);
  for (int k = 0; k < kJobs; ++k) {
    seq[k].kind = par[k].kind = kinds[k];
    seq[k].seed = par[k].seed = seeds[k];
  }
  for (int k = 0; k < kJobs; ++k) run_job(&seq[k]);
  pthread_t threads[kJobs];
  for (int k = 0; k < kJobs; ++k)
    assert_int_equal(pthread_create(&threads[k], NULL, run_job, &par[k]), 0);
  for (int k = 0; k < kJobs; ++k) assert_int_equal(pthread_join(threads[k], NULL), 0);

  for (int k = 0; k < kJobs; ++k) {
    assert_int_equal(seq[k].status, XSQ_OK);
    assert_int_equal(par[k].status, XSQ_OK);
    assert_true(seq[k].n > 0);
    assert_int_equal(par[k].n, seq[k].n);
    assert_memory_equal(par[k].q, seq[k].q, seq[k].n * sizeof(double));
    assert_int_equal(seq[k].points, 16);
    assert_int_equal(par[k].points, seq[k].points);
    assert_memory_equal(par[k].curve, seq[k].curve, 16 * sizeof(double));
    assert_true(par[k].final_return == seq[k].final_return);
  }
  /* The two scenario-1 jobs differ only in their seed: different tables (the comparison above
   * is not vacuous). */
  assert_int_equal(seq[0].n, seq[3].n);
  assert_memory_not_equal(seq[0].q, seq[3].q, seq[0].n * sizeof(double));
  for (int k = 0; k < kJobs; ++k) {
    free(seq[k].q);
    free(par[k].q);
  }
}

/* ---------------------------------------------------------------------------------------------
 * One callback similarity shared by agents on several threads */

typedef struct shared_user {
  atomic_long evaluations;
  atomic_int destroyed;
} shared_user;

/* inverse_distance; reentrant (the only shared state is an atomic counter). */
static int shared_evaluate(void* user, const xsq_pair* p, const xsq_pair* batch, size_t n,
                           double* out) {
  shared_user* u = user;
  atomic_fetch_add(&u->evaluations, 1);
  for (size_t i = 0; i < n; ++i) {
    double ds = 0.0, da = 0.0;
    for (size_t k = 0; k < p->state_len; ++k)
      ds += (p->state[k] - batch[i].state[k]) * (p->state[k] - batch[i].state[k]);
    for (size_t k = 0; k < p->action_len; ++k)
      da += (p->action[k] - batch[i].action[k]) * (p->action[k] - batch[i].action[k]);
    out[i] = 1.0 / (sqrt(ds) + sqrt(da) + 1.0);
  }
  return 0;
}

static int shared_radius(void* user, double delta, double* out_radius) {
  (void)user;
  *out_radius = 1.0 / delta - 1.0;
  return 1;
}

static void shared_destroy(void* user) {
  atomic_fetch_add(&((shared_user*)user)->destroyed, 1);
}

typedef struct shared_job {
  const xsq_similarity* f;
  int64_t seed;
  xsq_status status;
  double q[S1_Q_LEN];
} shared_job;

static void* run_shared_job(void* arg) {
  shared_job* j = arg;
  xsq_env* e = NULL;
  xsq_agent* a = NULL;
  xsq_config* o = NULL;
  j->status = xsq_env_create_scenario(1, NULL, &e);
  if (j->status == XSQ_OK) j->status = xsq_config_create(&o);
  if (j->status == XSQ_OK) j->status = xsq_config_set_i64(o, "train.steps", 3000);
  if (j->status == XSQ_OK) j->status = xsq_config_set_i64(o, "train.eval_every", 0);
  if (j->status == XSQ_OK) j->status = xsq_config_set_i64(o, "train.seed", j->seed);
  if (j->status == XSQ_OK) j->status = xsq_agent_create_with_similarity("xsq", e, NULL, j->f, &a);
  if (j->status == XSQ_OK) j->status = xsq_agent_train(a, e, o, NULL, NULL);
  if (j->status == XSQ_OK) j->status = xsq_agent_get_q(a, j->q, S1_Q_LEN, NULL);
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_env_destroy(e);
  return NULL;
}

static void test_shared_callback_similarity_across_threads(void** state) {
  (void)state;
  enum { kJobs = 3 };
  shared_user u;
  atomic_init(&u.evaluations, 0);
  atomic_init(&u.destroyed, 0);
  xsq_similarity* f = NULL;
  assert_int_equal(xsq_similarity_create_callback("shared", shared_evaluate, shared_radius, &u,
                                                  shared_destroy, &f),
                   XSQ_OK);
  shared_job seq[kJobs], par[kJobs];
  memset(seq, 0, sizeof seq);
  memset(par, 0, sizeof par);
  for (int k = 0; k < kJobs; ++k) {
    seq[k].f = par[k].f = f;
    seq[k].seed = par[k].seed = 20 + k;
  }
  for (int k = 0; k < kJobs; ++k) run_shared_job(&seq[k]);
  const long sequential_calls = atomic_load(&u.evaluations);
  pthread_t threads[kJobs];
  for (int k = 0; k < kJobs; ++k)
    assert_int_equal(pthread_create(&threads[k], NULL, run_shared_job, &par[k]), 0);
  for (int k = 0; k < kJobs; ++k) assert_int_equal(pthread_join(threads[k], NULL), 0);
  for (int k = 0; k < kJobs; ++k) {
    assert_int_equal(seq[k].status, XSQ_OK);
    assert_int_equal(par[k].status, XSQ_OK);
    assert_memory_equal(par[k].q, seq[k].q, sizeof seq[k].q);
  }
  assert_true(sequential_calls > 0);
  assert_int_equal(atomic_load(&u.evaluations), 2 * sequential_calls);
  assert_memory_not_equal(seq[0].q, seq[1].q, sizeof seq[0].q);
  assert_int_equal(atomic_load(&u.destroyed), 0);
  xsq_similarity_destroy(f);
  assert_int_equal(atomic_load(&u.destroyed), 1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_errors_stay_per_thread),
      cmocka_unit_test(test_errors_under_contention),
      cmocka_unit_test(test_concurrent_training_matches_sequential),
      cmocka_unit_test(test_shared_callback_similarity_across_threads),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
