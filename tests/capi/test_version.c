/* The runtime versions of the loaded libxsq against the macros of the headers compiled against. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "xsq/xsq.h"

static void test_version_number_matches_macros(void** state) {
  (void)state;
  assert_int_equal(xsq_version_number(), XSQ_VERSION_NUMBER);
  assert_int_equal(XSQ_VERSION_NUMBER,
                   XSQ_VERSION_MAJOR * 10000 + XSQ_VERSION_MINOR * 100 + XSQ_VERSION_PATCH);
  assert_true(XSQ_VERSION_MINOR >= 0 && XSQ_VERSION_MINOR < 100);
  assert_true(XSQ_VERSION_PATCH >= 0 && XSQ_VERSION_PATCH < 100);
}

static void test_version_string_matches_macros(void** state) {
  (void)state;
  const char* v = xsq_version_string();
  assert_non_null(v);
  assert_string_equal(v, XSQ_VERSION_STRING);
  /* MAJOR.MINOR.PATCH, nothing else, and the same numbers as the macros. */
  int major = -1, minor = -1, patch = -1, used = 0;
  assert_int_equal(sscanf(v, "%d.%d.%d%n", &major, &minor, &patch, &used), 3);
  assert_int_equal((size_t)used, strlen(v));
  assert_int_equal(major, XSQ_VERSION_MAJOR);
  assert_int_equal(minor, XSQ_VERSION_MINOR);
  assert_int_equal(patch, XSQ_VERSION_PATCH);
  char expected[64];
  snprintf(expected, sizeof expected, "%d.%d.%d", XSQ_VERSION_MAJOR, XSQ_VERSION_MINOR,
           XSQ_VERSION_PATCH);
  assert_string_equal(v, expected); /* no leading zeros or signs that sscanf would accept */
  /* Static: the same pointer every time. */
  assert_ptr_equal(xsq_version_string(), v);
}

static void test_abi_version_matches_macro(void** state) {
  (void)state;
  assert_int_equal(xsq_abi_version(), XSQ_ABI_VERSION);
  assert_true(XSQ_ABI_VERSION >= 1);
}

static void test_version_calls_leave_last_error_alone(void** state) {
  (void)state;
  assert_int_equal(xsq_config_create(NULL), XSQ_ERR_NULL_ARGUMENT);
  const char* before = xsq_last_error();
  char saved[256];
  snprintf(saved, sizeof saved, "%s", before);
  assert_true(strlen(saved) > 0);
  (void)xsq_version_number();
  (void)xsq_version_string();
  (void)xsq_abi_version();
  assert_string_equal(xsq_last_error(), saved);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_version_number_matches_macros),
      cmocka_unit_test(test_version_string_matches_macros),
      cmocka_unit_test(test_abi_version_matches_macro),
      cmocka_unit_test(test_version_calls_leave_last_error_alone),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
