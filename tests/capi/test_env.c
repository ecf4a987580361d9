/* Environments through the C ABI: the built-in scenarios, configuration overrides, maps from text
 * and files with their errors, features, state ids and coordinates, reset/step semantics and the
 * value-iteration optimum. */
/* This suite calls xsq_env_create_scenario (a fixture, or the function under test) and other
 * deprecated constructors, which are kept and must keep working: their warnings are silenced
 * here only. */
#define XSQ_NO_DEPRECATION_WARNINGS
#define _POSIX_C_SOURCE 200809L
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

/* The built-in base map (docs/gridworld.md). */
/* Map B, the built-in map. */
static const char* const kBase[7] = {".......", "......G", ".....~~", "......#",
                                     "..~.~.#", "..~.~..", "S.~.~.."};

static xsq_env* scenario(int32_t k, const xsq_config* config) {
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_scenario(k, config, &e));
  assert_non_null(e);
  return e;
}

static int32_t get_int(xsq_status (*fn)(const xsq_env*, int32_t*), const xsq_env* e) {
  int32_t v = -12345;
  CHECK_OK(fn(e, &v));
  return v;
}

/* A configuration with one integer / string key set. */
static xsq_config* config_i64(const char* key, int64_t value) {
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_i64(c, key, value));
  return c;
}

static xsq_config* config_str(const char* key, const char* value) {
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_str(c, key, value));
  return c;
}

/* All features of an environment, caller frees. */
static double* state_features(const xsq_env* e, size_t* n) {
  CHECK_OK(xsq_env_state_features(e, NULL, 0, n));
  double* buf = malloc(*n * sizeof *buf + 1);
  assert_non_null(buf);
  CHECK_OK(xsq_env_state_features(e, buf, *n, n));
  return buf;
}

/* ---------------------------------------------------------------------------------------------
 * Scenarios and options */

static void test_scenario_sizes(void** state) {
  (void)state;
  const int32_t states[3] = {S1_STATES, S2_STATES, S3_STATES};
  for (int32_t k = 1; k <= 3; ++k) {
    xsq_env* e = scenario(k, NULL);
    assert_int_equal(get_int(xsq_env_num_states, e), states[k - 1]);
    assert_int_equal(get_int(xsq_env_num_actions, e), 8);
    assert_int_equal(get_int(xsq_env_max_steps, e), 200);
    assert_int_equal(get_int(xsq_env_state_dim, e), 2);
    assert_int_equal(get_int(xsq_env_action_dim, e), 2);
    int32_t rows = 0, cols = 0;
    CHECK_OK(xsq_env_grid_size(e, &rows, &cols));
    assert_int_equal(rows, 7 * k);
    assert_int_equal(cols, 7 * k);
    /* The start, base cell (6, 0): fine cell (k*6 + (k-1)/2, k*0 + (k-1)/2). */
    const int32_t start = get_int(xsq_env_start_state, e);
    int32_t r = -1, c = -1;
    CHECK_OK(xsq_env_state_coords(e, start, &r, &c));
    assert_int_equal(r, 6 * k + (k - 1) / 2);
    assert_int_equal(c, (k - 1) / 2);
    int32_t s = -1;
    CHECK_OK(xsq_env_reset(e, &s));
    assert_int_equal(s, start);
    xsq_env_destroy(e);
  }
}

static void test_config_overrides(void** state) {
  (void)state;
  xsq_config* c = config_i64("env.grid.actions", 4);
  xsq_env* e = scenario(1, c);
  assert_int_equal(get_int(xsq_env_num_actions, e), 4);
  assert_int_equal(get_int(xsq_env_num_states, e), S1_STATES);
  size_t len = 0;
  CHECK_OK(xsq_env_action_features(e, NULL, 0, &len));
  assert_int_equal(len, 8);
  xsq_env_destroy(e);
  CHECK_OK(xsq_config_set_i64(c, "env.grid.actions", 5));
  e = scenario(3, c);
  assert_int_equal(get_int(xsq_env_num_actions, e), 5);
  assert_int_equal(get_int(xsq_env_num_states, e), S3_STATES);
  xsq_env_destroy(e);
  CHECK_OK(xsq_config_set_i64(c, "env.grid.actions", 9));
  e = scenario(1, c);
  assert_int_equal(get_int(xsq_env_num_actions, e), 9);
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  /* A cell size set in the configuration overrides the scenario's. */
  c = config_i64("env.grid.cell_size", 2);
  e = scenario(1, c);
  assert_int_equal(get_int(xsq_env_num_states, e), S2_STATES);
  xsq_env_destroy(e);
  CHECK_OK(xsq_config_set_i64(c, "env.grid.cell_size", 1));
  e = scenario(3, c);
  assert_int_equal(get_int(xsq_env_num_states, e), S1_STATES);
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  c = config_i64("env.grid.max_steps", 7);
  e = scenario(2, c);
  assert_int_equal(get_int(xsq_env_max_steps, e), 7);
  assert_int_equal(get_int(xsq_env_num_states, e), S2_STATES); /* the rest is the scenario's */
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  /* Keys unrelated to environments are ignored by it. */
  c = config_i64("train.steps", 5);
  e = scenario(1, c);
  assert_int_equal(get_int(xsq_env_num_states, e), S1_STATES);
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

static void test_bad_env_options(void** state) {
  (void)state;
  struct {
    const char* key;
    int64_t value;
    xsq_status status;
    const char* named; /* what the message names */
    int at_set;        /* outside the schema range: refused by xsq_config_set_i64; else by the
                          environment (not an int32, too many cells) */
  } ints[] = {
      {"env.grid.actions", 3, XSQ_ERR_INVALID_ARGUMENT, "env.grid.actions", 0},
      {"env.grid.actions", 6, XSQ_ERR_INVALID_ARGUMENT, "env.grid.actions", 0},
      {"env.grid.actions", 0, XSQ_ERR_INVALID_ARGUMENT, "env.grid.actions", 0},
      {"env.grid.cell_size", 0, XSQ_ERR_OUT_OF_RANGE, "env.grid.cell_size", 1},
      {"env.grid.cell_size", -2, XSQ_ERR_OUT_OF_RANGE, "env.grid.cell_size", 1},
      {"env.grid.cell_size", 1LL << 40, XSQ_ERR_OUT_OF_RANGE, "env.grid.cell_size", 0},
      /* too many fine cells for this map: the grid's limit, naming the cell size */
      {"env.grid.cell_size", 100000, XSQ_ERR_OUT_OF_RANGE, "cell_size", 0},
      {"env.grid.max_steps", 0, XSQ_ERR_OUT_OF_RANGE, "env.grid.max_steps", 1},
      {"env.grid.max_steps", -1, XSQ_ERR_OUT_OF_RANGE, "env.grid.max_steps", 1},
      {"env.grid.max_steps", 1LL << 33, XSQ_ERR_OUT_OF_RANGE, "env.grid.max_steps", 0},
  };
  for (size_t k = 0; k < sizeof ints / sizeof ints[0]; ++k) {
    if (ints[k].at_set) {
      xsq_config* c = NULL;
      CHECK_OK(xsq_config_create(&c));
      CHECK_ERR(xsq_config_set_i64(c, ints[k].key, ints[k].value), ints[k].status,
                "xsq_config_set_i64", ints[k].named);
      xsq_config_destroy(c);
      continue;
    }
    xsq_config* c = config_i64(ints[k].key, ints[k].value);
    xsq_env* e = NULL;
    CHECK_ERR(xsq_env_create_scenario(1, c, &e), ints[k].status, "xsq_env_create_scenario",
              ints[k].named);
    CHECK_ERR(xsq_env_create_map_string("S.G", c, &e), ints[k].status, "xsq_env_create_map_string",
              ints[k].named);
    assert_null(e);
    xsq_config_destroy(c);
  }

  const double slips[] = {-0.1, 1.5};
  for (size_t k = 0; k < 2; ++k) {
    xsq_config* c = NULL;
    xsq_env* e = NULL;
    CHECK_OK(xsq_config_create(&c));
    CHECK_ERR(xsq_config_set_f64(c, "env.grid.slip", slips[k]), XSQ_ERR_OUT_OF_RANGE,
              "xsq_config_set_f64", "env.grid.slip");
    CHECK_OK(xsq_env_create_scenario(1, c, &e)); /* the config kept slip 0 */
    xsq_env_destroy(e);
    xsq_config_destroy(c);
  }

  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_ERR(xsq_config_set_str(c, "env.grid.features", "bogus"), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_config_set_str", "env.grid.features", "bogus");
  CHECK_ERR(xsq_config_set_str(c, "env.grid.action_features", "angle"), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_config_set_str", "env.grid.action_features", "angle");
  xsq_config_destroy(c);
}

/* ---------------------------------------------------------------------------------------------
 * Features */

static void test_state_features_readings(void** state) {
  (void)state;
  for (int32_t k = 1; k <= 3; ++k) {
    xsq_config* cells_cfg = config_str("env.grid.features", "cells");
    xsq_config* fine_cfg = config_str("env.grid.features", "fine");
    xsq_config* unit_cfg = config_str("env.grid.features", "unit");
    xsq_env* dflt = scenario(k, NULL);
    xsq_env* unit = scenario(k, unit_cfg);
    xsq_env* cells = scenario(k, cells_cfg);
    xsq_env* fine = scenario(k, fine_cfg);
    const int32_t ns = get_int(xsq_env_num_states, dflt);
    size_t n_d = 0, n_u = 0, n_c = 0, n_f = 0;
    double* fd = state_features(dflt, &n_d);
    double* fu = state_features(unit, &n_u);
    double* fc = state_features(cells, &n_c);
    double* ff = state_features(fine, &n_f);
    assert_int_equal(n_d, (size_t)ns * 2);
    assert_int_equal(n_u, n_d);
    assert_int_equal(n_c, n_d);
    assert_int_equal(n_f, n_d);
    int differs = 0;
    for (int32_t s = 0; s < ns; ++s) {
      int32_t r = -1, col = -1;
      CHECK_OK(xsq_env_state_coords(dflt, s, &r, &col));
      /* Centre of the fine cell in base-cell units; unit divides by max(H, W) = 7. */
      const double br = (r + 0.5) / k, bc = (col + 0.5) / k;
      assert_float_equal(fc[2 * s], br, 1e-12);
      assert_float_equal(fc[2 * s + 1], bc, 1e-12);
      assert_float_equal(fu[2 * s], br / 7.0, 1e-12);
      assert_float_equal(fu[2 * s + 1], bc / 7.0, 1e-12);
      assert_true(fd[2 * s] == fu[2 * s] && fd[2 * s + 1] == fu[2 * s + 1]); /* default: unit */
      assert_true(ff[2 * s] == (double)r);
      assert_true(ff[2 * s + 1] == (double)col);
      differs |= fc[2 * s] != fu[2 * s];
    }
    assert_true(differs); /* env.grid.features=cells changes the values */
    free(fd);
    free(fu);
    free(fc);
    free(ff);
    xsq_env_destroy(dflt);
    xsq_env_destroy(unit);
    xsq_env_destroy(cells);
    xsq_env_destroy(fine);
    xsq_config_destroy(unit_cfg);
    xsq_config_destroy(cells_cfg);
    xsq_config_destroy(fine_cfg);
  }
}

static void test_action_features_readings(void** state) {
  (void)state;
  /* N, E, S, W, NE, SE, SW, NW; N is row - 1, E is column + 1. */
  const double moves[8][2] = {{-1, 0}, {0, 1}, {1, 0}, {0, -1}, {-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  double m[18];
  size_t len = 0;

  xsq_env* e = scenario(1, NULL);
  CHECK_OK(xsq_env_action_features(e, m, 18, &len));
  assert_int_equal(len, 16);
  for (int a = 0; a < 8; ++a) {
    assert_true(m[2 * a] == moves[a][0]);
    assert_true(m[2 * a + 1] == moves[a][1]);
  }
  xsq_env_destroy(e);

  xsq_config* c = config_str("env.grid.action_features", "length");
  e = scenario(1, c);
  assert_int_equal(get_int(xsq_env_action_dim, e), 1);
  CHECK_OK(xsq_env_action_features(e, m, 18, &len));
  assert_int_equal(len, 8);
  for (int a = 0; a < 8; ++a) assert_float_equal(m[a], a < 4 ? 1.0 : sqrt(2.0), 1e-12);
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  /* 9 actions: the last is "stay". */
  c = config_i64("env.grid.actions", 9);
  e = scenario(1, c);
  CHECK_OK(xsq_env_action_features(e, m, 18, &len));
  assert_int_equal(len, 18);
  assert_true(m[16] == 0.0 && m[17] == 0.0);
  xsq_env_destroy(e);

  /* With slip: (1 - slip) move(a) + slip mean(move(b), b != a), here 4 actions. */
  CHECK_OK(xsq_config_set_i64(c, "env.grid.actions", 4));
  CHECK_OK(xsq_config_set_f64(c, "env.grid.slip", 0.2));
  e = scenario(1, c);
  CHECK_OK(xsq_env_action_features(e, m, 18, &len));
  assert_int_equal(len, 8);
  for (int a = 0; a < 4; ++a) {
    double sr = 0.0, sc = 0.0;
    for (int b = 0; b < 4; ++b) {
      if (b == a) continue;
      sr += moves[b][0];
      sc += moves[b][1];
    }
    assert_float_equal(m[2 * a], 0.8 * moves[a][0] + 0.2 * sr / 3.0, 1e-12);
    assert_float_equal(m[2 * a + 1], 0.8 * moves[a][1] + 0.2 * sc / 3.0, 1e-12);
  }
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

static void test_feature_buffers(void** state) {
  (void)state;
  xsq_env* e = scenario(2, NULL);
  size_t len = 0;
  CHECK_OK(xsq_env_state_features(e, NULL, 0, &len));
  assert_int_equal(len, S2_STATES * 2);
  CHECK_OK(xsq_env_action_features(e, NULL, 0, &len));
  assert_int_equal(len, 8 * 2);

  /* A longer buffer is fine; the tail stays as it was. */
  double big[400];
  for (int k = 0; k < 400; ++k) big[k] = 42.0;
  len = 0;
  CHECK_OK(xsq_env_state_features(e, big, 400, &len));
  assert_int_equal(len, S1_Q_LEN);
  for (int k = S1_Q_LEN; k < 400; ++k) assert_true(big[k] == 42.0);
  for (int k = 0; k < S1_Q_LEN; ++k) assert_true(big[k] > 0.0 && big[k] < 1.0); /* unit features */

  /* One short: too small, with the length needed. */
  len = 0;
  CHECK_ERR(xsq_env_state_features(e, big, 303, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_state_features");
  assert_int_equal(len, S1_Q_LEN);
  CHECK_ERR(xsq_env_action_features(e, big, 1, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_action_features");
  assert_int_equal(len, 16);
  xsq_env_destroy(e);
}

/* ---------------------------------------------------------------------------------------------
 * State ids and coordinates */

static void test_state_id_coords_round_trip(void** state) {
  (void)state;
  for (int32_t k = 1; k <= 3; ++k) {
    xsq_env* e = scenario(k, NULL);
    const int32_t ns = get_int(xsq_env_num_states, e);
    int32_t rows = 0, cols = 0;
    CHECK_OK(xsq_env_grid_size(e, &rows, &cols));
    /* state -> cell -> state */
    int32_t prev_r = -1, prev_c = -1;
    for (int32_t s = 0; s < ns; ++s) {
      int32_t r = -1, c = -1, back = -2;
      CHECK_OK(xsq_env_state_coords(e, s, &r, &c));
      assert_true(r >= 0 && r < rows && c >= 0 && c < cols);
      CHECK_OK(xsq_env_state_id(e, r, c, &back));
      assert_int_equal(back, s);
      /* row-major order */
      assert_true(r > prev_r || (r == prev_r && c > prev_c));
      prev_r = r;
      prev_c = c;
    }
    /* cell -> state: exactly the open, start and goal cells are states */
    int32_t count = 0;
    for (int32_t r = 0; r < rows; ++r) {
      for (int32_t c = 0; c < cols; ++c) {
        int32_t id = -2;
        CHECK_OK(xsq_env_state_id(e, r, c, &id));
        const char cell = kBase[r / k][c / k];
        if (cell == '#' || cell == '~') {
          assert_int_equal(id, -1);
        } else {
          assert_true(id >= 0 && id < ns);
          int32_t rr = -1, cc = -1;
          CHECK_OK(xsq_env_state_coords(e, id, &rr, &cc));
          assert_int_equal(rr, r);
          assert_int_equal(cc, c);
          ++count;
        }
      }
    }
    assert_int_equal(count, ns);
    /* An obstacle and a cliff cell by name; off the grid is out of range. */
    int32_t id = 0;
    CHECK_OK(xsq_env_state_id(e, 3 * k, 6 * k, &id));
    assert_int_equal(id, -1);
    CHECK_OK(xsq_env_state_id(e, 2 * k, 5 * k, &id));
    assert_int_equal(id, -1);
    id = 5;
    CHECK_ERR(xsq_env_state_id(e, rows, 0, &id), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id");
    CHECK_ERR(xsq_env_state_id(e, 0, cols, &id), XSQ_ERR_OUT_OF_RANGE, "xsq_env_state_id");
    assert_int_equal(id, 5);
    xsq_env_destroy(e);
  }
}

/* ---------------------------------------------------------------------------------------------
 * Maps */

static void test_map_string(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_map_string("S#G\n...\n", NULL, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 5);
  assert_int_equal(get_int(xsq_env_num_actions, e), 8);
  assert_int_equal(get_int(xsq_env_max_steps, e), 200);
  assert_int_equal(get_int(xsq_env_start_state, e), 0);
  int32_t rows = 0, cols = 0, id = 0;
  CHECK_OK(xsq_env_grid_size(e, &rows, &cols));
  assert_int_equal(rows, 2);
  assert_int_equal(cols, 3);
  CHECK_OK(xsq_env_state_id(e, 0, 1, &id));
  assert_int_equal(id, -1); /* the obstacle */
  CHECK_OK(xsq_env_state_id(e, 0, 2, &id));
  assert_int_equal(id, 1); /* the goal */
  xsq_env_destroy(e);

  /* CRLF line ends and no final newline are accepted; options apply. */
  xsq_config* c = config_i64("env.grid.cell_size", 3);
  CHECK_OK(xsq_config_set_i64(c, "env.grid.actions", 4));
  CHECK_OK(xsq_env_create_map_string("S#G\r\n...", c, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 5 * 9);
  assert_int_equal(get_int(xsq_env_num_actions, e), 4);
  CHECK_OK(xsq_env_grid_size(e, &rows, &cols));
  assert_int_equal(rows, 6);
  assert_int_equal(cols, 9);
  int32_t r = -1, col = -1;
  CHECK_OK(xsq_env_state_coords(e, get_int(xsq_env_start_state, e), &r, &col));
  assert_int_equal(r, 1);
  assert_int_equal(col, 1);
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  /* The built-in map as text is scenario 1. */
  CHECK_OK(xsq_env_create_map_string(
      ".......\n......G\n.....~~\n......#\n..~.~.#\n..~.~..\nS.~.~..\n", NULL, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), S1_STATES);
  double opt = 0.0;
  CHECK_OK(xsq_env_solve(e, 0.99, NULL, 0, &opt));
  assert_float_equal(opt, 94.0, 1e-9);
  xsq_env_destroy(e);
  /* The first release's map (map A), shipped as a map file: 38 states, optimum 95. */
  CHECK_OK(xsq_env_create_map_file(XSQ_TEST_FIXTURES "/maps/map-a.map", NULL, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 38);
  CHECK_OK(xsq_env_solve(e, 0.99, NULL, 0, &opt));
  assert_float_equal(opt, 95.0, 1e-9);
  xsq_env_destroy(e);
}

static void test_map_file(void** state) {
  (void)state;
  char path[] = "/tmp/xsq_capi_map_XXXXXX";
  const int fd = mkstemp(path);
  assert_true(fd >= 0);
  const char* text = "S..#\n.~.G\n";
  assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
  close(fd);

  xsq_env* from_file = NULL;
  xsq_env* from_text = NULL;
  xsq_config* c = config_str("env.grid.features", "cells");
  CHECK_OK(xsq_env_create_map_file(path, c, &from_file));
  CHECK_OK(xsq_env_create_map_string(text, c, &from_text));
  assert_int_equal(get_int(xsq_env_num_states, from_file), 6);
  assert_int_equal(get_int(xsq_env_num_states, from_text), 6);
  size_t n1 = 0, n2 = 0;
  double* f1 = state_features(from_file, &n1);
  double* f2 = state_features(from_text, &n2);
  assert_int_equal(n1, n2);
  assert_memory_equal(f1, f2, n1 * sizeof(double));
  free(f1);
  free(f2);
  xsq_env_destroy(from_file);
  xsq_env_destroy(from_text);
  xsq_config_destroy(c);

  /* A parse error in a file starts with its path and gives the line and column. */
  FILE* f = fopen(path, "w");
  assert_non_null(f);
  fputs("S.G\n.?.\n", f);
  fclose(f);
  xsq_env* e = NULL;
  CHECK_ERR(xsq_env_create_map_file(path, NULL, &e), XSQ_ERR_PARSE, "xsq_env_create_map_file", path,
            "line 2", "column 2", "'?'");
  char prefix[128];
  snprintf(prefix, sizeof prefix, "xsq_env_create_map_file: %s: ", path);
  if (strncmp(xsq_last_error(), prefix, strlen(prefix)) != 0) {
    print_error("\"%s\" does not start with \"%s\"\n", xsq_last_error(), prefix);
    fail();
  }
  unlink(path);

  /* A missing file and a directory are I/O errors naming the path. */
  CHECK_ERR(xsq_env_create_map_file(path, NULL, &e), XSQ_ERR_IO, "xsq_env_create_map_file", path);
  CHECK_ERR(xsq_env_create_map_file("/nonexistent-dir/none.map", NULL, &e), XSQ_ERR_IO,
            "/nonexistent-dir/none.map");
  CHECK_ERR(xsq_env_create_map_file("/tmp", NULL, &e), XSQ_ERR_IO, "'/tmp'");
  assert_null(e);

  /* The checked-in fixture. */
  CHECK_OK(xsq_env_create_map_file(XSQ_TEST_FIXTURES "/maps/corridor.map", NULL, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 5); /* S~G / ... */
  xsq_env_destroy(e);
}

static void test_map_parse_errors(void** state) {
  (void)state;
  /* Located errors: line, column and the character. */
  struct {
    const char* map;
    const char* where[3];
  } located[] = {
      {"", {"line 1", "column 1", "empty"}},
      {"\n\n", {"line 1", "column 1", "empty"}},
      {"S.G\n..\n", {"line 2", "column 3", "ragged"}},
      {"S.G\n..#.\n", {"line 2", "column 4", "'.'"}},
      {"S.G\n.S.\n", {"line 2", "column 2", "'S'"}},
      {"S.X\n", {"line 1", "column 3", "'X'"}},
      {"S.G\n...\n.a.\n", {"line 3", "column 2", "'a'"}},
      {"S.G\n\n...\n", {"line 2", "column 1", "ragged"}},
  };
  for (size_t k = 0; k < sizeof located / sizeof located[0]; ++k) {
    xsq_env* e = NULL;
    CHECK_ERR(xsq_env_create_map_string(located[k].map, NULL, &e), XSQ_ERR_PARSE,
              "xsq_env_create_map_string", located[k].where[0], located[k].where[1],
              located[k].where[2]);
    assert_null(e);
  }
  /* Errors of the whole map. */
  xsq_env* e = NULL;
  CHECK_ERR(xsq_env_create_map_string("..G\n...\n", NULL, &e), XSQ_ERR_PARSE,
            "xsq_env_create_map_string", "no start");
  CHECK_ERR(xsq_env_create_map_string("S..\n...\n", NULL, &e), XSQ_ERR_PARSE,
            "xsq_env_create_map_string", "no goal");
  assert_null(e);
}

/* ---------------------------------------------------------------------------------------------
 * Reset and step */

typedef struct step_out {
  int32_t state, terminated, truncated;
  double reward;
} step_out;

static step_out step(xsq_env* e, int32_t action) {
  step_out o = {-9, -9, -9, -9.0};
  CHECK_OK(xsq_env_step(e, action, &o.state, &o.reward, &o.terminated, &o.truncated));
  return o;
}

static int32_t id_of(const xsq_env* e, int32_t r, int32_t c) {
  int32_t id = -2;
  CHECK_OK(xsq_env_state_id(e, r, c, &id));
  return id;
}

enum { N = 0, E = 1, S = 2, W = 3, NE = 4, SE = 5, SW = 6, NW = 7 };

/* On map A (the first release's map, a shipped map file), whose start has an obstacle and a cliff
 * a few moves away. */
static void test_step_dynamics(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_map_file(XSQ_TEST_FIXTURES "/maps/map-a.map", NULL, &e));
  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  assert_int_equal(s, id_of(e, 1, 1));

  step_out o = step(e, N);
  assert_int_equal(o.state, id_of(e, 0, 1));
  assert_true(o.reward == -1.0);
  assert_int_equal(o.terminated, 0);
  assert_int_equal(o.truncated, 0);
  o = step(e, N); /* off the grid: stay */
  assert_int_equal(o.state, id_of(e, 0, 1));
  assert_true(o.reward == -1.0);
  o = step(e, SE); /* (1, 2) */
  assert_int_equal(o.state, id_of(e, 1, 2));
  o = step(e, E); /* (1, 3) is an obstacle: stay */
  assert_int_equal(o.state, id_of(e, 1, 2));
  assert_true(o.reward == -1.0);
  o = step(e, SW); /* (2, 1) */
  o = step(e, S);  /* (3, 1) */
  o = step(e, S);  /* (4, 1) */
  assert_int_equal(o.state, id_of(e, 4, 1));
  o = step(e, S); /* (5, 1) is a cliff: back to the start, the episode goes on */
  assert_int_equal(o.state, id_of(e, 1, 1));
  assert_true(o.reward == -1.0);
  assert_int_equal(o.terminated, 0);
  assert_int_equal(o.truncated, 0);
  /* Out pointers may be NULL. */
  CHECK_OK(xsq_env_step(e, E, NULL, NULL, NULL, NULL));
  CHECK_OK(xsq_env_step(e, W, &s, NULL, NULL, NULL));
  assert_int_equal(s, id_of(e, 1, 1));
  xsq_env_destroy(e);
}

/* Walks the greedy policy of Q* (first maximal action) with reset/step; returns the return. */
static double walk_optimal_policy(xsq_env* e, int32_t* out_steps) {
  const int32_t ns = get_int(xsq_env_num_states, e);
  const int32_t na = get_int(xsq_env_num_actions, e);
  double* q = malloc(sizeof(double) * (size_t)ns * (size_t)na);
  assert_non_null(q);
  CHECK_OK(xsq_env_solve(e, 0.99, q, (size_t)ns * (size_t)na, NULL));
  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  double ret = 0.0;
  int32_t steps = 0;
  for (;;) {
    int32_t best = 0;
    for (int32_t a = 1; a < na; ++a)
      if (q[s * na + a] > q[s * na + best]) best = a;
    const step_out o = step(e, best);
    ++steps;
    ret += o.reward;
    s = o.state;
    if (o.terminated) {
      assert_true(o.reward == 100.0);
      assert_int_equal(o.truncated, 0);
      break;
    }
    assert_true(o.reward == -1.0);
    assert_int_equal(o.truncated, 0);
  }
  free(q);
  *out_steps = steps;
  return ret;
}

static void test_goal_terminates(void** state) {
  (void)state;
  xsq_env* e = scenario(1, NULL);
  int32_t steps = 0;
  const double ret = walk_optimal_policy(e, &steps);
  assert_float_equal(ret, 94.0, 1e-12);
  assert_int_equal(steps, 7); /* 100 - (n - 1) = 94 */
  /* The episode is over until the next reset. */
  CHECK_ERR(xsq_env_step(e, N, NULL, NULL, NULL, NULL), XSQ_ERR_STATE, "xsq_env_step");
  /* ...and a reset starts again from the start. */
  assert_float_equal(walk_optimal_policy(e, &steps), 94.0, 1e-12);
  xsq_env_destroy(e);

  /* Reaching the goal on the last allowed step is a termination, not a truncation. */
  xsq_config* c = config_i64("env.grid.max_steps", 1);
  CHECK_OK(xsq_env_create_map_string("SG\n", c, &e));
  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  const step_out o = step(e, E);
  assert_int_equal(o.terminated, 1);
  assert_int_equal(o.truncated, 0);
  assert_true(o.reward == 100.0);
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

static void test_truncation(void** state) {
  (void)state;
  xsq_config* c = config_i64("env.grid.max_steps", 5);
  xsq_env* e = scenario(1, c);
  for (int episode = 0; episode < 2; ++episode) {
    int32_t s = -1;
    CHECK_OK(xsq_env_reset(e, &s));
    for (int t = 1; t <= 5; ++t) {
      const step_out o = step(e, N);
      assert_true(o.reward == -1.0);
      assert_int_equal(o.terminated, 0);
      assert_int_equal(o.truncated, t == 5 ? 1 : 0);
    }
    CHECK_ERR(xsq_env_step(e, N, NULL, NULL, NULL, NULL), XSQ_ERR_STATE, "xsq_env_step");
  }
  xsq_env_destroy(e);
  xsq_config_destroy(c);

  /* The default: truncated at 200 steps. */
  e = scenario(1, NULL);
  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  double ret = 0.0;
  for (int t = 1; t <= 200; ++t) {
    const step_out o = step(e, W);
    ret += o.reward;
    assert_int_equal(o.truncated, t == 200 ? 1 : 0);
  }
  assert_true(ret == -200.0);
  CHECK_ERR(xsq_env_step(e, W, NULL, NULL, NULL, NULL), XSQ_ERR_STATE, "xsq_env_step");
  /* A reset in the middle of an episode starts a fresh one (step count included). */
  CHECK_OK(xsq_env_reset(e, &s));
  for (int t = 0; t < 150; ++t) step(e, W);
  CHECK_OK(xsq_env_reset(e, &s));
  for (int t = 1; t <= 199; ++t) assert_int_equal(step(e, W).truncated, 0);
  assert_int_equal(step(e, W).truncated, 1);
  xsq_env_destroy(e);
}

/* 300 steps with slip, resetting when an episode ends; the visited states into `out`. */
static void slippery_run(xsq_env* e, int32_t* out, int n) {
  int32_t s = -1;
  CHECK_OK(xsq_env_reset(e, &s));
  for (int t = 0; t < n; ++t) {
    const step_out o = step(e, (int32_t)(t % 8));
    out[t] = o.state;
    if (o.terminated || o.truncated) CHECK_OK(xsq_env_reset(e, &s));
  }
}

static void test_seeded_reproducibility(void** state) {
  (void)state;
  enum { kSteps = 300 };
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_f64(c, "env.grid.slip", 0.5));
  xsq_env* e = scenario(1, c);
  xsq_env* fresh = scenario(1, c);
  int32_t a[kSteps], b[kSteps], d[kSteps], z[kSteps], f[kSteps];

  CHECK_OK(xsq_env_seed(e, 42));
  slippery_run(e, a, kSteps);
  CHECK_OK(xsq_env_seed(e, 42));
  slippery_run(e, b, kSteps);
  assert_memory_equal(a, b, sizeof a);
  CHECK_OK(xsq_env_seed(e, 43));
  slippery_run(e, d, kSteps);
  assert_memory_not_equal(a, d, sizeof a);
  /* A new handle's stream is seed 0; reset does not reseed. */
  slippery_run(fresh, f, kSteps);
  CHECK_OK(xsq_env_seed(e, 0));
  slippery_run(e, z, kSteps);
  assert_memory_equal(f, z, sizeof f);
  slippery_run(e, z, kSteps);
  assert_memory_not_equal(f, z, sizeof f);
  xsq_env_destroy(e);
  xsq_env_destroy(fresh);

  /* Without slip the dynamics ignore the seed. */
  e = scenario(1, NULL);
  CHECK_OK(xsq_env_seed(e, 1));
  slippery_run(e, a, kSteps);
  CHECK_OK(xsq_env_seed(e, 2));
  slippery_run(e, b, kSteps);
  assert_memory_equal(a, b, sizeof a);
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

/* ---------------------------------------------------------------------------------------------
 * Value iteration */

static void test_solve_optimal_returns(void** state) {
  (void)state;
  const double eight[3] = {94.0, 88.0, 81.0};
  const double four[3] = {90.0, 80.0, 70.0};
  xsq_config* c4 = config_i64("env.grid.actions", 4);
  for (int32_t k = 1; k <= 3; ++k) {
    xsq_env* e8 = scenario(k, NULL);
    xsq_env* e4 = scenario(k, c4);
    double r8 = 0.0, r4 = 0.0;
    CHECK_OK(xsq_env_solve(e8, 0.99, NULL, 0, &r8));
    CHECK_OK(xsq_env_solve(e4, 0.99, NULL, 0, &r4));
    assert_float_equal(r8, eight[k - 1], 1e-9);
    assert_float_equal(r4, four[k - 1], 1e-9);
    /* Walking Q*'s greedy policy with step() collects exactly that return. */
    int32_t steps = 0;
    assert_float_equal(walk_optimal_policy(e8, &steps), eight[k - 1], 1e-12);
    assert_int_equal(steps, (int32_t)(101.0 - eight[k - 1]));
    assert_float_equal(walk_optimal_policy(e4, &steps), four[k - 1], 1e-12);
    xsq_env_destroy(e8);
    xsq_env_destroy(e4);
  }
  xsq_config_destroy(c4);

  /* Q* in the buffer: at the goal's neighbour, the move into the goal is worth 100. */
  xsq_env* e = scenario(1, NULL);
  double q[S1_Q_LEN];
  double ret = 0.0;
  CHECK_OK(xsq_env_solve(e, 0.99, q, S1_Q_LEN, &ret));
  const int32_t beside = id_of(e, 0, 6); /* north of the goal (1, 6) */
  assert_float_equal(q[beside * 8 + S], 100.0, 1e-9);
  for (int32_t a = 0; a < 8; ++a) assert_true(q[beside * 8 + a] <= q[beside * 8 + S]);
  xsq_env_destroy(e);
}

/* The failure return of each built-in environment (docs/protocol.md), none for an environment
 * without a model or without truncation, and the NULL checks. */
static int no_reset(void* user, uint64_t random, int32_t* out_state) {
  (void)user;
  (void)random;
  *out_state = 0;
  return 0;
}

static int no_step(void* user, int32_t state, int32_t action, uint64_t random,
                   int32_t* out_next_state, double* out_reward, int32_t* out_terminated) {
  (void)user;
  (void)action;
  (void)random;
  *out_next_state = state;
  *out_reward = -1.0;
  *out_terminated = 0;
  return 0;
}

static void test_failure_return(void** state) {
  (void)state;
  struct {
    const char* name;
    const char* key;
    int64_t value;
    double want;
  } cases[] = {{"grid", NULL, 0, -200.0},
               {"grid", "env.grid.max_steps", 50, -50.0},
               {"cliffwalking", NULL, 0, -200.0}, /* -max_steps, not 200 x the cliff's -100 */
               {"taxi", NULL, 0, -200.0},
               {"frozenlake", NULL, 0, 0.0}};
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
    xsq_config* c = cases[k].key != NULL ? config_i64(cases[k].key, cases[k].value) : NULL;
    xsq_env* e = NULL;
    CHECK_OK(xsq_env_create(cases[k].name, c, &e));
    int32_t has = -1;
    double value = 1.0;
    CHECK_OK(xsq_env_failure_return(e, &has, &value));
    assert_int_equal(has, 1);
    assert_true(value == cases[k].want);
    xsq_env_destroy(e);
    xsq_config_destroy(c);
  }
  const double xs[2] = {0.0, 1.0}, ms[1] = {0.0};
  xsq_env* cb = NULL;
  CHECK_OK(xsq_env_create_callbacks(2, 1, xs, 1, ms, 1, 10, no_reset, no_step, NULL, &cb));
  int32_t has = -1;
  double value = 1.0;
  CHECK_OK(xsq_env_failure_return(cb, &has, &value)); /* no model: none */
  assert_int_equal(has, 0);
  assert_true(value == 0.0);
  CHECK_ERR(xsq_env_failure_return(NULL, &has, &value), XSQ_ERR_NULL_ARGUMENT,
            "xsq_env_failure_return", "env");
  CHECK_ERR(xsq_env_failure_return(cb, NULL, &value), XSQ_ERR_NULL_ARGUMENT,
            "xsq_env_failure_return", "out_has");
  CHECK_ERR(xsq_env_failure_return(cb, &has, NULL), XSQ_ERR_NULL_ARGUMENT, "xsq_env_failure_return",
            "out_value");
  xsq_env_destroy(cb);
}

/* Registered environments by name: "grid" is listed and equals scenario k at cell size k. */
static void test_create_by_name(void** state) {
  (void)state;
  int found = 0;
  const int32_t n = xsq_env_type_count();
  assert_true(n >= 1);
  for (int32_t i = 0; i < n; ++i) {
    assert_non_null(xsq_env_type_name(i));
    if (strcmp(xsq_env_type_name(i), "grid") == 0) found = 1;
  }
  assert_true(found);
  assert_null(xsq_env_type_name(n));
  assert_null(xsq_env_type_name(-1));

  xsq_config* c2 = config_i64("env.grid.cell_size", 2);
  xsq_env* by_name = NULL;
  CHECK_OK(xsq_env_create("grid", c2, &by_name));
  xsq_env* s2 = scenario(2, NULL);
  assert_int_equal(get_int(xsq_env_num_states, by_name), get_int(xsq_env_num_states, s2));
  assert_int_equal(get_int(xsq_env_num_actions, by_name), 8);
  double r_name = 0.0, r_scenario = 0.0;
  CHECK_OK(xsq_env_solve(by_name, 0.99, NULL, 0, &r_name));
  CHECK_OK(xsq_env_solve(s2, 0.99, NULL, 0, &r_scenario));
  assert_true(r_name == r_scenario);
  assert_float_equal(r_name, 88.0, 1e-9);
  xsq_env_destroy(by_name);
  xsq_env_destroy(s2);
  xsq_config_destroy(c2);

  /* NULL config: the grid at cell size 1 (scenario 1). */
  xsq_env* d = NULL;
  CHECK_OK(xsq_env_create("grid", NULL, &d));
  assert_int_equal(get_int(xsq_env_num_states, d), S1_STATES);
  xsq_env_destroy(d);
}

/* A classic-control task through the C ABI: the handle's episode keeps its continuous state, and
 * training and evaluating an agent on the same handle (each on its own clone) leave it as it
 * was. Mountaincar from (-0.5, 0) with 20 x 20 bins: position bin floor(0.7 / 1.8 * 20) = 7,
 * velocity bin floor(0.07 / 0.14 * 20) = 10, state 7 * 20 + 10 = 150. */
static void test_stateful_control_env(void** state) {
  (void)state;
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_str(c, "env.mountaincar.start", "-0.5,0"));
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create("mountaincar", c, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 400);
  assert_int_equal(get_int(xsq_env_num_actions, e), 3);
  int32_t has = 0;
  double failure = 0.0;
  CHECK_OK(xsq_env_failure_return(e, &has, &failure));
  assert_int_equal(has, 1);
  assert_true(failure == -200.0);
  int32_t s = -1, term = -1, trunc = -1;
  double r = 0.0;
  CHECK_OK(xsq_env_reset(e, &s));
  assert_int_equal(s, 150);
  /* One push right: (-0.49917684300416926, 0.0008231569958307428), still state 150. */
  CHECK_OK(xsq_env_step(e, 2, &s, &r, &term, &trunc));
  assert_int_equal(s, 150);
  assert_true(r == -1.0);
  assert_int_equal(term, 0);

  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create("q", e, NULL, &a));
  xsq_config* o = config_i64("train.steps", 3000);
  CHECK_OK(xsq_config_set_i64(o, "train.eval_every", 100));
  CHECK_OK(xsq_agent_train(a, e, o, NULL, NULL));
  double mean = 0.0;
  CHECK_OK(xsq_agent_evaluate(a, e, 2, 7, &mean));
  assert_true(mean <= -1.0 && mean >= -200.0);
  /* The handle's episode goes on after its first step: 199 more steps of no push, truncated at
   * the 200th (from near the valley's bottom the car never reaches the goal). */
  int steps = 1;
  do {
    CHECK_OK(xsq_env_step(e, 1, &s, &r, &term, &trunc));
    ++steps;
  } while (!term && !trunc);
  assert_int_equal(steps, 200);
  assert_int_equal(trunc, 1);
  xsq_config_destroy(o);
  xsq_agent_destroy(a);
  xsq_env_destroy(e);
  xsq_config_destroy(c);
}

static void test_create_by_name_errors(void** state) {
  (void)state;
  xsq_env* e = (xsq_env*)&e; /* untouched on failure */
  xsq_env* const sentinel = e;
  CHECK_ERR(xsq_env_create("no_such_env", NULL, &e), XSQ_ERR_UNKNOWN_NAME, "xsq_env_create",
            "unknown environment 'no_such_env'", "expected one of:", "grid");
  assert_ptr_equal(e, sentinel);
  CHECK_ERR(xsq_env_create(NULL, NULL, &e), XSQ_ERR_NULL_ARGUMENT, "xsq_env_create", "name");
  CHECK_ERR(xsq_env_create("grid", NULL, NULL), XSQ_ERR_NULL_ARGUMENT, "xsq_env_create", "out");
  /* A key of the environment out of its range or choices names the key: where it is set when the
   * schema's range or choices refuse it, else when the environment is made. */
  xsq_config* c0 = NULL;
  CHECK_OK(xsq_config_create(&c0));
  CHECK_ERR(xsq_config_set_i64(c0, "env.grid.cell_size", 0), XSQ_ERR_OUT_OF_RANGE,
            "xsq_config_set_i64", "env.grid.cell_size", ">= 1");
  CHECK_ERR(xsq_config_set_str(c0, "env.grid.features", "polar"), XSQ_ERR_INVALID_ARGUMENT,
            "xsq_config_set_str", "env.grid.features", "'polar'", "unit, cells, fine");
  xsq_config_destroy(c0);
  xsq_config* c7 = config_i64("env.grid.actions", 7);
  CHECK_ERR(xsq_env_create("grid", c7, &e), XSQ_ERR_INVALID_ARGUMENT, "xsq_env_create",
            "environment 'grid'", "env.grid.actions", "7");
  xsq_config_destroy(c7);
  assert_ptr_equal(e, sentinel);
}

/* MDP files (docs/mdp-format.md): the shipped FrozenLake 4x4 file, a string, the writer's round
 * trip, and the errors (NULL arguments, a bad line named in xsq_last_error(), an unreadable file).
 */
static void test_mdp_file(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_mdp_file(XSQ_TEST_FIXTURES "/mdps/frozenlake-4x4.mdp", NULL, &e));
  assert_int_equal(get_int(xsq_env_num_states, e), 16);
  assert_int_equal(get_int(xsq_env_num_actions, e), 4);
  assert_int_equal(get_int(xsq_env_max_steps, e), 100);
  xsq_env* builtin = NULL;
  CHECK_OK(xsq_env_create("frozenlake", NULL, &builtin));
  double q1[64], q2[64], r1 = 0.0, r2 = 0.0;
  CHECK_OK(xsq_env_solve(e, 0.99, q1, 64, &r1));
  CHECK_OK(xsq_env_solve(builtin, 0.99, q2, 64, &r2));
  assert_true(r1 == r2);
  assert_memory_equal(q1, q2, sizeof q1);
  /* The generic call that replaces the deprecated xsq_env_create_mdp_file: the same MDP. */
  xsq_config* cfg = NULL;
  xsq_env* generic = NULL;
  double q3[64], r3 = 0.0;
  CHECK_OK(xsq_config_create(&cfg));
  CHECK_OK(xsq_config_set_str(cfg, "env.mdp.file", XSQ_TEST_FIXTURES "/mdps/frozenlake-4x4.mdp"));
  CHECK_OK(xsq_env_create("mdp", cfg, &generic));
  assert_int_equal(get_int(xsq_env_max_steps, generic), 100);
  CHECK_OK(xsq_env_solve(generic, 0.99, q3, 64, &r3));
  assert_true(r3 == r1);
  assert_memory_equal(q1, q3, sizeof q1);
  xsq_env_destroy(generic);
  xsq_config_destroy(cfg);

  /* Written out and read back from a string: the same text again. */
  size_t len = 0;
  CHECK_OK(xsq_env_write_mdp(builtin, NULL, 0, &len));
  assert_true(len > 100);
  char* text = malloc(len + 1);
  assert_non_null(text);
  CHECK_ERR(xsq_env_write_mdp(builtin, text, len, &len), XSQ_ERR_BUFFER_TOO_SMALL,
            "xsq_env_write_mdp", "buffer_len");
  CHECK_OK(xsq_env_write_mdp(builtin, text, len + 1, &len));
  assert_int_equal(strlen(text), len);
  xsq_env* back = NULL;
  CHECK_OK(xsq_env_create_mdp_string(text, NULL, &back));
  size_t len2 = 0;
  CHECK_OK(xsq_env_write_mdp(back, NULL, 0, &len2));
  assert_int_equal(len2, len);
  char* again = malloc(len2 + 1);
  assert_non_null(again);
  CHECK_OK(xsq_env_write_mdp(back, again, len2 + 1, NULL));
  assert_string_equal(text, again);
  free(again);
  free(text);
  xsq_env_destroy(back);
  xsq_env_destroy(builtin);
  xsq_env_destroy(e);

  /* Errors: *out untouched. */
  xsq_env* out = (xsq_env*)&out;
  void* sentinel = out;
  CHECK_ERR(xsq_env_create_mdp_file(NULL, NULL, &out), XSQ_ERR_NULL_ARGUMENT,
            "xsq_env_create_mdp_file", "'path'");
  CHECK_ERR(xsq_env_create_mdp_file("x.mdp", NULL, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  CHECK_ERR(xsq_env_create_mdp_string(NULL, NULL, &out), XSQ_ERR_NULL_ARGUMENT,
            "xsq_env_create_mdp_string", "'text'");
  CHECK_ERR(xsq_env_write_mdp(NULL, NULL, 0, NULL), XSQ_ERR_NULL_ARGUMENT, "'env'");
  CHECK_ERR(xsq_env_create_mdp_string("xsq-mdp 1\nstates 2 0\nactions 1 0\nmax_steps 5\n"
                                      "start 0 1\nt 0 0 0.5 1 0 1\n",
                                      NULL, &out),
            XSQ_ERR_PARSE,
            "xsq_env_create_mdp_string: <string>: line 6: t probability: ", "sum to 0.5");
  CHECK_ERR(xsq_env_create_mdp_string("xsq-mdp 3\n", NULL, &out), XSQ_ERR_PARSE,
            "<string>: line 1: header: unsupported version '3'");
  CHECK_ERR(xsq_env_create_mdp_file("/nonexistent-dir/none.mdp", NULL, &out), XSQ_ERR_IO,
            "xsq_env_create_mdp_file", "'/nonexistent-dir/none.mdp'");
  CHECK_ERR(xsq_env_create_mdp_file(XSQ_TEST_FIXTURES "/maps/corridor.map", NULL, &out),
            XSQ_ERR_PARSE, "/maps/corridor.map: line 1: header: the first line is not");
  assert_ptr_equal(out, sentinel);
}

static char* layout(const xsq_env* e, int32_t state) {
  size_t len = 0;
  CHECK_OK(xsq_env_layout(e, state, NULL, 0, &len));
  char* text = malloc(len + 1);
  assert_non_null(text);
  if (len > 0)
    CHECK_ERR(xsq_env_layout(e, state, text, len, &len), XSQ_ERR_BUFFER_TOO_SMALL, "xsq_env_layout",
              "buffer_len");
  CHECK_OK(xsq_env_layout(e, state, text, len + 1, &len));
  assert_int_equal(strlen(text), len);
  return text;
}

static void test_layout(void** state) {
  (void)state;
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_map_string("S.#\n..G\n", NULL, &e));
  char* text = layout(e, -1);
  assert_string_equal(text, "S.#\n..G\n");
  free(text);
  int32_t s = -1;
  CHECK_OK(xsq_env_state_id(e, 1, 1, &s));
  text = layout(e, s);
  assert_string_equal(text, "S.#\n.@G\n");
  free(text);
  CHECK_ERR(xsq_env_layout(e, 99, NULL, 0, NULL), XSQ_ERR_OUT_OF_RANGE, "xsq_env_layout", "state");
  CHECK_ERR(xsq_env_layout(e, -2, NULL, 0, NULL), XSQ_ERR_OUT_OF_RANGE, "state");
  CHECK_ERR(xsq_env_layout(NULL, -1, NULL, 0, NULL), XSQ_ERR_NULL_ARGUMENT, "'env'");
  xsq_env_destroy(e);

  CHECK_OK(xsq_env_create("frozenlake", NULL, &e));
  text = layout(e, 5);
  assert_string_equal(text, "SFFF\nF@FH\nFFFH\nHFFG\n");
  free(text);
  xsq_env_destroy(e);
  CHECK_OK(xsq_env_create("cliffwalking", NULL, &e));
  text = layout(e, 36);
  assert_string_equal(text + 3 * 13, "@CCCCCCCCCCG\n");
  free(text);
  xsq_env_destroy(e);
  CHECK_OK(xsq_env_create("taxi", NULL, &e));
  text = layout(e, 0); /* taxi at row 0, column 0, the passenger delivered at R */
  assert_true(strncmp(text, "+---------+\n|@:", 15) == 0);
  assert_non_null(strstr(text, "|Y| : |B: |\n+---------+\npassenger delivered at R\n"));
  free(text);
  text = layout(e, 328); /* taxi (3, 1), passenger at Y, destination R */
  assert_non_null(strstr(text, "| |@: | : |\n"));
  assert_non_null(strstr(text, "+---------+\npassenger at Y, destination R\n"));
  free(text);
  text = layout(e, -1); /* the bare map */
  assert_null(strstr(text, "passenger"));
  free(text);
  xsq_env_destroy(e);
  /* No layout: the empty text. */
  CHECK_OK(xsq_env_create_mdp_file(XSQ_TEST_FIXTURES "/mdps/frozenlake-4x4.mdp", NULL, &e));
  text = layout(e, 3);
  assert_string_equal(text, "");
  free(text);
  xsq_env_destroy(e);
}

/* Catastrophes (docs/algorithms.md, "Catastrophes"): a flags callback's flag, seen by
 * xsq_env_step_catastrophe and counted by xsq_agent_train_catastrophes; the built-in cliff. */
static int flag_step(void* user, int32_t state, int32_t action, uint64_t random,
                     int32_t* out_next_state, double* out_reward, int32_t* out_terminated,
                     int32_t* out_catastrophe) {
  (void)user;
  (void)random;
  /* One state, two actions: action 1 is a catastrophe; neither ends the episode. */
  *out_next_state = state;
  *out_reward = action == 1 ? -10.0 : -1.0;
  *out_terminated = 0;
  *out_catastrophe = action == 1;
  return 0;
}

static void test_catastrophes(void** state) {
  (void)state;
  const double xs[1] = {0.0};
  const double ms[2] = {0.0, 1.0};
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create_callbacks_flags(1, 2, xs, 1, ms, 1, 4, no_reset, flag_step, NULL, &e));
  int32_t s = -1, term = -1, trunc = -1, cat = -1;
  double r = 0.0;
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step_catastrophe(e, 1, &s, &r, &term, &trunc, &cat));
  assert_int_equal(cat, 1);
  assert_true(r == -10.0);
  CHECK_OK(xsq_env_step_catastrophe(e, 0, NULL, NULL, NULL, NULL, &cat));
  assert_int_equal(cat, 0);
  /* Every step of action 1 counts: with epsilon 1 the count is the number of action-1 steps. */
  xsq_config* c = NULL;
  CHECK_OK(xsq_config_create(&c));
  CHECK_OK(xsq_config_set_str(c, "epsilon.schedule", "constant"));
  CHECK_OK(xsq_config_set_f64(c, "epsilon.start", 1.0));
  xsq_agent* a = NULL;
  CHECK_OK(xsq_agent_create("q", e, c, &a));
  int64_t n = -1;
  CHECK_OK(xsq_agent_train_catastrophes(a, &n));
  assert_int_equal(n, 0);
  xsq_config* o = config_i64("train.steps", 1000);
  CHECK_OK(xsq_config_set_i64(o, "train.eval_every", 0));
  CHECK_OK(xsq_agent_train(a, e, o, NULL, NULL));
  CHECK_OK(xsq_agent_train_catastrophes(a, &n));
  assert_true(n > 400 && n < 600);
  CHECK_ERR(xsq_agent_train_catastrophes(NULL, &n), XSQ_ERR_NULL_ARGUMENT, "'agent'");
  CHECK_ERR(xsq_agent_train_catastrophes(a, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  CHECK_ERR(xsq_env_create_callbacks_flags(1, 2, xs, 1, ms, 1, 4, no_reset, NULL, NULL, &e),
            XSQ_ERR_NULL_ARGUMENT, "xsq_env_create_callbacks_flags", "'step'");
  CHECK_ERR(xsq_env_step_catastrophe(NULL, 0, NULL, NULL, NULL, NULL, NULL), XSQ_ERR_NULL_ARGUMENT,
            "'env'");
  xsq_agent_destroy(a);
  xsq_config_destroy(o);
  xsq_config_destroy(c);
  xsq_env_destroy(e);
  /* cliffwalking: east from the start is the cliff. */
  CHECK_OK(xsq_env_create("cliffwalking", NULL, &e));
  CHECK_OK(xsq_env_reset(e, &s));
  CHECK_OK(xsq_env_step_catastrophe(e, 1, &s, &r, &term, &trunc, &cat));
  assert_int_equal(cat, 1);
  assert_int_equal(s, 36);
  assert_true(r == -100.0);
  xsq_env_destroy(e);
}

/* The similarity structure's C entry: the NULL checks, a model-less environment and a range. */
static void test_similarity_structure(void** state) {
  (void)state;
  xsq_registry* reg = NULL;
  CHECK_OK(xsq_registry_default(&reg));
  xsq_similarity* f = NULL;
  if (xsq_similarity_create(reg, "inverse_distance", "", &f) != XSQ_OK)
    skip(); /* no plugins in this build */
  xsq_env* e = NULL;
  CHECK_OK(xsq_env_create("frozenlake", NULL, &e));
  xsq_similarity_structure out;
  memset(&out, 0, sizeof out);
  CHECK_OK(xsq_env_similarity_structure(e, f, 0.5, 0.99, &out));
  assert_int_equal(out.pairs, 11 * 4); /* 16 cells, 4 holes and the goal terminal */
  assert_true(out.threshold == 0.5);
  assert_true(out.similar_pairs > 0 && out.has_value_gap && out.has_action_agreement);
  assert_true(out.value_gap >= 0.0 && out.value_gap <= 1.0);
  CHECK_ERR(xsq_env_similarity_structure(e, f, 1.5, 0.99, &out), XSQ_ERR_OUT_OF_RANGE, "threshold");
  CHECK_ERR(xsq_env_similarity_structure(NULL, f, 0.5, 0.99, &out), XSQ_ERR_NULL_ARGUMENT, "'env'");
  CHECK_ERR(xsq_env_similarity_structure(e, NULL, 0.5, 0.99, &out), XSQ_ERR_NULL_ARGUMENT,
            "'similarity'");
  CHECK_ERR(xsq_env_similarity_structure(e, f, 0.5, 0.99, NULL), XSQ_ERR_NULL_ARGUMENT, "'out'");
  xsq_env_destroy(e);
  const double xs[1] = {0.0};
  const double ms[2] = {0.0, 1.0};
  CHECK_OK(xsq_env_create_callbacks_flags(1, 2, xs, 1, ms, 1, 4, no_reset, flag_step, NULL, &e));
  CHECK_ERR(xsq_env_similarity_structure(e, f, 0.5, 0.99, &out), XSQ_ERR_INVALID_ARGUMENT,
            "no exact model");
  xsq_env_destroy(e);
  xsq_similarity_destroy(f); /* the process-wide registry is not destroyed */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_create_by_name),
      cmocka_unit_test(test_stateful_control_env),
      cmocka_unit_test(test_failure_return),
      cmocka_unit_test(test_create_by_name_errors),
      cmocka_unit_test(test_scenario_sizes),
      cmocka_unit_test(test_config_overrides),
      cmocka_unit_test(test_bad_env_options),
      cmocka_unit_test(test_state_features_readings),
      cmocka_unit_test(test_action_features_readings),
      cmocka_unit_test(test_feature_buffers),
      cmocka_unit_test(test_state_id_coords_round_trip),
      cmocka_unit_test(test_map_string),
      cmocka_unit_test(test_map_file),
      cmocka_unit_test(test_map_parse_errors),
      cmocka_unit_test(test_step_dynamics),
      cmocka_unit_test(test_goal_terminates),
      cmocka_unit_test(test_truncation),
      cmocka_unit_test(test_seeded_reproducibility),
      cmocka_unit_test(test_solve_optimal_returns),
      cmocka_unit_test(test_mdp_file),
      cmocka_unit_test(test_layout),
      cmocka_unit_test(test_catastrophes),
      cmocka_unit_test(test_similarity_structure),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
