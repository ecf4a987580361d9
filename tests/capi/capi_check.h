/* Shared by the CMocka suites of the C ABI: status-and-message assertions.
 *
 *   CHECK_OK(call)                  the call returns XSQ_OK and leaves xsq_last_error() empty;
 *   CHECK_ERR(call, status, s...)   it returns `status` and xsq_last_error() contains every s.
 *
 */
#ifndef XSQ_TESTS_CAPI_CHECK_H
#define XSQ_TESTS_CAPI_CHECK_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "xsq/xsq.h"

/* The built-in scenarios (map B at cell size k, 8 actions): states, and scenario 1's Q-table
 * length and state-feature length. */
#define S1_STATES 39
#define S2_STATES 156
#define S3_STATES 351
#define S1_Q_LEN (S1_STATES * 8)
#define S1_FEATURE_LEN (S1_STATES * 2)

/* Fails the test unless `got` is `want` and every string of the NULL-terminated `needles` occurs
 * in xsq_last_error(). */
static inline void check_error_(xsq_status got, xsq_status want, const char* expr,
                                const char* const* needles, const char* file, int line) {
  const char* msg = xsq_last_error();
  if (msg == NULL) {
    print_error("%s:%d: xsq_last_error() is NULL after %s\n", file, line, expr);
    _fail(file, line);
  }
  if (got != want) {
    print_error("%s:%d: %s\n  returned %d (%s), expected %d (%s)\n  last error: \"%s\"\n", file,
                line, expr, (int)got, xsq_status_string(got), (int)want, xsq_status_string(want),
                msg);
    _fail(file, line);
  }
  for (size_t i = 0; needles[i] != NULL; ++i) {
    if (strstr(msg, needles[i]) == NULL) {
      print_error("%s:%d: %s\n  last error \"%s\"\n  does not contain \"%s\"\n", file, line, expr,
                  msg, needles[i]);
      _fail(file, line);
    }
  }
}

#define CHECK_ERR(call, want, ...) \
  check_error_((call), (want), #call, (const char* const[]){__VA_ARGS__, NULL}, __FILE__, __LINE__)
#define CHECK_OK(call)                                                                    \
  do {                                                                                    \
    check_error_((call), XSQ_OK, #call, (const char* const[]){NULL}, __FILE__, __LINE__); \
    assert_string_equal(xsq_last_error(), "");                                            \
  } while (0)

#endif
