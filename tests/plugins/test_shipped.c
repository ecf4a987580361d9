/* The four shipped similarity plugins through the C ABI: hand-computed values, radius bounds
 * against brute force on random features, the contract check, and parameter errors. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "xsq/xsq.h"

static xsq_registry* registry;

static void assert_contains(const char* text, const char* needle) {
  if (strstr(text, needle) == NULL) fail_msg("'%s' does not contain '%s'", text, needle);
}

static void assert_close(double actual, double expected, double tol) {
  if (!(fabs(actual - expected) <= tol))
    fail_msg("%.17g differs from the expected %.17g by more than %g", actual, expected, tol);
}

static int setup(void** state) {
  int32_t added = 0;
  (void)state;
  if (xsq_registry_create(&registry) != XSQ_OK) return -1;
  if (xsq_registry_scan_folder(registry, XSQ_TEST_PLUGIN_DIR, &added) != XSQ_OK) return -1;
  return added == 4 ? 0 : -1;
}

static int teardown(void** state) {
  (void)state;
  xsq_registry_destroy(registry);
  return 0;
}

static xsq_similarity* make(const char* name, const char* params) {
  xsq_similarity* s = NULL;
  xsq_status st = xsq_similarity_create(registry, name, params, &s);
  if (st != XSQ_OK) fail_msg("create %s \"%s\": %s", name, params, xsq_last_error());
  return s;
}

static double f1(const xsq_similarity* s, const xsq_pair* p, const xsq_pair* q) {
  double out = -1.0;
  xsq_status st = xsq_similarity_evaluate(s, p, q, 1, &out);
  if (st != XSQ_OK) fail_msg("evaluate: %s", xsq_last_error());
  return out;
}

static xsq_pair mk(const double* s, size_t ns, const double* a, size_t na) {
  xsq_pair p;
  p.state = s;
  p.state_len = ns;
  p.action = a;
  p.action_len = na;
  return p;
}

static void test_listing(void** state) {
  static const char* names[] = {"gaussian", "inverse_distance", "jaccard", "mixed"};
  int32_t n = 0, i;
  size_t k;
  (void)state;
  assert_int_equal(xsq_registry_num_loaded(registry, &n), XSQ_OK);
  assert_int_equal(n, 4);
  for (k = 0; k < 4; ++k) {
    int found = 0;
    for (i = 0; i < n; ++i) {
      const char *name, *description, *version, *path;
      assert_int_equal(xsq_registry_loaded(registry, i, &name, &description, &version, &path),
                       XSQ_OK);
      if (strcmp(name, names[k]) != 0) continue;
      found = 1;
      assert_true(strlen(description) > 10);
      /* jaccard 1.1.0 declares its Jaccard bound (plugin ABI 1.1). */
      assert_string_equal(version, strcmp(names[k], "jaccard") == 0 ? "1.1.0" : "1.0.0");
      assert_contains(path, "/libxsq_");
      assert_contains(path, names[k]);
    }
    assert_true(found);
  }
  assert_int_equal(xsq_registry_num_refused(registry, &n), XSQ_OK);
  assert_int_equal(n, 0);
}

static void test_inverse_distance_values(void** state) {
  const double s0[2] = {0, 0}, s1[2] = {3, 4}, a0[2] = {1, 0}, a1[2] = {1, 1};
  const xsq_pair p = mk(s0, 2, a0, 2), q = mk(s1, 2, a1, 2);
  xsq_similarity* both = make("inverse_distance", "");
  xsq_similarity* st = make("inverse_distance", "parts=state");
  xsq_similarity* ac = make("inverse_distance", " parts = action ;");
  (void)state;
  /* ||x(s)-x(u)|| = 5, ||m(a)-m(b)|| = 1 */
  assert_close(f1(both, &p, &q), 1.0 / 7.0, 1e-15);
  assert_close(f1(st, &p, &q), 1.0 / 6.0, 1e-15);
  assert_close(f1(ac, &p, &q), 1.0 / 2.0, 1e-15);
  assert_true(f1(both, &p, &p) == 1.0);
  assert_close(f1(both, &q, &p), 1.0 / 7.0, 1e-15);
  xsq_similarity_destroy(both);
  xsq_similarity_destroy(st);
  xsq_similarity_destroy(ac);
}

static void test_gaussian_values(void** state) {
  const double s0[2] = {0, 0}, s1[2] = {3, 4}, a0[2] = {1, 0}, a1[2] = {1, 1};
  const xsq_pair p = mk(s0, 2, a0, 2), q = mk(s1, 2, a1, 2);
  xsq_similarity* def = make("gaussian", "");
  xsq_similarity* g = make("gaussian", "sigma_s=2;sigma_a=0.5");
  (void)state;
  /* defaults: 25/2 + 1/2 = 13 */
  assert_close(f1(def, &p, &q), exp(-13.0), 1e-18);
  /* 25/(2*4) + 1/(2*0.25) = 3.125 + 2 */
  assert_close(f1(g, &p, &q), exp(-5.125), 1e-15);
  assert_true(f1(g, &p, &p) == 1.0);
  xsq_similarity_destroy(def);
  xsq_similarity_destroy(g);
}

static void test_jaccard_values(void** state) {
  const double ps[3] = {1, 0, 2}, pa[2] = {0, 1}, qs[3] = {1, 1, 0}, qa[2] = {0, 1};
  const double zs[3] = {0, 0, 0}, za[2] = {0, 0};
  const xsq_pair p = mk(ps, 3, pa, 2), q = mk(qs, 3, qa, 2), z = mk(zs, 3, za, 2);
  const xsq_pair shorter = mk(qs, 2, qa, 2); /* state {0, 1} */
  xsq_similarity* j = make("jaccard", "");
  xsq_similarity* js = make("jaccard", "parts=state");
  xsq_similarity* ja = make("jaccard", "parts=action");
  (void)state;
  /* P = {s0, s2, a1}, Q = {s0, s1, a1}: |P n Q| = 2, |P u Q| = 4 */
  assert_true(f1(j, &p, &q) == 0.5);
  assert_true(f1(js, &p, &q) == 1.0 / 3.0);
  assert_true(f1(ja, &p, &q) == 1.0);
  assert_true(f1(j, &z, &z) == 1.0); /* empty vs empty */
  assert_true(f1(j, &p, &z) == 0.0);
  assert_true(f1(j, &p, &shorter) == 0.5); /* missing features count as zero */
  assert_true(f1(j, &p, &p) == 1.0);
  xsq_similarity_destroy(j);
  xsq_similarity_destroy(js);
  xsq_similarity_destroy(ja);
}

static void test_mixed_values(void** state) {
  const double ps[3] = {0, 0, 7}, pa[2] = {1, 0}, qs[3] = {1, 0, 7}, qa[2] = {1, 1};
  const double rs[3] = {1, 0, 8};
  const xsq_pair p = mk(ps, 3, pa, 2), q = mk(qs, 3, qa, 2), r = mk(rs, 3, qa, 2);
  xsq_similarity* m = make("mixed", "gaussian=0,1:sigma=0.5:w=2;match=2;jaccard=3,4");
  xsq_similarity* ranged = make("mixed", "gaussian=0-1:sigma=0.5:w=2; match=2 ;jaccard=3-4:w=1");
  xsq_similarity* two = make("mixed", "match=2;match=0:w=3");
  (void)state;
  /* gaussian over columns 0,1: d^2 = 1, exp(-1/(2*0.25)) = e^-2; match on 2: 7 == 7; jaccard over
   * columns 3,4 (the action): {3} vs {3,4} = 1/2. (2 e^-2 + 1 + 0.5) / 4 */
  assert_close(f1(m, &p, &q), (2.0 * exp(-2.0) + 1.5) / 4.0, 1e-15);
  assert_close(f1(ranged, &p, &q), (2.0 * exp(-2.0) + 1.5) / 4.0, 1e-15);
  /* column 2 differs: (2 e^-2 + 0 + 0.5) / 4 */
  assert_close(f1(m, &p, &r), (2.0 * exp(-2.0) + 0.5) / 4.0, 1e-15);
  assert_true(f1(m, &p, &p) == 1.0);
  /* match=2 (w 1) holds, match=0 (w 3) does not: 1/4 */
  assert_true(f1(two, &p, &q) == 0.25);
  xsq_similarity_destroy(m);
  xsq_similarity_destroy(ranged);
  xsq_similarity_destroy(two);
}

static void test_mixed_columns_beyond_features(void** state) {
  const double s[2] = {0, 0}, a[2] = {1, 0};
  const xsq_pair p = mk(s, 2, a, 2);
  xsq_similarity* m = make("mixed", "gaussian=0,9");
  double out;
  (void)state;
  assert_int_equal(xsq_similarity_evaluate(m, &p, &p, 1, &out), XSQ_ERR_INVALID_ARGUMENT);
  assert_contains(xsq_last_error(), "similarity 'mixed'");
  assert_contains(xsq_last_error(), "column 9 is used but the pairs have only 4 columns");
  xsq_similarity_destroy(m);
}

static void test_feature_lengths_must_match(void** state) {
  const double s[3] = {0, 0, 0}, a[2] = {1, 0};
  const xsq_pair p = mk(s, 2, a, 2), q = mk(s, 3, a, 2);
  static const char* names[] = {"inverse_distance", "gaussian", "mixed"};
  size_t k;
  (void)state;
  for (k = 0; k < 3; ++k) {
    xsq_similarity* f = make(names[k], k == 2 ? "gaussian=0" : "");
    double out;
    assert_int_equal(xsq_similarity_evaluate(f, &p, &q, 1, &out), XSQ_ERR_INVALID_ARGUMENT);
    assert_contains(xsq_last_error(), "pair 0 of the batch has 3 state and 2 action features");
    xsq_similarity_destroy(f);
  }
}

/* Uniform in [lo, hi) from a small LCG (the test must not depend on the C library's rand). */
static uint64_t lcg = 12345;
static double uniform(double lo, double hi) {
  lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
  return lo + (hi - lo) * (double)(lcg >> 11) / 9007199254740992.0;
}

#define NS 300
#define NA 8

/* For every p of the first 40 states x all actions against all NS x NA pairs: f >= delta implies a
 * state distance <= R(delta), and (for a tight bound) some pair comes close to R. */
static void radius_against_brute_force(const char* name, const char* params, int tight) {
  static double xs[NS][2], ms[NA][2];
  static xsq_pair batch[NS * NA];
  static double out[NS * NA];
  static const double deltas[] = {0.5, 0.6, 0.8, 0.9, 0.95, 1.0};
  xsq_similarity* f = make(name, params);
  size_t i, j, d;
  int32_t has = 0;
  for (i = 0; i < NS; ++i) xs[i][0] = uniform(0, 1), xs[i][1] = uniform(0, 1);
  for (j = 0; j < NA; ++j) ms[j][0] = uniform(-1, 1), ms[j][1] = uniform(-1, 1);
  for (i = 0; i < NS; ++i)
    for (j = 0; j < NA; ++j) batch[i * NA + j] = mk(xs[i], 2, ms[j], 2);
  for (d = 0; d < sizeof deltas / sizeof deltas[0]; ++d) {
    const double delta = deltas[d];
    double r = -1.0, max_in = 0.0;
    size_t within = 0;
    assert_int_equal(xsq_similarity_radius(f, delta, &has, &r), XSQ_OK);
    assert_int_equal(has, 1);
    for (i = 0; i < 40; ++i) {
      for (j = 0; j < NA; ++j) {
        const xsq_pair p = mk(xs[i], 2, ms[j], 2);
        size_t k;
        assert_int_equal(xsq_similarity_evaluate(f, &p, batch, NS * NA, out), XSQ_OK);
        for (k = 0; k < NS * NA; ++k) {
          const double dx = xs[i][0] - batch[k].state[0], dy = xs[i][1] - batch[k].state[1];
          const double dist = sqrt(dx * dx + dy * dy);
          if (out[k] < delta) continue;
          ++within;
          if (dist > r)
            fail_msg("%s(%s): f = %.17g >= delta %g but the state distance %.17g > R = %.17g", name,
                     params, out[k], delta, dist, r);
          if (dist > max_in) max_in = dist;
        }
      }
    }
    assert_true(within > 0);
    if (tight && delta < 1.0 && r < 0.7 && max_in < 0.8 * r)
      fail_msg("%s(%s): the bound R(%g) = %g is loose: the farthest pair within is at %g", name,
               params, delta, r, max_in);
    if (delta == 1.0) assert_true(r < 1e-8);
  }
  xsq_similarity_destroy(f);
}

static void test_radius_inverse_distance(void** state) {
  xsq_similarity* a = make("inverse_distance", "parts=action");
  int32_t has = -1;
  double r = -1.0;
  (void)state;
  radius_against_brute_force("inverse_distance", "", 1);
  radius_against_brute_force("inverse_distance", "parts=state", 1);
  assert_int_equal(xsq_similarity_radius(a, 0.5, &has, &r), XSQ_OK);
  assert_int_equal(has, 0); /* parts=action bounds no state distance */
  xsq_similarity_destroy(a);
  a = make("inverse_distance", "");
  assert_int_equal(xsq_similarity_radius(a, 0.5, &has, &r), XSQ_OK);
  assert_close(r, 1.0, 1e-8); /* 1/delta - 1 */
  xsq_similarity_destroy(a);
}

static void test_radius_gaussian(void** state) {
  xsq_similarity* g = make("gaussian", "sigma_s=2");
  int32_t has = -1;
  double r = -1.0;
  (void)state;
  radius_against_brute_force("gaussian", "sigma_s=0.3;sigma_a=0.7", 1);
  radius_against_brute_force("gaussian", "", 1);
  assert_int_equal(xsq_similarity_radius(g, 0.5, &has, &r), XSQ_OK);
  assert_int_equal(has, 1);
  assert_close(r, 2.0 * sqrt(-2.0 * log(0.5)), 1e-8);
  xsq_similarity_destroy(g);
}

static void test_no_radius_for_jaccard_and_mixed(void** state) {
  xsq_similarity* j = make("jaccard", "");
  xsq_similarity* m = make("mixed", "gaussian=0,1");
  int32_t has = -1;
  (void)state;
  assert_int_equal(xsq_similarity_radius(j, 0.5, &has, NULL), XSQ_OK);
  assert_int_equal(has, 0);
  assert_int_equal(xsq_similarity_radius(m, 0.5, &has, NULL), XSQ_OK);
  assert_int_equal(has, 0);
  xsq_similarity_destroy(j);
  xsq_similarity_destroy(m);
}

/* Plugin ABI 1.1: jaccard with parts=state declares J(delta) = delta (lowered by 1e-9), the other
 * parts none; the contract check holds it to that on the shipped plugin (test_contract_check). */
static void test_jaccard_bound(void** state) {
  xsq_similarity* js = make("jaccard", "parts=state");
  xsq_similarity* jb = make("jaccard", "");
  xsq_similarity* ja = make("jaccard", "parts=action");
  xsq_similarity* g = make("gaussian", "");
  const double deltas[] = {0.1, 0.5, 0.75, 1.0};
  int32_t has = -1;
  double bound = -1.0;
  size_t k;
  (void)state;
  for (k = 0; k < sizeof deltas / sizeof deltas[0]; ++k) {
    assert_int_equal(xsq_similarity_jaccard_bound(js, deltas[k], &has, &bound), XSQ_OK);
    assert_int_equal(has, 1);
    assert_true(bound == deltas[k] - 1e-9);
  }
  assert_int_equal(xsq_similarity_jaccard_bound(js, 0.5, &has, NULL), XSQ_OK); /* NULL bound */
  assert_int_equal(xsq_similarity_jaccard_bound(jb, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 0);
  assert_true(bound == 0.0);
  assert_int_equal(xsq_similarity_jaccard_bound(ja, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 0);
  assert_int_equal(xsq_similarity_jaccard_bound(g, 0.5, &has, &bound), XSQ_OK);
  assert_int_equal(has, 0);
  assert_int_equal(xsq_similarity_jaccard_bound(js, 0.0, &has, &bound), XSQ_ERR_OUT_OF_RANGE);
  assert_contains(xsq_last_error(), "argument 'delta' must be in (0, 1]");
  assert_int_equal(xsq_similarity_jaccard_bound(js, 1.5, &has, &bound), XSQ_ERR_OUT_OF_RANGE);
  assert_int_equal(xsq_similarity_jaccard_bound(js, 0.5, NULL, &bound), XSQ_ERR_NULL_ARGUMENT);
  assert_contains(xsq_last_error(), "out_has_bound");
  assert_int_equal(xsq_similarity_jaccard_bound(NULL, 0.5, &has, &bound), XSQ_ERR_NULL_ARGUMENT);
  xsq_similarity_destroy(js);
  xsq_similarity_destroy(jb);
  xsq_similarity_destroy(ja);
  xsq_similarity_destroy(g);
}

static void test_contract_check(void** state) {
  static double xs[50][3], ms[6][2];
  static const struct {
    const char* name;
    const char* params;
  } cases[] = {
      {"inverse_distance", ""},
      {"inverse_distance", "parts=state"},
      {"gaussian", "sigma_s=0.2"},
      {"jaccard", ""},
      {"jaccard", "parts=state"},
      {"mixed", "gaussian=0,1:sigma=0.4:w=3;match=2;jaccard=3-4:w=0.5"},
  };
  size_t i, j;
  (void)state;
  for (i = 0; i < 50; ++i) {
    xs[i][0] = uniform(0, 1);
    xs[i][1] = uniform(0, 1);
    xs[i][2] = (double)(i % 3); /* a category */
  }
  for (j = 0; j < 6; ++j) {
    ms[j][0] = (double)(j % 2);
    ms[j][1] = (double)(j / 3);
  }
  for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    xsq_similarity* f = make(cases[i].name, cases[i].params);
    if (xsq_similarity_check(f, &xs[0][0], 50, 3, &ms[0][0], 6, 2, 3000, i) != XSQ_OK)
      fail_msg("%s(%s): %s", cases[i].name, cases[i].params, xsq_last_error());
    xsq_similarity_destroy(f);
  }
}

static void test_parameter_errors(void** state) {
  static const struct {
    const char* name;
    const char* params;
    const char* needle;
  } cases[] = {
      {"inverse_distance", "parts=foo",
       "parameter 'parts': 'foo' is not one of both, state, action"},
      {"inverse_distance", "norm=2", "unknown parameter 'norm' (known: parts)"},
      {"inverse_distance", "parts=state;parts=action", "parameter 'parts' is given twice"},
      {"inverse_distance", "parts", "parameter item 'parts' is not key=value"},
      {"inverse_distance", "=state", "has an empty key"},
      {"gaussian", "sigma_s=0", "parameter 'sigma_s' must be > 0, got 0"},
      {"gaussian", "sigma_a=-1", "parameter 'sigma_a' must be > 0, got -1"},
      {"gaussian", "sigma_s=abc", "parameter 'sigma_s': 'abc' is not a number"},
      {"gaussian", "sigma_s=0.5x", "parameter 'sigma_s': '0.5x' is not a number"},
      {"gaussian", "sigma_s=0.1,sigma_a=1.0",
       "parameter 'sigma_s': '0.1,sigma_a=1.0' is not a number (parameters are separated by "
       "';', not ',')"},
      {"gaussian", "sigma_a=inf", "parameter 'sigma_a': 'inf' is not finite"},
      {"gaussian", "sigma_s=", "parameter 'sigma_s' has no value"},
      {"gaussian", "sigma=1", "unknown parameter 'sigma' (known: sigma_s, sigma_a)"},
      {"gaussian", "Sigma_s=1", "parameter key 'Sigma_s' is not [a-z0-9_]+"},
      {"gaussian", "sigma_s=1e-200", "'sigma_s' and 'sigma_a' must be large enough"},
      {"jaccard", "x=1", "unknown parameter 'x' (known: parts)"},
      {"mixed", "", "no component given"},
      {"mixed", "cosine=0", "unknown parameter 'cosine' (known: gaussian, match, jaccard)"},
      {"mixed", "gaussian=", "component 1 (gaussian): no columns given"},
      {"mixed", "gaussian=a", "component 1 (gaussian): bad column 'a'"},
      {"mixed", "match=0;gaussian=0,0", "component 2 (gaussian): column 0 is listed twice"},
      {"mixed", "gaussian=0-2,1", "column 1 is listed twice"},
      {"mixed", "gaussian=3-1", "empty column range '3-1'"},
      {"mixed", "gaussian=1-", "bad column range '1-'"},
      {"mixed", "jaccard=0,", "ends with ','"},
      {"mixed", "jaccard=0,,1", "an empty or overlong item"},
      {"mixed", "gaussian=-1", "bad column '-1'"},
      {"mixed", "gaussian=99999999", "column 99999999 is too large"},
      {"mixed", "match=0:w=0", "component 1 (match): option 'w' must be > 0, got 0"},
      {"mixed", "match=0:w=-2", "option 'w' must be > 0, got -2"},
      {"mixed", "match=0:w=x", "option 'w': 'x' is not a number"},
      {"mixed", "match=0:sigma=1", "unknown option 'sigma' (known: w)"},
      {"mixed", "gaussian=0:w=2:w=3", "option 'w' is given twice"},
      {"mixed", "gaussian=0:sigma=0", "option 'sigma' must be > 0"},
      {"mixed", "gaussian=0:sigma", "option 'sigma' is not name=value"},
  };
  size_t i;
  (void)state;
  for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    xsq_similarity* s = NULL;
    char label[64];
    xsq_status st = xsq_similarity_create(registry, cases[i].name, cases[i].params, &s);
    if (st != XSQ_ERR_PLUGIN_CREATE)
      fail_msg("%s \"%s\": status %d, expected XSQ_ERR_PLUGIN_CREATE (%s)", cases[i].name,
               cases[i].params, (int)st, xsq_last_error());
    assert_null(s);
    snprintf(label, sizeof label, "similarity '%s'", cases[i].name);
    assert_contains(xsq_last_error(), label);
    assert_contains(xsq_last_error(), cases[i].needle);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_listing),
      cmocka_unit_test(test_inverse_distance_values),
      cmocka_unit_test(test_gaussian_values),
      cmocka_unit_test(test_jaccard_values),
      cmocka_unit_test(test_mixed_values),
      cmocka_unit_test(test_mixed_columns_beyond_features),
      cmocka_unit_test(test_feature_lengths_must_match),
      cmocka_unit_test(test_radius_inverse_distance),
      cmocka_unit_test(test_radius_gaussian),
      cmocka_unit_test(test_no_radius_for_jaccard_and_mixed),
      cmocka_unit_test(test_jaccard_bound),
      cmocka_unit_test(test_contract_check),
      cmocka_unit_test(test_parameter_errors),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
