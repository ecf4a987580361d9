/* The C driver of the conformance suite (README.md here): reads scenarios.txt, runs each command
 * through libxsq's C ABI and compares its result with the expected one after "=>".
 *
 *   xsq_conformance check FILE            exit 0 when every result matches, 1 otherwise
 *   xsq_conformance generate FILE OUT     writes FILE with every expectation replaced by this
 *                                         driver's result (for review before committing it)
 */
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "xsq/xsq.h"

#define MAX_TOKENS 64
#define RESULT_BYTES 8192

static const char* const kStatusNames[] = {"OK",
                                           "NULL_ARGUMENT",
                                           "INVALID_ARGUMENT",
                                           "OUT_OF_RANGE",
                                           "UNKNOWN_KEY",
                                           "WRONG_TYPE",
                                           "PARSE",
                                           "IO",
                                           "BUFFER_TOO_SMALL",
                                           "CALLBACK",
                                           "NUMERIC",
                                           "UNKNOWN_NAME",
                                           "OUT_OF_MEMORY",
                                           "INTERNAL",
                                           "PLUGIN_NOT_LOADABLE",
                                           "PLUGIN_NO_ENTRY",
                                           "PLUGIN_ABI_MISMATCH",
                                           "PLUGIN_STRUCT_SIZE",
                                           "PLUGIN_MISSING_FUNCTION",
                                           "PLUGIN_INVALID_NAME",
                                           "PLUGIN_DUPLICATE",
                                           "PLUGIN_CREATE",
                                           "PLUGIN_CONTRACT",
                                           "STATE",
                                           "CANCELLED"};

/* What a scenario has made so far. */
typedef struct {
  xsq_env* env;
  xsq_agent* agent;
  int32_t state;      /* the state of the running episode (last reset or step) */
  int32_t corridor_n; /* the corridor's length, when env is the corridor */
  char result[RESULT_BYTES];
  char ckpt[256];
  char base[4096]; /* the description's folder, for relative paths */
} World;

static void clear(World* w) {
  xsq_agent_destroy(w->agent);
  xsq_env_destroy(w->env);
  w->agent = NULL;
  w->env = NULL;
  w->state = 0;
}

static void put(World* w, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(World* w, const char* fmt, ...) {
  size_t n = strlen(w->result);
  if (n > 0 && n + 1 < sizeof w->result) {
    w->result[n++] = ' ';
    w->result[n] = '\0';
  }
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(w->result + n, sizeof w->result - n, fmt, ap);
  va_end(ap);
}

static void put_double(World* w, double v) {
  put(w, "%.17g", v);
}

/* The corridor: states 0 .. n-1 in a row, action 1 right, 0 left (not below 0); a step whose
 * random draw is a multiple of 5 leaves the state as it is; entering n-1 gives +10 and ends the
 * episode, every other step -1. */
static int corridor_reset(void* user, uint64_t random, int32_t* out) {
  (void)user;
  (void)random;
  *out = 0;
  return 0;
}

static int corridor_step(void* user, int32_t s, int32_t a, uint64_t random, int32_t* next,
                         double* reward, int32_t* terminated) {
  const int32_t n = *(const int32_t*)user;
  int32_t t = s;
  if (random % 5 != 0) t = a == 1 ? s + 1 : (s > 0 ? s - 1 : 0);
  *next = t;
  *terminated = t == n - 1;
  *reward = t == n - 1 ? 10.0 : -1.0;
  return 0;
}

static int is_integer(const char* v) {
  if (*v == '-' || *v == '+') ++v;
  return *v != '\0' && strspn(v, "0123456789") == strlen(v);
}

/* "KEY=VALUE" tokens into a config: true/false a bool, an integer an int64, another number a
 * double, anything else a string. */
static xsq_status make_config(char** tok, int n, xsq_config** out) {
  xsq_status st = xsq_config_create(out);
  for (int i = 0; st == XSQ_OK && i < n; ++i) {
    char* eq = strchr(tok[i], '=');
    if (eq == NULL) return XSQ_ERR_INVALID_ARGUMENT;
    *eq = '\0';
    const char* key = tok[i];
    const char* v = eq + 1;
    char* end = NULL;
    if (strcmp(v, "true") == 0 || strcmp(v, "false") == 0) {
      st = xsq_config_set_bool(*out, key, strcmp(v, "true") == 0);
    } else if (is_integer(v)) {
      /* An integer above INT64_MAX (a 64-bit seed) is passed as its two's-complement bits. */
      st = xsq_config_set_i64(*out, key,
                              v[0] == '-' ? strtoll(v, NULL, 10) : (int64_t)strtoull(v, NULL, 10));
    } else if (strtod(v, &end), *v != '\0' && *end == '\0') {
      st = xsq_config_set_f64(*out, key, strtod(v, NULL));
    } else {
      st = xsq_config_set_str(*out, key, v);
    }
    *eq = '=';
  }
  return st;
}

static uint64_t fnv1a64_bytes(const unsigned char* p, size_t n) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  return h;
}

/* FNV-1a 64 over the little-endian bytes of the Q-table's doubles, row-major. */
static xsq_status q_checksum(const xsq_agent* agent, uint64_t* out) {
  size_t len = 0;
  xsq_status st = xsq_agent_get_q(agent, NULL, 0, &len);
  if (st != XSQ_OK && st != XSQ_ERR_BUFFER_TOO_SMALL) return st;
  double* q = malloc(len * sizeof *q);
  unsigned char* bytes = malloc(len * 8 + 1);
  st = xsq_agent_get_q(agent, q, len, NULL);
  for (size_t i = 0; st == XSQ_OK && i < len; ++i) {
    uint64_t bits;
    memcpy(&bits, &q[i], 8);
    for (int b = 0; b < 8; ++b) bytes[i * 8 + (size_t)b] = (unsigned char)(bits >> (8 * b));
  }
  *out = fnv1a64_bytes(bytes, len * 8);
  free(bytes);
  free(q);
  return st;
}

static int on_eval(void* user, int64_t step, double mean) {
  World* w = user;
  put(w, "%" PRId64 ":%.17g", step, mean);
  return 0;
}

static int step_env(World* w, int32_t action, double* reward, int32_t* term, int32_t* trunc) {
  return xsq_env_step(w->env, action, &w->state, reward, term, trunc);
}

/* Runs one command; the result (or "!STATUS") goes to w->result. Returns 0, or -1 for a command
 * the driver does not know. */
static int run(World* w, char** t, int n) {
  w->result[0] = '\0';
  const char* c = t[0];
  xsq_status st = XSQ_OK;
  if (strcmp(c, "env") == 0 && n >= 2) {
    clear(w);
    xsq_config* cfg = NULL;
    st = make_config(t + 2, n - 2, &cfg);
    if (st == XSQ_OK) st = xsq_env_create(t[1], cfg, &w->env);
    xsq_config_destroy(cfg);
  } else if (strcmp(c, "corridor") == 0 && n == 3) {
    clear(w);
    w->corridor_n = atoi(t[1]);
    double xs[64], ms[2] = {-1.0, 1.0};
    for (int i = 0; i < w->corridor_n && i < 64; ++i) xs[i] = i;
    st = xsq_env_create_callbacks(w->corridor_n, 2, xs, 1, ms, 1, atoi(t[2]), corridor_reset,
                                  corridor_step, &w->corridor_n, &w->env);
  } else if (strcmp(c, "reset") == 0 && n <= 2) {
    if (n == 2) st = xsq_env_seed(w->env, strtoull(t[1], NULL, 10));
    if (st == XSQ_OK) st = xsq_env_reset(w->env, &w->state);
    if (st == XSQ_OK) put(w, "%" PRId32, w->state);
  } else if (strcmp(c, "step") == 0 && n == 2) {
    double r = 0;
    int32_t term = 0, trunc = 0;
    st = step_env(w, atoi(t[1]), &r, &term, &trunc);
    if (st == XSQ_OK) {
      put(w, "%" PRId32, w->state);
      put_double(w, r);
      put(w, "%d %d", term != 0, trunc != 0);
    }
  } else if ((strcmp(c, "walk") == 0 && n == 2) || (strcmp(c, "episode") == 0 && n == 1)) {
    double r = 0, ret = 0;
    int32_t term = 0, trunc = 0, a = n == 2 ? atoi(t[1]) : 0;
    long steps = 0;
    while (st == XSQ_OK && !term && !trunc) {
      if (n == 1) st = xsq_agent_act(w->agent, w->state, &a);
      if (st == XSQ_OK) st = step_env(w, a, &r, &term, &trunc);
      ret += r;
      ++steps;
    }
    if (st == XSQ_OK) {
      put(w, "%ld %" PRId32, steps, w->state);
      put_double(w, ret);
      put(w, "%d %d", term != 0, trunc != 0);
    }
  } else if (strcmp(c, "agent") == 0 && n >= 2) {
    xsq_agent_destroy(w->agent);
    w->agent = NULL;
    xsq_config* cfg = NULL;
    st = make_config(t + 2, n - 2, &cfg);
    if (st == XSQ_OK) st = xsq_agent_create(t[1], w->env, cfg, &w->agent);
    xsq_config_destroy(cfg);
  } else if (strcmp(c, "agent_seed") == 0 && n == 2) {
    st = xsq_agent_seed(w->agent, strtoull(t[1], NULL, 10));
  } else if (strcmp(c, "act") == 0 && n == 3) {
    for (int i = 0; st == XSQ_OK && i < atoi(t[2]); ++i) {
      int32_t a = 0;
      st = xsq_agent_act(w->agent, atoi(t[1]), &a);
      if (st == XSQ_OK) put(w, "%" PRId32, a);
    }
  } else if (strcmp(c, "update") == 0 && n == 6) {
    st = xsq_agent_update(w->agent, atoi(t[1]), atoi(t[2]), strtod(t[3], NULL), atoi(t[4]),
                          atoi(t[5]));
  } else if (strcmp(c, "update_next") == 0 && n == 8) {
    st = xsq_agent_update_next(w->agent, atoi(t[1]), atoi(t[2]), strtod(t[3], NULL), atoi(t[4]),
                               atoi(t[5]), atoi(t[6]), atoi(t[7]));
  } else if (strcmp(c, "q") == 0 && n == 3) {
    double v = 0;
    st = xsq_agent_get_q_value(w->agent, atoi(t[1]), atoi(t[2]), &v);
    if (st == XSQ_OK) put_double(w, v);
  } else if (strcmp(c, "qsum") == 0 && n == 1) {
    uint64_t h = 0;
    st = q_checksum(w->agent, &h);
    if (st == XSQ_OK) put(w, "%016" PRIx64, h);
  } else if (strcmp(c, "train") == 0) {
    xsq_config* cfg = NULL;
    st = make_config(t + 1, n - 1, &cfg);
    if (st == XSQ_OK) st = xsq_agent_train(w->agent, w->env, cfg, on_eval, w);
    xsq_config_destroy(cfg);
  } else if (strcmp(c, "save_load") == 0 && n == 1) {
    st = xsq_agent_save(w->agent, w->ckpt);
    xsq_agent* back = NULL;
    if (st == XSQ_OK) st = xsq_agent_load(w->ckpt, w->env, &back);
    if (st == XSQ_OK) {
      xsq_agent_destroy(w->agent);
      w->agent = back;
    }
    remove(w->ckpt);
  } else if (strcmp(c, "load") == 0 && n == 2) {
    xsq_agent* back = NULL;
    char path[8192];
    snprintf(path, sizeof path, "%s%s", t[1][0] == '/' ? "" : w->base, t[1]);
    st = xsq_agent_load(path, w->env, &back);
    if (st == XSQ_OK) {
      xsq_agent_destroy(w->agent);
      w->agent = back;
    }
  } else {
    return -1;
  }
  if (st != XSQ_OK) {
    w->result[0] = '\0';
    put(w, "!%s",
        (unsigned)st < sizeof kStatusNames / sizeof *kStatusNames ? kStatusNames[st] : "UNKNOWN");
  } else if (w->result[0] == '\0') {
    put(w, "ok");
  }
  return 0;
}

static int split(char* s, char** tok) {
  int n = 0;
  for (char* p = strtok(s, " \t"); p != NULL && n < MAX_TOKENS; p = strtok(NULL, " \t"))
    tok[n++] = p;
  return n;
}

/* Two results agree when they have as many tokens and each pair is the same text or the same
 * number (parsed as a double). */
static int same(const char* expected, const char* actual) {
  char e[RESULT_BYTES], a[RESULT_BYTES];
  char *et[MAX_TOKENS * 8], *at[MAX_TOKENS * 8];
  snprintf(e, sizeof e, "%s", expected);
  snprintf(a, sizeof a, "%s", actual);
  int ne = 0, na = 0;
  for (char* p = strtok(e, " \t"); p != NULL && ne < MAX_TOKENS * 8; p = strtok(NULL, " \t"))
    et[ne++] = p;
  for (char* p = strtok(a, " \t"); p != NULL && na < MAX_TOKENS * 8; p = strtok(NULL, " \t"))
    at[na++] = p;
  if (ne != na) return 0;
  for (int i = 0; i < ne; ++i) {
    if (strcmp(et[i], at[i]) == 0) continue;
    /* step:mean pairs and plain numbers */
    char *x = et[i], *y = at[i], *xe = NULL, *ye = NULL;
    for (;;) {
      const double u = strtod(x, &xe), v = strtod(y, &ye);
      if (xe == x || ye == y || u != v) return 0;
      if (*xe == '\0' && *ye == '\0') break;
      if (*xe != ':' || *ye != ':') return 0;
      x = xe + 1;
      y = ye + 1;
    }
  }
  return 1;
}

int main(int argc, char** argv) {
  const int generate = argc == 4 && strcmp(argv[1], "generate") == 0;
  if (!generate && !(argc == 3 && strcmp(argv[1], "check") == 0)) {
    fprintf(stderr, "usage: %s check FILE | generate FILE OUT\n", argv[0]);
    return 2;
  }
  FILE* in = fopen(argv[2], "r");
  if (in == NULL) {
    perror(argv[2]);
    return 2;
  }
  FILE* out = generate ? fopen(argv[3], "w") : NULL;
  if (generate && out == NULL) {
    perror(argv[3]);
    return 2;
  }
  World w;
  memset(&w, 0, sizeof w);
  snprintf(w.ckpt, sizeof w.ckpt, "%s/xsq_conformance_c_%ld.ckpt",
           getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (long)getpid());
  const char* slash = strrchr(argv[2], '/');
  if (slash != NULL) snprintf(w.base, sizeof w.base, "%.*s/", (int)(slash - argv[2]), argv[2]);
  char line[RESULT_BYTES], scenario[256] = "(none)";
  int lineno = 0, failures = 0, commands = 0, scenarios = 0;
  while (fgets(line, sizeof line, in) != NULL) {
    ++lineno;
    line[strcspn(line, "\r\n")] = '\0';
    char* arrow = strstr(line, "=>");
    if (line[0] == '#' || line[strspn(line, " \t")] == '\0' || strncmp(line, "scenario ", 9) == 0) {
      if (strncmp(line, "scenario ", 9) == 0) {
        clear(&w);
        snprintf(scenario, sizeof scenario, "%.200s", line + 9);
        ++scenarios;
      }
      if (out) fprintf(out, "%s\n", line);
      continue;
    }
    if (arrow == NULL) {
      fprintf(stderr, "%s:%d: no '=>' in '%s'\n", argv[2], lineno, line);
      return 2;
    }
    *arrow = '\0';
    const char* expected = arrow + 2;
    while (*expected == ' ') ++expected;
    char command[RESULT_BYTES];
    snprintf(command, sizeof command, "%s", line);
    size_t len = strlen(command);
    while (len > 0 && command[len - 1] == ' ') command[--len] = '\0';
    char copy[RESULT_BYTES];
    snprintf(copy, sizeof copy, "%s", command);
    char* tok[MAX_TOKENS];
    const int n = split(copy, tok);
    if (n == 0 || run(&w, tok, n) != 0) {
      fprintf(stderr, "%s:%d: unknown command '%s'\n", argv[2], lineno, command);
      return 2;
    }
    ++commands;
    if (out) {
      fprintf(out, "%s => %s\n", command, w.result);
    } else if (!same(expected, w.result)) {
      ++failures;
      fprintf(stderr, "%s:%d: scenario %s: %s\n  expected: %s\n  got:      %s\n", argv[2], lineno,
              scenario, command, expected, w.result);
    }
  }
  clear(&w);
  fclose(in);
  if (out) fclose(out);
  printf("C driver: %d scenarios, %d commands, %d mismatches\n", scenarios, commands, failures);
  return failures == 0 ? 0 : 1;
}
