/* With XSQ_PLUGIN_PATH unset a scan finds the four shipped plugins in the build tree (the
 * xsq/plugins folder beside libxsq.so), and the process-wide registry does the same lazily. */
#include <limits.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "xsq/xsq.h"

static const char* shipped[] = {"inverse_distance", "gaussian", "jaccard", "mixed"};

static void assert_contains(const char* text, const char* needle) {
  if (strstr(text, needle) == NULL) fail_msg("'%s' does not contain '%s'", text, needle);
}

static void expect_shipped(const xsq_registry* r) {
  char dir[PATH_MAX];
  size_t k;
  int32_t n = 0, i;
  if (realpath(XSQ_TEST_PLUGIN_DIR, dir) == NULL) fail_msg("no folder %s", XSQ_TEST_PLUGIN_DIR);
  assert_int_equal(xsq_registry_num_loaded(r, &n), XSQ_OK);
  for (k = 0; k < 4; ++k) {
    int found = 0;
    for (i = 0; i < n; ++i) {
      const char *name, *path;
      char expected[PATH_MAX + 64];
      assert_int_equal(xsq_registry_loaded(r, i, &name, NULL, NULL, &path), XSQ_OK);
      if (strcmp(name, shipped[k]) != 0) continue;
      found = 1;
      snprintf(expected, sizeof expected, "%s/libxsq_%s.so", dir, shipped[k]);
      assert_string_equal(path, expected);
    }
    if (!found) fail_msg("the scan did not find %s", shipped[k]);
  }
}

static void test_scan_without_plugin_path(void** state) {
  xsq_registry* r = NULL;
  int32_t added = 0;
  char path[8192], lib[PATH_MAX], expected[2 * PATH_MAX + 32];
  (void)state;
  unsetenv("XSQ_PLUGIN_PATH");
  assert_int_equal(xsq_registry_search_path(path, sizeof path, NULL), XSQ_OK);
  if (realpath(XSQ_TEST_LIB_DIR, lib) == NULL) fail_msg("no folder %s", XSQ_TEST_LIB_DIR);
  snprintf(expected, sizeof expected, "%s:%s/xsq/plugins:", lib, lib);
  if (strncmp(path, expected, strlen(expected)) != 0)
    fail_msg("search path '%s' does not start with '%s'", path, expected);
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  assert_int_equal(xsq_registry_scan(r, &added), XSQ_OK);
  assert_true(added >= 4);
  expect_shipped(r);
  xsq_registry_destroy(r);
}

static void test_default_registry(void** state) {
  xsq_registry *a = NULL, *b = NULL;
  xsq_similarity* s = NULL;
  (void)state;
  unsetenv("XSQ_PLUGIN_PATH");
  assert_int_equal(xsq_registry_default(&a), XSQ_OK);
  assert_int_equal(xsq_registry_default(&b), XSQ_OK);
  assert_ptr_equal(a, b);
  expect_shipped(a);
  xsq_registry_destroy(a); /* a no-op on the process-wide registry */
  assert_int_equal(xsq_similarity_create(b, "gaussian", "sigma_s=0.5", &s), XSQ_OK);
  xsq_similarity_destroy(s);
  assert_int_equal(xsq_similarity_create(b, "no_such_similarity", "", &s), XSQ_ERR_UNKNOWN_NAME);
  assert_contains(xsq_last_error(), "'no_such_similarity'");
  assert_contains(xsq_last_error(), "inverse_distance");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_scan_without_plugin_path),
      cmocka_unit_test(test_default_registry),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
