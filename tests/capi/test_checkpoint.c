/* Agent checkpoints through the C ABI: for every algorithm, xsq_agent_train(40,000) +
 * xsq_agent_save + xsq_agent_load + xsq_agent_train_resume(40,000) equals xsq_agent_train(80,000)
 * bit for bit (Q-table and curve) on slippery frozenlake and on a grid with env.grid.slip; the
 * error paths (NULL arguments, missing, foreign, truncated files, another environment, no run to
 * resume, the similarity handle) name what is wrong. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "capi_check.h"
#include "xsq/xsq.h"

enum { kMaxPoints = 256 };

typedef struct curve {
  int64_t step[kMaxPoints];
  double mean[kMaxPoints];
  int n;
} curve;

static int record(void* user, int64_t step, double mean_return) {
  curve* c = user;
  if (c->n < kMaxPoints) {
    c->step[c->n] = step;
    c->mean[c->n] = mean_return;
  }
  ++c->n;
  return 0;
}

static xsq_config* train_options(int64_t steps) {
  xsq_config* o = NULL;
  CHECK_OK(xsq_config_create(&o));
  CHECK_OK(xsq_config_set_i64(o, "train.steps", steps));
  CHECK_OK(xsq_config_set_i64(o, "train.eval_every", 2000));
  CHECK_OK(xsq_config_set_i64(o, "train.eval_episodes", 3));
  CHECK_OK(xsq_config_set_i64(o, "train.seed", 3));
  return o;
}

static double* q_of(const xsq_agent* a, size_t* n) {
  CHECK_OK(xsq_agent_get_q(a, NULL, 0, n));
  double* q = malloc(*n * sizeof *q);
  assert_non_null(q);
  CHECK_OK(xsq_agent_get_q(a, q, *n, n));
  return q;
}

static void path_in_tmp(char* buf, size_t len, const char* name) {
  snprintf(buf, len, "/tmp/xsq_capi_ckpt_%ld_%s", (long)getpid(), name);
}

static xsq_env* slippery_env(const char* which) {
  xsq_env* env = NULL;
  if (strcmp(which, "grid") == 0) {
    xsq_config* c = NULL;
    CHECK_OK(xsq_config_create(&c));
    CHECK_OK(xsq_config_set_f64(c, "env.grid.slip", 0.2));
    CHECK_OK(xsq_env_create("grid", c, &env));
    xsq_config_destroy(c);
  } else {
    CHECK_OK(xsq_env_create("frozenlake", NULL, &env));
  }
  return env;
}

static void resume_equals_one_run(const char* algorithm, const char* env_name) {
  xsq_env* env = slippery_env(env_name);
  xsq_config* cfg = NULL;
  CHECK_OK(xsq_config_create(&cfg));
  CHECK_OK(xsq_config_set_i64(cfg, "seed", 8));
  xsq_config* o80 = train_options(80000);
  xsq_config* o40 = train_options(40000);

  xsq_agent* whole = NULL;
  CHECK_OK(xsq_agent_create(algorithm, env, cfg, &whole));
  curve whole_curve = {{0}, {0}, 0};
  CHECK_OK(xsq_agent_train(whole, env, o80, record, &whole_curve));

  xsq_agent* first = NULL;
  CHECK_OK(xsq_agent_create(algorithm, env, cfg, &first));
  curve split = {{0}, {0}, 0};
  CHECK_OK(xsq_agent_train(first, env, o40, record, &split));
  char path[256];
  path_in_tmp(path, sizeof path, "resume.xsqckpt");
  CHECK_OK(xsq_agent_save(first, path));
  xsq_agent_destroy(first);
  xsq_agent* loaded = NULL;
  CHECK_OK(xsq_agent_load(path, env, &loaded));
  const char* name = NULL;
  CHECK_OK(xsq_agent_algorithm(loaded, &name));
  assert_string_equal(name, algorithm);
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(loaded, &steps));
  assert_int_equal(steps, 40000);
  CHECK_OK(xsq_agent_train_resume(loaded, env, 40000, record, NULL, 0, &split));

  assert_int_equal(split.n, whole_curve.n);
  assert_int_equal(whole_curve.n, 41);
  for (int i = 0; i < split.n; ++i) {
    assert_int_equal(split.step[i], whole_curve.step[i]);
    assert_memory_equal(&split.mean[i], &whole_curve.mean[i], sizeof(double));
  }
  size_t n1 = 0, n2 = 0;
  double* q1 = q_of(whole, &n1);
  double* q2 = q_of(loaded, &n2);
  assert_int_equal(n1, n2);
  if (memcmp(q1, q2, n1 * sizeof *q1) != 0) {
    print_error("%s on %s: the Q-tables differ\n", algorithm, env_name);
    fail();
  }
  free(q1);
  free(q2);
  unlink(path);
  xsq_agent_destroy(whole);
  xsq_agent_destroy(loaded);
  xsq_config_destroy(o40);
  xsq_config_destroy(o80);
  xsq_config_destroy(cfg);
  xsq_env_destroy(env);
}

static void test_every_algorithm_resumes_bit_for_bit(void** state) {
  (void)state;
  const int32_t count = xsq_agent_algorithm_count();
  assert_true(count >= 11);
  for (int32_t i = 0; i < count; ++i) {
    resume_equals_one_run(xsq_agent_algorithm_name(i), "frozenlake");
    resume_equals_one_run(xsq_agent_algorithm_name(i), "grid");
  }
}

/* A run cancelled by its progress callback resumes where it stopped. */
static int stop_at_5000(void* user, int64_t step) {
  (void)user;
  return step >= 5000;
}

static void test_cancelled_run_resumes(void** state) {
  (void)state;
  xsq_env* env = slippery_env("grid");
  xsq_config* o = train_options(12000);
  xsq_agent *whole = NULL, *cut = NULL;
  CHECK_OK(xsq_agent_create("expected_sarsa", env, NULL, &whole));
  CHECK_OK(xsq_agent_create("expected_sarsa", env, NULL, &cut));
  CHECK_OK(xsq_agent_train(whole, env, o, NULL, NULL));
  CHECK_ERR(xsq_agent_train_progress(cut, env, o, NULL, stop_at_5000, 1000, NULL),
            XSQ_ERR_CANCELLED, "cancelled after 5000 steps");
  CHECK_OK(xsq_agent_train_resume(cut, env, 7000, NULL, NULL, 0, NULL));
  size_t n1 = 0, n2 = 0;
  double* q1 = q_of(whole, &n1);
  double* q2 = q_of(cut, &n2);
  assert_memory_equal(q1, q2, n1 * sizeof *q1);
  free(q1);
  free(q2);
  xsq_agent_destroy(whole);
  xsq_agent_destroy(cut);
  xsq_config_destroy(o);
  xsq_env_destroy(env);
}

static void write_bytes(const char* path, const char* bytes, size_t n) {
  FILE* f = fopen(path, "wb");
  assert_non_null(f);
  if (n > 0) assert_int_equal(fwrite(bytes, 1, n, f), n);
  fclose(f);
}

static char* read_bytes(const char* path, size_t* n) {
  FILE* f = fopen(path, "rb");
  assert_non_null(f);
  fseek(f, 0, SEEK_END);
  *n = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  char* b = malloc(*n + 1);
  assert_non_null(b);
  assert_int_equal(fread(b, 1, *n, f), *n);
  fclose(f);
  return b;
}

static void test_errors_name_what_is_wrong(void** state) {
  (void)state;
  xsq_env* env = slippery_env("frozenlake");
  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create("q", env, NULL, &a));
  char path[256], bad[256];
  path_in_tmp(path, sizeof path, "errors.xsqckpt");
  path_in_tmp(bad, sizeof bad, "bad.xsqckpt");

  CHECK_ERR(xsq_agent_save(NULL, path), XSQ_ERR_NULL_ARGUMENT, "xsq_agent_save", "'agent'");
  CHECK_ERR(xsq_agent_save(a, NULL), XSQ_ERR_NULL_ARGUMENT, "'path'");
  CHECK_ERR(xsq_agent_save(a, "/nonexistent-folder/a.ckpt"), XSQ_ERR_IO,
            "cannot write checkpoint '/nonexistent-folder/.a.ckpt.tmp-");
  xsq_agent* out = NULL;
  CHECK_ERR(xsq_agent_load(NULL, env, &out), XSQ_ERR_NULL_ARGUMENT, "'path'");
  CHECK_ERR(xsq_agent_load(path, NULL, &out), XSQ_ERR_NULL_ARGUMENT, "'env'");
  CHECK_ERR(xsq_agent_load(path, env, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  CHECK_ERR(xsq_agent_load("/nonexistent-folder/a.ckpt", env, &out), XSQ_ERR_IO,
            "cannot open checkpoint '/nonexistent-folder/a.ckpt'", "No such file");
  CHECK_ERR(xsq_agent_load("/tmp", env, &out), XSQ_ERR_IO, "it is a directory");
  const char* algo = NULL;
  CHECK_ERR(xsq_agent_algorithm(NULL, &algo), XSQ_ERR_NULL_ARGUMENT, "'agent'");
  CHECK_ERR(xsq_agent_algorithm(a, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");

  /* No run to resume yet; then another environment. */
  CHECK_ERR(xsq_agent_train_resume(a, env, 10, NULL, NULL, 0, NULL), XSQ_ERR_STATE,
            "no training run to resume");
  CHECK_ERR(xsq_agent_train_resume(NULL, env, 10, NULL, NULL, 0, NULL), XSQ_ERR_NULL_ARGUMENT,
            "'agent'");
  xsq_config* o = train_options(100);
  CHECK_OK(xsq_agent_train(a, env, o, NULL, NULL));
  CHECK_ERR(xsq_agent_train_resume(a, env, -1, NULL, NULL, 0, NULL), XSQ_ERR_OUT_OF_RANGE,
            "steps must be >= 0");
  CHECK_ERR(xsq_agent_train_resume(a, env, 10, NULL, stop_at_5000, 0, NULL), XSQ_ERR_OUT_OF_RANGE,
            "progress_every must be >= 1");
  xsq_config* still = NULL;
  CHECK_OK(xsq_config_create(&still));
  CHECK_OK(xsq_config_set_bool(still, "env.frozenlake.slippery", 0));
  xsq_env* other = NULL;
  CHECK_OK(xsq_env_create("frozenlake", still, &other));
  CHECK_ERR(xsq_agent_train_resume(a, other, 10, NULL, NULL, 0, NULL), XSQ_ERR_INVALID_ARGUMENT,
            "the training run to resume ran on another environment: its action features differ");

  /* Saved, then loaded with another environment: refused naming the difference. */
  CHECK_OK(xsq_agent_save(a, path));
  CHECK_ERR(xsq_agent_load(path, other, &out), XSQ_ERR_INVALID_ARGUMENT, path,
            "was saved for another environment: its action features differ");
  assert_null(out);

  /* Truncated, bit-flipped, foreign. */
  size_t n = 0;
  char* bytes = read_bytes(path, &n);
  write_bytes(bad, bytes, n / 2);
  CHECK_ERR(xsq_agent_load(bad, env, &out), XSQ_ERR_PARSE, bad, "truncated");
  bytes[n / 3] ^= 0x10;
  write_bytes(bad, bytes, n);
  CHECK_ERR(xsq_agent_load(bad, env, &out), XSQ_ERR_PARSE, bad, "checksum mismatch");
  write_bytes(bad, "xsq-mdp 1\n", 10);
  CHECK_ERR(xsq_agent_load(bad, env, &out), XSQ_ERR_PARSE, bad, "not an xsq agent checkpoint");
  bytes[n / 3] ^= 0x10;
  bytes[8] = 9; /* version 9 */
  write_bytes(bad, bytes, n);
  CHECK_ERR(xsq_agent_load(bad, env, &out), XSQ_ERR_PARSE, bad, "format version 9");
  free(bytes);

  /* A loaded agent resumes the saved run; the act stream is restored too. */
  CHECK_OK(xsq_agent_load(path, env, &out));
  int32_t x = -1, y = -2;
  CHECK_OK(xsq_agent_act(a, 0, &x));
  CHECK_OK(xsq_agent_act(out, 0, &y));
  assert_int_equal(x, y);
  CHECK_OK(xsq_agent_train_resume(out, env, 10, NULL, NULL, 0, NULL));
  int64_t steps = 0;
  CHECK_OK(xsq_agent_steps(out, &steps));
  assert_int_equal(steps, 110);
  xsq_agent_destroy(out);

  unlink(path);
  unlink(bad);
  xsq_config_destroy(still);
  xsq_config_destroy(o);
  xsq_env_destroy(other);
  xsq_agent_destroy(a);
  xsq_env_destroy(env);
}

/* An agent created with a similarity handle is loaded with a handle of the same name. */
static void test_similarity_handle(void** state) {
  (void)state;
  xsq_env* env = slippery_env("frozenlake");
  xsq_registry* reg = NULL;
  CHECK_OK(xsq_registry_default(&reg));
  xsq_similarity* sim = NULL;
  CHECK_OK(xsq_similarity_create(reg, "inverse_distance", "", &sim));
  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create_with_similarity("xsq", env, NULL, sim, &a));
  char path[256];
  path_in_tmp(path, sizeof path, "handle.xsqckpt");
  CHECK_OK(xsq_agent_save(a, path));
  xsq_agent* out = NULL;
  CHECK_ERR(xsq_agent_load(path, env, &out), XSQ_ERR_INVALID_ARGUMENT,
            "created with the similarity handle 'inverse_distance'",
            "xsq_agent_load_with_similarity");
  CHECK_ERR(xsq_agent_load_with_similarity(path, env, NULL, &out), XSQ_ERR_NULL_ARGUMENT,
            "'similarity'");
  CHECK_OK(xsq_agent_load_with_similarity(path, env, sim, &out));
  xsq_agent_destroy(out);
  CHECK_ERR(xsq_agent_load_with_registry(path, env, reg, &out), XSQ_ERR_INVALID_ARGUMENT,
            "similarity handle 'inverse_distance'");
  xsq_agent_destroy(a);
  /* By configuration: loads through a registry too. */
  CHECK_OK(xsq_agent_create_with_registry("qs", env, NULL, reg, &a));
  CHECK_OK(xsq_agent_save(a, path));
  CHECK_OK(xsq_agent_load_with_registry(path, env, reg, &out));
  xsq_agent_destroy(out);
  xsq_agent_destroy(a);
  unlink(path);
  xsq_similarity_destroy(sim);
  xsq_registry_destroy(reg);
  xsq_env_destroy(env);
}

/* Saving replaces only a regular file: a FIFO or a symbolic link at the path is refused naming
 * its kind and left as it is (the link's target too). */
static void test_save_refuses_what_is_not_a_regular_file(void** state) {
  (void)state;
  xsq_env* env = slippery_env("frozenlake");
  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create("q", env, NULL, &a));
  char fifo[256], target[256], link[256];
  path_in_tmp(fifo, sizeof fifo, "fifo");
  path_in_tmp(target, sizeof target, "target.xsqckpt");
  path_in_tmp(link, sizeof link, "link.xsqckpt");
  unlink(fifo);
  unlink(link);
  assert_int_equal(mkfifo(fifo, 0600), 0);
  CHECK_ERR(xsq_agent_save(a, fifo), XSQ_ERR_IO, "cannot write checkpoint '", fifo,
            "': it is a FIFO");
  struct stat st;
  assert_int_equal(lstat(fifo, &st), 0);
  assert_true(S_ISFIFO(st.st_mode));
  CHECK_OK(xsq_agent_save(a, target));
  assert_int_equal(symlink(target, link), 0);
  CHECK_ERR(xsq_agent_save(a, link), XSQ_ERR_IO, link,
            "it is a symbolic link; saving replaces the link, not its target: give the target's "
            "path");
  assert_int_equal(lstat(link, &st), 0);
  assert_true(S_ISLNK(st.st_mode));
  CHECK_ERR(xsq_agent_save(a, "/dev/null"), XSQ_ERR_IO, "'/dev/null': it is a character device");
  assert_int_equal(lstat("/dev/null", &st), 0);
  assert_true(S_ISCHR(st.st_mode));
  CHECK_ERR(xsq_agent_save(a, "/tmp"), XSQ_ERR_IO, "'/tmp': it is a directory");
  unlink(fifo);
  unlink(link);
  unlink(target);
  xsq_agent_destroy(a);
  xsq_env_destroy(env);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_every_algorithm_resumes_bit_for_bit),
      cmocka_unit_test(test_cancelled_run_resumes),
      cmocka_unit_test(test_errors_name_what_is_wrong),
      cmocka_unit_test(test_similarity_handle),
      cmocka_unit_test(test_save_refuses_what_is_not_a_regular_file),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
