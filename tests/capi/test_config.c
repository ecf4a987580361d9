/* Configurations through the C ABI: typed set/get, defaults, unknown keys and wrong types named in
 * the message, set_from_string, get_str's length protocol, and the schema. */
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

static int setup(void** state) {
  xsq_config* c = NULL;
  if (xsq_config_create(&c) != XSQ_OK) return -1;
  *state = c;
  return 0;
}

static int teardown(void** state) {
  xsq_config_destroy(*state);
  return 0;
}

/* The text of `key` from get_str (asserting it fits). */
static const char* text_of(const xsq_config* c, const char* key) {
  static char buf[256];
  size_t len = 0;
  CHECK_OK(xsq_config_get_str(c, key, buf, sizeof buf, &len));
  assert_int_equal(len, strlen(buf));
  return buf;
}

static void test_defaults(void** state) {
  xsq_config* c = *state;
  double d = 0.0;
  int64_t i = 0;
  int32_t b = -1;
  /* docs/protocol.md and the documented defaults. */
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.1);
  CHECK_OK(xsq_config_get_f64(c, "gamma", &d));
  assert_true(d == 0.99);
  CHECK_OK(xsq_config_get_f64(c, "epsilon.start", &d));
  assert_true(d == 1.0);
  CHECK_OK(xsq_config_get_f64(c, "epsilon.end", &d));
  assert_true(d == 0.25);
  CHECK_OK(xsq_config_get_i64(c, "epsilon.steps", &i));
  assert_int_equal(i, 50000);
  assert_string_equal(text_of(c, "epsilon.schedule"), "linear");
  CHECK_OK(xsq_config_get_i64(c, "seed", &i));
  assert_int_equal(i, 0);
  CHECK_OK(xsq_config_get_i64(c, "train.steps", &i));
  assert_int_equal(i, 80000);
  CHECK_OK(xsq_config_get_i64(c, "train.eval_every", &i));
  assert_int_equal(i, 500);
  CHECK_OK(xsq_config_get_i64(c, "train.eval_episodes", &i));
  assert_int_equal(i, 21);
  CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
  assert_int_equal(b, 1);
  CHECK_OK(xsq_config_get_i64(c, "train.seed", &i));
  assert_int_equal(i, 0);
  CHECK_OK(xsq_config_get_i64(c, "env.grid.max_steps", &i));
  assert_int_equal(i, 200);
  CHECK_OK(xsq_config_get_i64(c, "env.grid.actions", &i));
  assert_int_equal(i, 8);
  CHECK_OK(xsq_config_get_i64(c, "env.grid.cell_size", &i));
  assert_int_equal(i, 1);
  CHECK_OK(xsq_config_get_f64(c, "env.grid.slip", &d));
  assert_true(d == 0.0);
  assert_string_equal(text_of(c, "env.grid.features"), "unit");
  assert_string_equal(text_of(c, "env.grid.action_features"), "vector");
}

static void test_set_get_each_type(void** state) {
  xsq_config* c = *state;
  double d = 0.0;
  int64_t i = 0;
  int32_t b = -1;

  CHECK_OK(xsq_config_set_f64(c, "alpha", 0.375));
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.375);
  CHECK_OK(xsq_config_set_f64(c, "alpha", 0.5)); /* the last set wins */
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.5);

  CHECK_OK(xsq_config_set_i64(c, "epsilon.steps", 123456789012LL));
  CHECK_OK(xsq_config_get_i64(c, "epsilon.steps", &i));
  assert_true(i == 123456789012LL);
  CHECK_OK(xsq_config_set_i64(c, "seed", INT64_MIN));
  CHECK_OK(xsq_config_get_i64(c, "seed", &i));
  assert_true(i == INT64_MIN);

  CHECK_OK(xsq_config_set_bool(c, "train.eval_at_start", 0));
  CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
  assert_int_equal(b, 0);
  CHECK_OK(xsq_config_set_bool(c, "train.eval_at_start", 7)); /* any non-zero is true */
  CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
  assert_int_equal(b, 1);

  /* set_str copies its value. */
  char value[16];
  strcpy(value, "constant");
  CHECK_OK(xsq_config_set_str(c, "epsilon.schedule", value));
  strcpy(value, "XXXXXXXX");
  assert_string_equal(text_of(c, "epsilon.schedule"), "constant");
  CHECK_OK(xsq_config_set_str(c, "similarity.params", ""));
  assert_string_equal(text_of(c, "similarity.params"), "");

  /* get_str renders every type. */
  assert_string_equal(text_of(c, "alpha"), "0.5");
  assert_string_equal(text_of(c, "epsilon.steps"), "123456789012");
  assert_string_equal(text_of(c, "train.eval_at_start"), "true");
  CHECK_OK(xsq_config_set_bool(c, "train.eval_at_start", 0));
  assert_string_equal(text_of(c, "train.eval_at_start"), "false");
  /* A number's text reads back as the same double. */
  CHECK_OK(xsq_config_set_f64(c, "gamma", 0.1));
  assert_true(strtod(text_of(c, "gamma"), NULL) == 0.1);
  CHECK_OK(xsq_config_set_f64(c, "xsq.iota", 1e-300));
  assert_true(strtod(text_of(c, "xsq.iota"), NULL) == 1e-300);

  /* Configurations are independent. */
  xsq_config* other = NULL;
  CHECK_OK(xsq_config_create(&other));
  CHECK_OK(xsq_config_get_f64(other, "alpha", &d));
  assert_true(d == 0.1);
  xsq_config_destroy(other);
}

static void test_integer_for_number_key(void** state) {
  xsq_config* c = *state;
  double d = 0.0;
  int64_t i = 0;
  CHECK_OK(xsq_config_set_i64(c, "alpha", 1));
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 1.0);
  CHECK_OK(xsq_config_set_i64(c, "xsq.threshold.half_life", 4000));
  CHECK_OK(xsq_config_get_f64(c, "xsq.threshold.half_life", &d));
  assert_true(d == 4000.0);
  /* It is stored as a number: reading it as an integer is the wrong type. */
  CHECK_ERR(xsq_config_get_i64(c, "alpha", &i), XSQ_ERR_WRONG_TYPE, "xsq_config_get_i64",
            "'alpha'");
  /* The converse is not allowed: a number for an integer key. */
  CHECK_ERR(xsq_config_set_f64(c, "epsilon.steps", 10.0), XSQ_ERR_WRONG_TYPE, "xsq_config_set_f64",
            "'epsilon.steps'");
}

static void test_unknown_key(void** state) {
  xsq_config* c = *state;
  double d = 4.0;
  int64_t i = 4;
  int32_t b = 4;
  char buf[16] = "keep";
  size_t len = 4;
  const char* key = "no.such.key";

  CHECK_ERR(xsq_config_set_f64(c, key, 1.0), XSQ_ERR_UNKNOWN_KEY, "xsq_config_set_f64",
            "'no.such.key'");
  CHECK_ERR(xsq_config_set_i64(c, key, 1), XSQ_ERR_UNKNOWN_KEY, "xsq_config_set_i64",
            "'no.such.key'");
  CHECK_ERR(xsq_config_set_bool(c, key, 1), XSQ_ERR_UNKNOWN_KEY, "xsq_config_set_bool",
            "'no.such.key'");
  CHECK_ERR(xsq_config_set_str(c, key, "x"), XSQ_ERR_UNKNOWN_KEY, "xsq_config_set_str",
            "'no.such.key'");
  CHECK_ERR(xsq_config_set_from_string(c, key, "1"), XSQ_ERR_UNKNOWN_KEY,
            "xsq_config_set_from_string", "'no.such.key'");
  CHECK_ERR(xsq_config_get_f64(c, key, &d), XSQ_ERR_UNKNOWN_KEY, "xsq_config_get_f64",
            "'no.such.key'");
  CHECK_ERR(xsq_config_get_i64(c, key, &i), XSQ_ERR_UNKNOWN_KEY, "xsq_config_get_i64",
            "'no.such.key'");
  CHECK_ERR(xsq_config_get_bool(c, key, &b), XSQ_ERR_UNKNOWN_KEY, "xsq_config_get_bool",
            "'no.such.key'");
  CHECK_ERR(xsq_config_get_str(c, key, buf, sizeof buf, &len), XSQ_ERR_UNKNOWN_KEY,
            "xsq_config_get_str", "'no.such.key'");
  assert_true(d == 4.0);
  assert_int_equal(i, 4);
  assert_int_equal(b, 4);
  assert_string_equal(buf, "keep");
  /* Keys are exact: no case folding, no trimming, no prefix match. */
  CHECK_ERR(xsq_config_set_f64(c, "Alpha", 0.5), XSQ_ERR_UNKNOWN_KEY, "'Alpha'");
  CHECK_ERR(xsq_config_set_f64(c, "alpha ", 0.5), XSQ_ERR_UNKNOWN_KEY, "'alpha '");
  CHECK_ERR(xsq_config_set_i64(c, "train", 1), XSQ_ERR_UNKNOWN_KEY, "'train'");
  CHECK_ERR(xsq_config_set_i64(c, "", 1), XSQ_ERR_UNKNOWN_KEY, "''");
}

static void test_wrong_type(void** state) {
  xsq_config* c = *state;
  double d = 4.0;
  int64_t i = 4;
  int32_t b = 4;

  CHECK_ERR(xsq_config_set_f64(c, "train.eval_at_start", 1.0), XSQ_ERR_WRONG_TYPE,
            "xsq_config_set_f64", "'train.eval_at_start'");
  CHECK_ERR(xsq_config_set_f64(c, "epsilon.schedule", 1.0), XSQ_ERR_WRONG_TYPE,
            "xsq_config_set_f64", "'epsilon.schedule'");
  CHECK_ERR(xsq_config_set_i64(c, "epsilon.schedule", 1), XSQ_ERR_WRONG_TYPE, "xsq_config_set_i64",
            "'epsilon.schedule'");
  CHECK_ERR(xsq_config_set_i64(c, "train.eval_at_start", 1), XSQ_ERR_WRONG_TYPE,
            "xsq_config_set_i64", "'train.eval_at_start'");
  CHECK_ERR(xsq_config_set_bool(c, "alpha", 1), XSQ_ERR_WRONG_TYPE, "xsq_config_set_bool",
            "'alpha'");
  CHECK_ERR(xsq_config_set_bool(c, "train.steps", 1), XSQ_ERR_WRONG_TYPE, "xsq_config_set_bool",
            "'train.steps'");
  CHECK_ERR(xsq_config_set_str(c, "alpha", "0.5"), XSQ_ERR_WRONG_TYPE, "xsq_config_set_str",
            "'alpha'");
  CHECK_ERR(xsq_config_set_str(c, "train.steps", "10"), XSQ_ERR_WRONG_TYPE, "xsq_config_set_str",
            "'train.steps'");
  CHECK_ERR(xsq_config_set_str(c, "train.eval_at_start", "true"), XSQ_ERR_WRONG_TYPE,
            "xsq_config_set_str", "'train.eval_at_start'");

  CHECK_ERR(xsq_config_get_f64(c, "epsilon.schedule", &d), XSQ_ERR_WRONG_TYPE, "xsq_config_get_f64",
            "'epsilon.schedule'");
  CHECK_ERR(xsq_config_get_f64(c, "train.eval_at_start", &d), XSQ_ERR_WRONG_TYPE,
            "xsq_config_get_f64", "'train.eval_at_start'");
  CHECK_ERR(xsq_config_get_f64(c, "train.steps", &d), XSQ_ERR_WRONG_TYPE, "xsq_config_get_f64",
            "'train.steps'");
  CHECK_ERR(xsq_config_get_i64(c, "gamma", &i), XSQ_ERR_WRONG_TYPE, "xsq_config_get_i64",
            "'gamma'");
  CHECK_ERR(xsq_config_get_i64(c, "env.grid.features", &i), XSQ_ERR_WRONG_TYPE,
            "xsq_config_get_i64", "'env.grid.features'");
  CHECK_ERR(xsq_config_get_bool(c, "train.steps", &b), XSQ_ERR_WRONG_TYPE, "xsq_config_get_bool",
            "'train.steps'");
  CHECK_ERR(xsq_config_get_bool(c, "env.grid.features", &b), XSQ_ERR_WRONG_TYPE,
            "xsq_config_get_bool", "'env.grid.features'");
  assert_true(d == 4.0);
  assert_int_equal(i, 4);
  assert_int_equal(b, 4);
  /* A failed set leaves the value as it was. */
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.1);
}

static void test_non_finite_number(void** state) {
  xsq_config* c = *state;
  double d = 0.0;
  CHECK_ERR(xsq_config_set_f64(c, "alpha", NAN), XSQ_ERR_NUMERIC, "xsq_config_set_f64", "'alpha'");
  CHECK_ERR(xsq_config_set_f64(c, "alpha", INFINITY), XSQ_ERR_NUMERIC, "xsq_config_set_f64",
            "'alpha'");
  CHECK_ERR(xsq_config_set_f64(c, "alpha", -INFINITY), XSQ_ERR_NUMERIC, "xsq_config_set_f64",
            "'alpha'");
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.1);
}

static void test_set_from_string(void** state) {
  xsq_config* c = *state;
  double d = 0.0;
  int64_t i = 0;
  int32_t b = -1;

  CHECK_OK(xsq_config_set_from_string(c, "alpha", "0.5"));
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.5);
  CHECK_OK(xsq_config_set_from_string(c, "alpha", "1")); /* integer text for a number */
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 1.0);
  CHECK_OK(xsq_config_set_from_string(c, "xsq.iota", "2.5e-6"));
  CHECK_OK(xsq_config_get_f64(c, "xsq.iota", &d));
  assert_true(d == 2.5e-6);
  CHECK_OK(xsq_config_set_from_string(c, "train.steps", "80000"));
  CHECK_OK(xsq_config_get_i64(c, "train.steps", &i));
  assert_int_equal(i, 80000);
  CHECK_OK(xsq_config_set_from_string(c, "seed", "18446744073709551574")); /* 2^64 - 42 */
  CHECK_OK(xsq_config_get_i64(c, "seed", &i));
  assert_int_equal(i, -42);
  CHECK_OK(xsq_config_set_from_string(c, "epsilon.schedule", "constant"));
  assert_string_equal(text_of(c, "epsilon.schedule"), "constant");

  const char* truths[] = {"true", "1", "yes", "on"};
  const char* lies[] = {"false", "0", "no", "off"};
  for (size_t k = 0; k < 4; ++k) {
    CHECK_OK(xsq_config_set_from_string(c, "train.eval_at_start", lies[k]));
    CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
    assert_int_equal(b, 0);
    CHECK_OK(xsq_config_set_from_string(c, "train.eval_at_start", truths[k]));
    CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
    assert_int_equal(b, 1);
  }

  /* get_str's text parses back to the same value, for every type. */
  CHECK_OK(xsq_config_set_f64(c, "gamma", 0.3));
  char text[64];
  snprintf(text, sizeof text, "%s", text_of(c, "gamma"));
  CHECK_OK(xsq_config_set_f64(c, "gamma", 0.9));
  CHECK_OK(xsq_config_set_from_string(c, "gamma", text));
  CHECK_OK(xsq_config_get_f64(c, "gamma", &d));
  assert_true(d == 0.3);
}

static void test_set_from_string_errors(void** state) {
  xsq_config* c = *state;
  const char* fn = "xsq_config_set_from_string";
  struct {
    const char* key;
    const char* text;
  } bad[] = {
      {"train.steps", "abc"},
      {"train.steps", "12abc"},
      {"train.steps", "1.5"},
      {"train.steps", ""},
      {"train.steps", "99999999999999999999999"},
      {"alpha", "x0.5"},
      {"alpha", "0.5x"},
      {"alpha", ""},
      {"alpha", "1e999"},
      {"alpha", "nan"},
      {"alpha", "inf"},
      {"train.eval_at_start", "maybe"},
      {"train.eval_at_start", "TRUE!"},
      {"train.eval_at_start", ""},
  };
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    char quoted_key[64], quoted_text[64];
    snprintf(quoted_key, sizeof quoted_key, "'%s'", bad[k].key);
    snprintf(quoted_text, sizeof quoted_text, "'%s'", bad[k].text);
    CHECK_ERR(xsq_config_set_from_string(c, bad[k].key, bad[k].text), XSQ_ERR_WRONG_TYPE, fn,
              quoted_key, quoted_text);
  }
  CHECK_ERR(xsq_config_set_from_string(c, "no.such", "1"), XSQ_ERR_UNKNOWN_KEY, fn, "'no.such'");
  /* Nothing was changed by the failures. */
  int64_t i = 0;
  double d = 0.0;
  int32_t b = -1;
  CHECK_OK(xsq_config_get_i64(c, "train.steps", &i));
  assert_int_equal(i, 80000);
  CHECK_OK(xsq_config_get_f64(c, "alpha", &d));
  assert_true(d == 0.1);
  CHECK_OK(xsq_config_get_bool(c, "train.eval_at_start", &b));
  assert_int_equal(b, 1);
}

/* Seeds are uint64 (docs/reference/c-api-in-a-page.md): as text, 0 .. 18446744073709551615 is
 * accepted and stored as the int64 with the same bits (what xsq_config_set_i64 takes); "-1" and
 * 2^64 are out of range, naming the key, and leave the previous value. */
static void test_set_from_string_seeds(void** state) {
  xsq_config* c = *state;
  const char* fn = "xsq_config_set_from_string";
  const char* keys[] = {"seed", "train.seed"};
  for (size_t k = 0; k < 2; ++k) {
    int64_t v = 0;
    char quoted[64];
    snprintf(quoted, sizeof quoted, "'%s'", keys[k]);
    CHECK_OK(xsq_config_set_from_string(c, keys[k], "18446744073709551615"));
    CHECK_OK(xsq_config_get_i64(c, keys[k], &v));
    assert_true(v == -1);
    assert_string_equal(text_of(c, keys[k]), "18446744073709551615"); /* get_str parses back */
    CHECK_OK(xsq_config_set_i64(c, keys[k], -1)); /* the two's-complement bits stay accepted */
    CHECK_OK(xsq_config_set_from_string(c, keys[k], "0"));
    CHECK_OK(xsq_config_get_i64(c, keys[k], &v));
    assert_true(v == 0);
    CHECK_OK(xsq_config_set_from_string(c, keys[k], "5"));
    CHECK_ERR(xsq_config_set_from_string(c, keys[k], "-1"), XSQ_ERR_OUT_OF_RANGE, fn, quoted,
              "18446744073709551615");
    CHECK_ERR(xsq_config_set_from_string(c, keys[k], "18446744073709551616"), XSQ_ERR_OUT_OF_RANGE,
              fn, quoted);
    CHECK_ERR(xsq_config_set_from_string(c, keys[k], "5x"), XSQ_ERR_WRONG_TYPE, fn, quoted);
    CHECK_OK(xsq_config_get_i64(c, keys[k], &v));
    assert_true(v == 5);
  }
}

static void test_get_str_length_protocol(void** state) {
  xsq_config* c = *state;
  size_t len = 999;
  char buf[16];

  /* Length query. */
  CHECK_OK(xsq_config_get_str(c, "epsilon.schedule", NULL, 0, &len));
  assert_int_equal(len, 6); /* "linear" */
  CHECK_OK(xsq_config_get_str(c, "train.steps", NULL, 0, &len));
  assert_int_equal(len, 5); /* "80000" */

  /* Room for the text but not its NUL: too small, length still reported, buffer untouched. */
  memset(buf, 'z', sizeof buf);
  len = 0;
  CHECK_ERR(xsq_config_get_str(c, "epsilon.schedule", buf, 6, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_config_get_str", "buffer_len");
  assert_int_equal(len, 6);
  for (size_t k = 0; k < sizeof buf; ++k) assert_int_equal(buf[k], 'z');
  len = 0;
  CHECK_ERR(xsq_config_get_str(c, "epsilon.schedule", buf, 1, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_config_get_str");
  assert_int_equal(len, 6);
  /* Too small without out_len is still an error. */
  CHECK_ERR(xsq_config_get_str(c, "epsilon.schedule", buf, 3, NULL), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_config_get_str");

  /* Exactly the text and its NUL. */
  len = 0;
  CHECK_OK(xsq_config_get_str(c, "epsilon.schedule", buf, 7, &len));
  assert_int_equal(len, 6);
  assert_string_equal(buf, "linear");
  assert_int_equal(buf[7], 'z');

  /* An empty string needs one byte. */
  CHECK_OK(xsq_config_get_str(c, "similarity.params", NULL, 0, &len));
  assert_int_equal(len, 0);
  CHECK_ERR(xsq_config_get_str(c, "similarity.params", buf, 0, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_config_get_str");
  CHECK_OK(xsq_config_get_str(c, "similarity.params", buf, 1, &len));
  assert_string_equal(buf, "");
}

static void test_schema(void** state) {
  xsq_config* c = *state;
  const int32_t n = xsq_config_key_count();
  assert_true(n >= 18);
  const char** names = calloc((size_t)n, sizeof *names);
  assert_non_null(names);
  for (int32_t k = 0; k < n; ++k) {
    const char* name = NULL;
    const char* type = NULL;
    const char* doc = NULL;
    CHECK_OK(xsq_config_key_info(k, &name, &type, &doc));
    assert_non_null(name);
    assert_non_null(type);
    assert_non_null(doc);
    assert_true(strlen(name) > 0);
    assert_true(strlen(doc) > 0);
    for (int32_t m = 0; m < k; ++m) assert_string_not_equal(name, names[m]);
    names[k] = name;

    /* The reported type is the one the typed getter accepts, and get_str renders any type. */
    double d;
    int64_t i;
    int32_t b;
    size_t len = 0;
    if (strcmp(type, "int") == 0) {
      CHECK_OK(xsq_config_get_i64(c, name, &i));
      assert_int_equal(xsq_config_get_bool(c, name, &b), XSQ_ERR_WRONG_TYPE);
    } else if (strcmp(type, "f64") == 0) {
      CHECK_OK(xsq_config_get_f64(c, name, &d));
      assert_int_equal(xsq_config_get_i64(c, name, &i), XSQ_ERR_WRONG_TYPE);
    } else if (strcmp(type, "bool") == 0) {
      CHECK_OK(xsq_config_get_bool(c, name, &b));
      assert_int_equal(xsq_config_get_f64(c, name, &d), XSQ_ERR_WRONG_TYPE);
    } else if (strcmp(type, "str") == 0) {
      assert_int_equal(xsq_config_get_f64(c, name, &d), XSQ_ERR_WRONG_TYPE);
      assert_int_equal(xsq_config_get_i64(c, name, &i), XSQ_ERR_WRONG_TYPE);
      assert_int_equal(xsq_config_get_bool(c, name, &b), XSQ_ERR_WRONG_TYPE);
    } else {
      print_error("key '%s' has type '%s'\n", name, type);
      fail();
    }
    CHECK_OK(xsq_config_get_str(c, name, NULL, 0, &len));
    /* The string is static: the same pointer again. */
    const char* again = NULL;
    const char* again_type = NULL;
    const char* again_doc = NULL;
    CHECK_OK(xsq_config_key_info(k, &again, &again_type, &again_doc));
    assert_ptr_equal(again, name);
    assert_ptr_equal(again_doc, doc);
  }

  /* Every key the headers document is in the schema. */
  const char* documented[] = {"alpha",
                              "gamma",
                              "epsilon.schedule",
                              "epsilon.start",
                              "epsilon.end",
                              "epsilon.steps",
                              "seed",
                              "env.grid.cell_size",
                              "env.grid.actions",
                              "env.grid.slip",
                              "env.grid.features",
                              "env.grid.action_features",
                              "env.grid.max_steps",
                              "train.steps",
                              "train.eval_every",
                              "train.eval_episodes",
                              "train.eval_at_start",
                              "train.seed"};
  for (size_t k = 0; k < sizeof documented / sizeof documented[0]; ++k) {
    int found = 0;
    for (int32_t m = 0; m < n; ++m) found |= strcmp(names[m], documented[k]) == 0;
    if (!found) print_error("documented key '%s' not in the schema\n", documented[k]);
    assert_true(found);
  }
  free(names);

  const char* name = "sentinel";
  const char* type = "sentinel";
  const char* doc = "sentinel";
  CHECK_ERR(xsq_config_key_info(n, &name, &type, &doc), XSQ_ERR_OUT_OF_RANGE, "xsq_config_key_info",
            "index");
  CHECK_ERR(xsq_config_key_info(-1, &name, &type, &doc), XSQ_ERR_OUT_OF_RANGE,
            "xsq_config_key_info", "index");
  CHECK_ERR(xsq_config_key_info(INT32_MIN, &name, &type, &doc), XSQ_ERR_OUT_OF_RANGE,
            "xsq_config_key_info", "index");
  assert_string_equal(name, "sentinel");
  assert_string_equal(type, "sentinel");
  assert_string_equal(doc, "sentinel");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_defaults, setup, teardown),
      cmocka_unit_test_setup_teardown(test_set_get_each_type, setup, teardown),
      cmocka_unit_test_setup_teardown(test_integer_for_number_key, setup, teardown),
      cmocka_unit_test_setup_teardown(test_unknown_key, setup, teardown),
      cmocka_unit_test_setup_teardown(test_wrong_type, setup, teardown),
      cmocka_unit_test_setup_teardown(test_non_finite_number, setup, teardown),
      cmocka_unit_test_setup_teardown(test_set_from_string, setup, teardown),
      cmocka_unit_test_setup_teardown(test_set_from_string_errors, setup, teardown),
      cmocka_unit_test_setup_teardown(test_set_from_string_seeds, setup, teardown),
      cmocka_unit_test_setup_teardown(test_get_str_length_protocol, setup, teardown),
      cmocka_unit_test_setup_teardown(test_schema, setup, teardown),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
