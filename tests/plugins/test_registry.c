/* The plugin registry through the C ABI: one fixture per refusal (exact status, path in the
 * message), duplicates in two folders, scans that go on past refusals, create failures, values
 * that break the contract, the check, lifetimes and NULL arguments. */
#include <limits.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <dlfcn.h>

#include "xsq/xsq.h"

#define FIXTURES XSQ_TEST_FIXTURE_DIR

static char* fixture(const char* relative) {
  static char buf[4][PATH_MAX];
  static int next = 0;
  char joined[PATH_MAX];
  char* out = buf[next++ % 4];
  snprintf(joined, sizeof joined, "%s/%s", FIXTURES, relative);
  if (realpath(joined, out) == NULL) snprintf(out, PATH_MAX, "%s", joined);
  return out;
}

static void assert_contains(const char* text, const char* needle) {
  if (strstr(text, needle) == NULL) fail_msg("'%s' does not contain '%s'", text, needle);
}

static xsq_registry* new_registry(void) {
  xsq_registry* r = NULL;
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  assert_non_null(r);
  return r;
}

/* Loads one fixture that must be refused with `expected`; checks the message and the list. */
static void expect_refused(const char* relative, xsq_status expected, const char* needle) {
  xsq_registry* r = new_registry();
  const char* path = fixture(relative);
  int32_t n = -1;
  const char *rpath = NULL, *rmessage = NULL;
  xsq_status rstatus = XSQ_OK;
  assert_int_equal(xsq_registry_load(r, path), expected);
  assert_contains(xsq_last_error(), "xsq_registry_load: ");
  assert_contains(xsq_last_error(), path);
  assert_contains(xsq_last_error(), needle);
  assert_int_equal(xsq_registry_num_loaded(r, &n), XSQ_OK);
  assert_int_equal(n, 0);
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, 1);
  assert_int_equal(xsq_registry_refused(r, 0, &rpath, &rstatus, &rmessage), XSQ_OK);
  assert_string_equal(rpath, path);
  assert_int_equal(rstatus, expected);
  assert_true(strncmp(rmessage, path, strlen(path)) == 0); /* the message starts with the path */
  assert_contains(rmessage, needle);
  /* Loading the same file again fails the same way and is not listed twice. */
  assert_int_equal(xsq_registry_load(r, path), expected);
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, 1);
  xsq_registry_destroy(r);
}

static void test_not_loadable(void** state) {
  (void)state;
  expect_refused("refused/libxsq_garbage.so", XSQ_ERR_PLUGIN_NOT_LOADABLE, "not loadable: ");
}

static void test_missing_file(void** state) {
  (void)state;
  xsq_registry* r = new_registry();
  const char* path = FIXTURES "/refused/libxsq_does_not_exist.so";
  assert_int_equal(xsq_registry_load(r, path), XSQ_ERR_PLUGIN_NOT_LOADABLE);
  assert_contains(xsq_last_error(), path);
  assert_contains(xsq_last_error(), "cannot open");
  xsq_registry_destroy(r);
}

static void test_no_entry(void** state) {
  (void)state;
  expect_refused("refused/libxsq_noentry.so", XSQ_ERR_PLUGIN_NO_ENTRY,
                 "no entry symbol 'xsq_plugin_entry'");
}

static void test_empty_descriptor_list(void** state) {
  (void)state;
  expect_refused("refused/libxsq_empty.so", XSQ_ERR_PLUGIN_NO_ENTRY, "returned no similarity");
}

static void test_abi_mismatch(void** state) {
  (void)state;
  expect_refused("refused/libxsq_abi.so", XSQ_ERR_PLUGIN_ABI_MISMATCH,
                 "built for plugin ABI 2.0, this libxsq supports 1.x");
}

static void test_struct_size(void** state) {
  (void)state;
  expect_refused("refused/libxsq_size.so", XSQ_ERR_PLUGIN_STRUCT_SIZE, "struct_size 16");
}

static void test_missing_function(void** state) {
  (void)state;
  expect_refused("refused/libxsq_missing.so", XSQ_ERR_PLUGIN_MISSING_FUNCTION,
                 "lacks the required function(s) evaluate");
}

static void test_invalid_name(void** state) {
  (void)state;
  expect_refused("refused/libxsq_badname.so", XSQ_ERR_PLUGIN_INVALID_NAME, "'Bad-Name'");
}

static void test_duplicates_in_two_folders(void** state) {
  (void)state;
  char env[2 * PATH_MAX + 2];
  const char* a = fixture("dup_a/libxsq_dup.so");
  const char* b = fixture("dup_b/libxsq_dup.so");
  xsq_registry* r = new_registry();
  int32_t n = -1, added = -1;
  const char *name, *description, *path, *message;
  xsq_status status;
  snprintf(env, sizeof env, "%s:%s", FIXTURES "/dup_a", FIXTURES "/dup_b");
  setenv("XSQ_PLUGIN_PATH", env, 1);
  assert_int_equal(xsq_registry_scan(r, &added), XSQ_OK);
  assert_int_equal(added, 1);
  assert_int_equal(xsq_registry_num_loaded(r, &n), XSQ_OK);
  assert_int_equal(n, 1);
  assert_int_equal(xsq_registry_loaded(r, 0, &name, &description, NULL, &path), XSQ_OK);
  assert_string_equal(name, "dup_fixture");
  assert_string_equal(path, a); /* first found wins */
  assert_string_equal(description, "fixture plugin, copy a");
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, 1);
  assert_int_equal(xsq_registry_refused(r, 0, &path, &status, &message), XSQ_OK);
  assert_int_equal(status, XSQ_ERR_PLUGIN_DUPLICATE);
  assert_string_equal(path, b); /* the shadowed one is reported */
  assert_contains(message, "'dup_fixture' is already loaded from ");
  assert_contains(message, a);
  assert_contains(message, "shadowed");
  /* An explicit load of the shadowed file gives the same status. */
  assert_int_equal(xsq_registry_load(r, b), XSQ_ERR_PLUGIN_DUPLICATE);
  assert_contains(xsq_last_error(), b);
  /* The reverse order makes the other copy win. */
  xsq_registry_destroy(r);
  r = new_registry();
  snprintf(env, sizeof env, "%s:%s", FIXTURES "/dup_b", FIXTURES "/dup_a");
  setenv("XSQ_PLUGIN_PATH", env, 1);
  assert_int_equal(xsq_registry_scan(r, NULL), XSQ_OK);
  assert_int_equal(xsq_registry_loaded(r, 0, NULL, &description, NULL, &path), XSQ_OK);
  assert_string_equal(path, b);
  assert_string_equal(description, "fixture plugin, copy b");
  unsetenv("XSQ_PLUGIN_PATH");
  xsq_registry_destroy(r);
}

static int32_t find_loaded(const xsq_registry* r, const char* wanted) {
  int32_t n = 0, i;
  xsq_registry_num_loaded(r, &n);
  for (i = 0; i < n; ++i) {
    const char* name;
    xsq_registry_loaded(r, i, &name, NULL, NULL, NULL);
    if (strcmp(name, wanted) == 0) return i;
  }
  return -1;
}

static void test_scan_goes_on_past_refusals(void** state) {
  (void)state;
  static const struct {
    const char* file;
    xsq_status status;
  } expected[] = {
      /* name order within the folder */
      {"refused/libxsq_abi.so", XSQ_ERR_PLUGIN_ABI_MISMATCH},
      {"refused/libxsq_badname.so", XSQ_ERR_PLUGIN_INVALID_NAME},
      {"refused/libxsq_empty.so", XSQ_ERR_PLUGIN_NO_ENTRY},
      {"refused/libxsq_garbage.so", XSQ_ERR_PLUGIN_NOT_LOADABLE},
      {"refused/libxsq_missing.so", XSQ_ERR_PLUGIN_MISSING_FUNCTION},
      {"refused/libxsq_noentry.so", XSQ_ERR_PLUGIN_NO_ENTRY},
      {"refused/libxsq_size.so", XSQ_ERR_PLUGIN_STRUCT_SIZE},
  };
  static const char* loaded[] = {"contract_fixture", "createfail_fixture", "nan_fixture",
                                 "over_fixture",     "two_first",          "two_second"};
  xsq_registry* r = new_registry();
  int32_t n = -1, added = -1;
  size_t i;
  setenv("XSQ_PLUGIN_PATH", ":" FIXTURES "/refused::" FIXTURES "/behave:/nonexistent/folder", 1);
  assert_int_equal(xsq_registry_scan(r, &added), XSQ_OK);
  assert_int_equal(added, 6);
  assert_int_equal(xsq_registry_num_loaded(r, &n), XSQ_OK);
  assert_int_equal(n, 6);
  for (i = 0; i < sizeof loaded / sizeof loaded[0]; ++i)
    assert_true(find_loaded(r, loaded[i]) >= 0);
  /* XSQ_PLUGIN_PATH replaces the default folders: the shipped plugins are not there. */
  assert_int_equal(find_loaded(r, "inverse_distance"), -1);
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, (int32_t)(sizeof expected / sizeof expected[0]));
  for (i = 0; i < sizeof expected / sizeof expected[0]; ++i) {
    const char *path, *message;
    xsq_status status;
    assert_int_equal(xsq_registry_refused(r, (int32_t)i, &path, &status, &message), XSQ_OK);
    assert_string_equal(path, fixture(expected[i].file));
    assert_int_equal(status, expected[i].status);
    assert_true(strncmp(message, path, strlen(path)) == 0);
  }
  /* A second scan opens nothing new and lists nothing twice. */
  assert_int_equal(xsq_registry_scan(r, &added), XSQ_OK);
  assert_int_equal(added, 0);
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, (int32_t)(sizeof expected / sizeof expected[0]));
  /* Index errors. */
  assert_int_equal(xsq_registry_refused(r, n, NULL, NULL, NULL), XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "index");
  assert_int_equal(xsq_registry_loaded(r, -1, NULL, NULL, NULL, NULL), XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "'index'");
  unsetenv("XSQ_PLUGIN_PATH");
  xsq_registry_destroy(r);
}

static void test_search_path(void** state) {
  (void)state;
  char buf[256];
  size_t len = 0;
  setenv("XSQ_PLUGIN_PATH", "/nonexistent/x::/nonexistent/y:/nonexistent/x", 1);
  assert_int_equal(xsq_registry_search_path(NULL, 0, &len), XSQ_OK);
  assert_int_equal(len, strlen("/nonexistent/x:/nonexistent/y"));
  assert_int_equal(xsq_registry_search_path(buf, sizeof buf, &len), XSQ_OK);
  assert_string_equal(buf, "/nonexistent/x:/nonexistent/y");
  assert_int_equal(xsq_registry_search_path(buf, 4, &len), XSQ_ERR_BUFFER_TOO_SMALL);
  assert_contains(xsq_last_error(), "buffer_len");
  setenv("XSQ_PLUGIN_PATH", "", 1); /* set but empty: no folder at all */
  assert_int_equal(xsq_registry_search_path(buf, sizeof buf, &len), XSQ_OK);
  assert_string_equal(buf, "");
  unsetenv("XSQ_PLUGIN_PATH");
}

static xsq_registry* behave_registry(void) {
  xsq_registry* r = new_registry();
  int32_t added = 0;
  assert_int_equal(xsq_registry_scan_folder(r, FIXTURES "/behave", &added), XSQ_OK);
  assert_int_equal(added, 6);
  return r;
}

static void test_create_fails_with_message(void** state) {
  (void)state;
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  assert_int_equal(xsq_similarity_create(r, "createfail_fixture", "ok=2", &s),
                   XSQ_ERR_PLUGIN_CREATE);
  assert_null(s);
  assert_contains(xsq_last_error(), "similarity 'createfail_fixture'");
  assert_contains(xsq_last_error(), fixture("behave/libxsq_createfail.so"));
  assert_contains(xsq_last_error(), "parameter 'ok' must be 1");
  assert_contains(xsq_last_error(), "\"ok=2\"");
  assert_int_equal(xsq_similarity_create(r, "createfail_fixture", "ok=1", &s), XSQ_OK);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_unknown_name(void** state) {
  (void)state;
  xsq_registry* r = behave_registry();
  xsq_registry* empty = new_registry();
  xsq_similarity* s = NULL;
  assert_int_equal(xsq_similarity_create(r, "cosine", NULL, &s), XSQ_ERR_UNKNOWN_NAME);
  assert_contains(xsq_last_error(), "'cosine'");
  assert_contains(xsq_last_error(), "loaded: contract_fixture, createfail_fixture");
  assert_int_equal(xsq_similarity_create(empty, "cosine", NULL, &s), XSQ_ERR_UNKNOWN_NAME);
  assert_contains(xsq_last_error(), "no plugin is loaded");
  assert_true(strstr(xsq_last_error(), "refused") == NULL); /* nothing was tried */
  assert_null(s);
  xsq_registry_destroy(empty);
  xsq_registry_destroy(r);
}

/* The reported defect: with every file of the scan path refused (e.g. a copied executable that
 * finds no plugin probe beside it), creating a similarity said only "no plugin is loaded". The
 * message now gives the first three refusals with their reasons and counts the rest. */
static void test_unknown_name_says_why_nothing_loaded(void** state) {
  xsq_registry* r = new_registry();
  xsq_similarity* s = NULL;
  int32_t added = -1, refused = 0;
  char more[64];
  (void)state;
  assert_int_equal(xsq_registry_scan_folder(r, FIXTURES "/refused", &added), XSQ_OK);
  assert_int_equal(added, 0);
  assert_int_equal(xsq_registry_num_refused(r, &refused), XSQ_OK);
  assert_true(refused > 3);
  assert_int_equal(xsq_similarity_create(r, "gaussian", NULL, &s), XSQ_ERR_UNKNOWN_NAME);
  assert_contains(xsq_last_error(), "no plugin is loaded");
  {
    const char *path = NULL, *message = NULL;
    char want[PATH_MAX + 16];
    char error[4096];
    snprintf(error, sizeof error, "%s", xsq_last_error());
    assert_int_equal(xsq_registry_refused(r, 0, &path, NULL, &message), XSQ_OK);
    snprintf(want, sizeof want, "; refused: %s: ", path);
    assert_contains(error, want);
    assert_contains(error, message); /* the whole reason */
    snprintf(more, sizeof more, "; and %d more refused", (int)refused - 3);
    assert_contains(error, more);
  }
  assert_null(s);
  xsq_registry_destroy(r);
}

static const double sx[3][2] = {{0.0, 0.0}, {1.0, 0.0}, {0.0, 2.0}};
static const double ax[2][2] = {{1.0, 0.0}, {0.0, 1.0}};

static xsq_pair pair(int s, int a) {
  xsq_pair p;
  p.state = sx[s];
  p.state_len = 2;
  p.action = ax[a];
  p.action_len = 2;
  return p;
}

static void expect_numeric(const char* name, const char* value_text) {
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  const xsq_pair p = pair(0, 0);
  const xsq_pair batch[2] = {pair(0, 0), pair(1, 0)};
  double out[2] = {-1.0, -1.0};
  char label[128];
  assert_int_equal(xsq_similarity_create(r, name, "", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_evaluate(s, &p, batch, 1, out), XSQ_OK); /* f(p,p) is fine */
  assert_true(out[0] == 1.0);
  assert_int_equal(xsq_similarity_evaluate(s, &p, batch, 2, out), XSQ_ERR_NUMERIC);
  snprintf(label, sizeof label, "similarity '%s'", name);
  assert_contains(xsq_last_error(), "xsq_similarity_evaluate: ");
  assert_contains(xsq_last_error(), label);
  assert_contains(xsq_last_error(), value_text);
  assert_contains(xsq_last_error(), "for pair 1 of a batch of 2");
  assert_contains(xsq_last_error(), "q = (state [1, 0], action [1, 0])");
  /* The check reports it as a range violation. */
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 3, 2, &ax[0][0], 2, 2, 100, 1),
                   XSQ_ERR_PLUGIN_CONTRACT);
  assert_contains(xsq_last_error(), "(range)");
  assert_contains(xsq_last_error(), label);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_nan_is_an_error(void** state) {
  (void)state;
  expect_numeric("nan_fixture", "returned nan for pair");
}

static void test_out_of_range_is_an_error(void** state) {
  (void)state;
  expect_numeric("over_fixture", "returned 1.5, outside [0, 1], for pair");
}

static void expect_violation(const char* params, xsq_status expected, const char* needle) {
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", params, &s), XSQ_OK);
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 3, 2, &ax[0][0], 2, 2, 500, 7), expected);
  if (needle != NULL) {
    assert_contains(xsq_last_error(), "xsq_similarity_check: ");
    assert_contains(xsq_last_error(), needle);
  }
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_check_reports_the_first_violation(void** state) {
  (void)state;
  expect_violation("violate=none", XSQ_OK, NULL);
  expect_violation("violate=identity", XSQ_ERR_PLUGIN_CONTRACT,
                   "(identity) on sample 0: f(p, p) = 0.5");
  expect_violation("violate=symmetry", XSQ_ERR_PLUGIN_CONTRACT, "(symmetry)");
  expect_violation("violate=order", XSQ_ERR_PLUGIN_CONTRACT, "depends on the batch order");
  expect_violation("violate=repeat", XSQ_ERR_PLUGIN_CONTRACT, "(determinism) on sample");
  expect_violation("violate=repeat", XSQ_ERR_PLUGIN_CONTRACT, "the same call");
  expect_violation("violate=evalfail", XSQ_ERR_INVALID_ARGUMENT,
                   "the evalfail fixture always fails");
  /* A Jaccard bound its values do not keep (J(delta) = delta, values 1 / (1 + distance)). */
  expect_violation("violate=jaccard", XSQ_ERR_PLUGIN_CONTRACT, "(Jaccard bound) on sample");
  expect_violation("violate=jaccard", XSQ_ERR_PLUGIN_CONTRACT, "below the declared bound");
}

/* Plugin ABI 1.1 added jaccard_bound at the end of the descriptor. A plugin whose struct_size is
 * the 1.0 size has none, whatever lies beyond its struct_size: this fixture's would abort if the
 * host (or the probe) read it. One whose struct_size covers it has it (the contract fixture). */
static void test_descriptor_of_the_1_0_size(void** state) {
  xsq_registry* r = new_registry();
  xsq_similarity* s = NULL;
  int32_t has = -1;
  double bound = -1.0;
  (void)state;
  assert_int_equal(xsq_registry_load(r, fixture("oldsize/libxsq_oldsize.so")), XSQ_OK);
  assert_int_equal(xsq_similarity_create(r, "oldsize_fixture", "", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_jaccard_bound(s, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 0);
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 3, 2, &ax[0][0], 2, 2, 100, 1), XSQ_OK);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
  r = behave_registry();
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "violate=jaccard", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_jaccard_bound(s, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 1);
  assert_true(bound == 0.5 - 1e-9);
  xsq_similarity_destroy(s);
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_jaccard_bound(s, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 0);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_check_arguments(void** state) {
  (void)state;
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_check(s, NULL, 3, 2, &ax[0][0], 2, 2, 10, 0),
                   XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'state_features'");
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 0, 2, &ax[0][0], 2, 2, 10, 0),
                   XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "'num_states'");
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 3, 2, &ax[0][0], 2, 2, 0, 0),
                   XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "'samples'");
  /* No action features at all is allowed (dim 0, NULL). */
  assert_int_equal(xsq_similarity_check(s, &sx[0][0], 3, 2, NULL, 2, 0, 10, 0), XSQ_OK);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_evaluate_failure_and_radius(void** state) {
  (void)state;
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  const xsq_pair p = pair(0, 0);
  double out[1];
  int32_t has = -1;
  double radius = -1.0;
  const char* name = NULL;
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "violate=evalfail", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_name(s, &name), XSQ_OK);
  assert_string_equal(name, "contract_fixture");
  assert_int_equal(xsq_similarity_evaluate(s, &p, &p, 1, out), XSQ_ERR_INVALID_ARGUMENT);
  assert_contains(xsq_last_error(), "evaluate failed: the evalfail fixture always fails");
  assert_int_equal(xsq_similarity_evaluate(s, &p, NULL, 0, NULL), XSQ_OK); /* empty batch */
  assert_int_equal(xsq_similarity_radius(s, 0.5, &has, &radius), XSQ_OK);
  assert_int_equal(has, 0); /* the fixture declares no radius hook */
  assert_true(radius == 0.0);
  assert_int_equal(xsq_similarity_radius(s, 0.0, &has, &radius), XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "'delta'");
  assert_int_equal(xsq_similarity_radius(s, 1.5, &has, &radius), XSQ_ERR_OUT_OF_RANGE);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_two_descriptors_in_one_library(void** state) {
  (void)state;
  xsq_registry* r = new_registry();
  int32_t n = 0;
  const char *name, *version;
  assert_int_equal(xsq_registry_load(r, fixture("behave/libxsq_two.so")), XSQ_OK);
  assert_int_equal(xsq_registry_load(r, fixture("behave/libxsq_two.so")), XSQ_OK); /* no-op */
  assert_int_equal(xsq_registry_num_loaded(r, &n), XSQ_OK);
  assert_int_equal(n, 2);
  assert_int_equal(xsq_registry_loaded(r, 1, &name, NULL, &version, NULL), XSQ_OK);
  assert_string_equal(name, "two_second");
  assert_string_equal(version, "2");
  xsq_registry_destroy(r);
}

static void test_instance_outlives_registry(void** state) {
  (void)state;
  xsq_registry* r = new_registry();
  xsq_similarity* s = NULL;
  const xsq_pair p = pair(0, 0);
  const xsq_pair batch[2] = {pair(1, 0), pair(2, 1)};
  double out[2];
  assert_int_equal(xsq_registry_load(r, fixture("behave/libxsq_contract.so")), XSQ_OK);
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "", &s), XSQ_OK);
  xsq_registry_destroy(r); /* the library stays loaded: s still holds it */
  assert_int_equal(xsq_similarity_evaluate(s, &p, batch, 2, out), XSQ_OK);
  assert_true(out[0] == 0.5);       /* 1 / (1 + 1) */
  assert_true(out[1] == 1.0 / 3.0); /* 1 / (1 + 2) */
  xsq_similarity_destroy(s);
}

/* A library whose entry has run stays loaded until the process exits (xsq/sys/plugin.h, "Threads"),
 * so its entry never runs a second time while another thread may still read what the first call
 * stored: after the last registry and instance are gone, the library is still in the process. */
static void test_library_stays_loaded_for_the_process(void** state) {
  (void)state;
  const char* path = fixture("behave/libxsq_nan.so");
  xsq_registry* r = new_registry();
  xsq_similarity* s = NULL;
  void* handle;
  assert_int_equal(xsq_registry_load(r, path), XSQ_OK);
  assert_int_equal(xsq_similarity_create(r, "nan_fixture", "", &s), XSQ_OK);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
  handle = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
  assert_non_null(handle);
  dlclose(handle); /* drops only the reference RTLD_NOLOAD took */
  /* Loading it again in a new registry works and gives the same function. */
  r = new_registry();
  assert_int_equal(xsq_registry_load(r, path), XSQ_OK);
  assert_int_equal(xsq_similarity_create(r, "nan_fixture", "", &s), XSQ_OK);
  xsq_similarity_destroy(s);
  xsq_registry_destroy(r);
}

static void test_null_arguments(void** state) {
  (void)state;
  xsq_registry* r = behave_registry();
  xsq_similarity* s = NULL;
  const xsq_pair p = pair(0, 0);
  xsq_pair bad = pair(1, 0);
  double out[1];
  int32_t n;
  assert_int_equal(xsq_registry_create(NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "xsq_registry_create: argument 'out' is NULL");
  assert_int_equal(xsq_registry_default(NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'out'");
  assert_int_equal(xsq_registry_load(NULL, "x"), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'registry'");
  assert_int_equal(xsq_registry_load(r, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'path'");
  assert_int_equal(xsq_registry_scan(NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_registry_scan_folder(r, NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'folder'");
  assert_int_equal(xsq_registry_num_loaded(r, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_registry_num_refused(NULL, &n), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_registry_loaded(NULL, 0, NULL, NULL, NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_registry_refused(NULL, 0, NULL, NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_create(NULL, "nan_fixture", "", &s), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_create(r, NULL, "", &s), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'name'");
  assert_int_equal(xsq_similarity_create(r, "nan_fixture", "", NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_create(r, "contract_fixture", "", &s), XSQ_OK);
  assert_int_equal(xsq_similarity_name(s, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_evaluate(NULL, &p, &p, 1, out), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'similarity'");
  assert_int_equal(xsq_similarity_evaluate(s, NULL, &p, 1, out), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'p'");
  assert_int_equal(xsq_similarity_evaluate(s, &p, NULL, 1, out), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'batch'");
  assert_int_equal(xsq_similarity_evaluate(s, &p, &p, 1, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'out'");
  bad.action = NULL;
  assert_int_equal(xsq_similarity_evaluate(s, &p, &bad, 1, out), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'batch[0].action' is NULL with action_len 2");
  assert_int_equal(xsq_similarity_radius(s, 0.5, NULL, NULL), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_check(NULL, NULL, 1, 0, NULL, 1, 0, 1, 0), XSQ_ERR_NULL_ARGUMENT);
  assert_int_equal(xsq_similarity_check_env(s, NULL, 1, 0), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "'env'");
  xsq_similarity_destroy(s);
  /* destroy(NULL) is a no-op. */
  xsq_similarity_destroy(NULL);
  xsq_registry_destroy(NULL);
  xsq_registry_destroy(r);
}

/* Plugin error messages are per thread: two threads failing at once keep their own message. */
typedef struct worker {
  const char* params;
  const char* needle;
  int ok;
} worker;

static void* work(void* arg) {
  worker* w = (worker*)arg;
  xsq_registry* r = NULL;
  int i;
  w->ok = 1;
  if (xsq_registry_create(&r) != XSQ_OK ||
      xsq_registry_load(r, FIXTURES "/behave/libxsq_contract.so") != XSQ_OK) {
    w->ok = 0;
    return NULL;
  }
  for (i = 0; i < 200 && w->ok; ++i) {
    xsq_similarity* s = NULL;
    if (xsq_similarity_create(r, "contract_fixture", w->params, &s) != XSQ_ERR_PLUGIN_CREATE ||
        strstr(xsq_last_error(), w->needle) == NULL)
      w->ok = 0;
    xsq_similarity_destroy(s);
  }
  xsq_registry_destroy(r);
  return NULL;
}

static void test_errors_of_two_threads_do_not_mix(void** state) {
  (void)state;
  worker w[2] = {{"violate=first", "\"violate=first\"", 0},
                 {"violate=second", "\"violate=second\"", 0}};
  pthread_t t[2];
  int i;
  for (i = 0; i < 2; ++i) assert_int_equal(pthread_create(&t[i], NULL, work, &w[i]), 0);
  for (i = 0; i < 2; ++i) assert_int_equal(pthread_join(t[i], NULL), 0);
  assert_true(w[0].ok);
  assert_true(w[1].ok);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_not_loadable),
      cmocka_unit_test(test_missing_file),
      cmocka_unit_test(test_no_entry),
      cmocka_unit_test(test_empty_descriptor_list),
      cmocka_unit_test(test_abi_mismatch),
      cmocka_unit_test(test_struct_size),
      cmocka_unit_test(test_missing_function),
      cmocka_unit_test(test_invalid_name),
      cmocka_unit_test(test_duplicates_in_two_folders),
      cmocka_unit_test(test_scan_goes_on_past_refusals),
      cmocka_unit_test(test_search_path),
      cmocka_unit_test(test_create_fails_with_message),
      cmocka_unit_test(test_unknown_name),
      cmocka_unit_test(test_unknown_name_says_why_nothing_loaded),
      cmocka_unit_test(test_nan_is_an_error),
      cmocka_unit_test(test_out_of_range_is_an_error),
      cmocka_unit_test(test_check_reports_the_first_violation),
      cmocka_unit_test(test_check_arguments),
      cmocka_unit_test(test_evaluate_failure_and_radius),
      cmocka_unit_test(test_two_descriptors_in_one_library),
      cmocka_unit_test(test_instance_outlives_registry),
      cmocka_unit_test(test_library_stays_loaded_for_the_process),
      cmocka_unit_test(test_descriptor_of_the_1_0_size),
      cmocka_unit_test(test_null_arguments),
      cmocka_unit_test(test_errors_of_two_threads_do_not_mix),
  };
  unsetenv("XSQ_PLUGIN_PATH");
  return cmocka_run_group_tests(tests, NULL, NULL);
}
