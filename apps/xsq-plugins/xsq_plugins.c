/* xsq-plugins: what a plugin scan finds and refuses, and the contract check of one similarity.
 *
 *   xsq-plugins [list]                         scan, then list the search path, the similarity
 *                                              functions loaded and the files refused
 *   xsq-plugins check NAME [PARAMS] [options]  scan, create NAME with PARAMS ("key=value;..."),
 *                                              and check f(p,p) = 1, symmetry, range and
 *                                              determinism on sampled pairs of a scenario
 *     --scenario K   built-in scenario 1, 2 or 3 (default 1)
 *     --samples N    pairs sampled (default 5000)
 *     --seed S       sampling seed (default 0)
 *   xsq-plugins load FILE...                   load the files explicitly (no scan) and list
 *   xsq-plugins --version                      the version built against and the one loaded
 *
 * The scan reads XSQ_PLUGIN_PATH (':'-separated) when it is set, else the folder of libxsq.so and
 * the install folder. Exit status: 0 on success, 1 when the check finds a violation or a step
 * fails, 2 on bad usage. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xsq/xsq.h"

static void usage(FILE* out) {
  fprintf(out,
          "usage: xsq-plugins [list]\n"
          "       xsq-plugins check NAME [PARAMS] [--scenario K] [--samples N] [--seed S]\n"
          "       xsq-plugins load FILE...\n"
          "       xsq-plugins --version\n");
}

static int fail(const char* what, xsq_status status) {
  fprintf(stderr, "xsq-plugins: %s: %s [%s]\n", what, xsq_last_error(), xsq_status_string(status));
  return 1;
}

/* A bound of the similarity, read by `bound` (xsq_similarity_radius or
 * xsq_similarity_jaccard_bound, which share a signature): *out_has tells whether there is one;
 * when there is, prints "<name>: <what> <sym>(0.50) = ..., <sym>(0.80) = ..., <sym>(0.95) = ..."
 * without the newline. Returns the first failing call's status. */
typedef xsq_status (*bound_fn)(const xsq_similarity*, double, int32_t*, double*);
static xsq_status print_bound(const xsq_similarity* sim, const char* name, const char* what,
                              const char* sym, bound_fn bound, int32_t* out_has) {
  const double deltas[3] = {0.5, 0.8, 0.95};
  xsq_status st = bound(sim, 0.8, out_has, NULL);
  int k;
  if (st != XSQ_OK || !*out_has) return st;
  printf("%s: %s", name, what);
  for (k = 0; k < 3; ++k) {
    double v = 0.0;
    if ((st = bound(sim, deltas[k], out_has, &v)) != XSQ_OK) return st;
    printf("%s %s(%.2f) = %.6g", k == 0 ? "" : ",", sym, deltas[k], v);
  }
  return XSQ_OK;
}

static void list(const xsq_registry* registry) {
  char path[8192];
  size_t len = 0;
  int32_t n = 0, i;
  if (xsq_registry_search_path(path, sizeof path, &len) == XSQ_OK) {
    const char* env = getenv("XSQ_PLUGIN_PATH");
    printf("search path%s: %s\n", env != NULL ? " (XSQ_PLUGIN_PATH)" : "", path);
  }
  xsq_registry_num_loaded(registry, &n);
  printf("loaded: %d\n", (int)n);
  for (i = 0; i < n; ++i) {
    const char *name = "", *description = "", *version = "", *file = "";
    xsq_registry_loaded(registry, i, &name, &description, &version, &file);
    printf("  %-18s %-8s %s\n  %-18s %s\n", name, version, file, "", description);
  }
  xsq_registry_num_refused(registry, &n);
  printf("refused: %d\n", (int)n);
  for (i = 0; i < n; ++i) {
    const char *file = "", *message = "";
    xsq_status status = XSQ_OK;
    xsq_registry_refused(registry, i, &file, &status, &message);
    printf("  %s\n    [%s] %s\n", file, xsq_status_string(status), message);
  }
}

static int parse_int(const char* flag, const char* text, long min, long max, long* out) {
  char* end = NULL;
  long v = strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < min || v > max) {
    fprintf(stderr, "xsq-plugins: %s expects an integer in [%ld, %ld], got '%s'\n", flag, min, max,
            text);
    return -1;
  }
  *out = v;
  return 0;
}

static int check(xsq_registry* registry, int argc, char** argv) {
  const char* name = NULL;
  const char* params = "";
  long scenario = 1, samples = 5000, seed = 0;
  int i, positional = 0, rc = 1;
  xsq_similarity* sim = NULL;
  xsq_env* env = NULL;
  xsq_config* world = NULL;
  xsq_status st;
  int32_t has_radius = 0, has_jaccard = 0;
  for (i = 0; i < argc; ++i) {
    const char* a = argv[i];
    if (strcmp(a, "--scenario") == 0 || strcmp(a, "--samples") == 0 || strcmp(a, "--seed") == 0) {
      long* target = &seed;
      long lo = 0, hi = 2147483647L;
      if (strcmp(a, "--scenario") == 0) {
        target = &scenario;
        lo = 1;
        hi = 3;
      } else if (strcmp(a, "--samples") == 0) {
        target = &samples;
        lo = 1;
      }
      if (i + 1 >= argc) {
        fprintf(stderr, "xsq-plugins: %s needs a value\n", a);
        return 2;
      }
      if (parse_int(a, argv[++i], lo, hi, target) != 0) return 2;
    } else if (a[0] == '-' && a[1] == '-') {
      fprintf(stderr, "xsq-plugins: unknown option '%s'\n", a);
      usage(stderr);
      return 2;
    } else if (positional == 0) {
      name = a;
      ++positional;
    } else if (positional == 1) {
      params = a;
      ++positional;
    } else {
      fprintf(stderr, "xsq-plugins: unexpected argument '%s'\n", a);
      usage(stderr);
      return 2;
    }
  }
  if (name == NULL) {
    fprintf(stderr, "xsq-plugins: check needs a similarity NAME\n");
    usage(stderr);
    return 2;
  }
  if ((st = xsq_similarity_create(registry, name, params, &sim)) != XSQ_OK)
    return fail("create", st);
  /* The scenario: the grid world with env.grid.scenario. */
  if ((st = xsq_config_create(&world)) != XSQ_OK ||
      (st = xsq_config_set_i64(world, "env.grid.scenario", scenario)) != XSQ_OK ||
      (st = xsq_env_create("grid", world, &env)) != XSQ_OK) {
    rc = fail("scenario", st);
    goto done;
  }
  if ((st = print_bound(sim, name, "radius bound", "R", xsq_similarity_radius, &has_radius)) !=
      XSQ_OK) {
    rc = fail("radius", st);
    goto done;
  }
  if (has_radius) printf("\n");
  if ((st = print_bound(sim, name, "Jaccard bound", "J", xsq_similarity_jaccard_bound,
                        &has_jaccard)) != XSQ_OK) {
    rc = fail("jaccard_bound", st);
    goto done;
  }
  if (has_jaccard)
    printf("%s\n", has_radius ? ""
                              : " (neighbourhoods: the states whose non-zero sets pass it; "
                                "neighbours.index = lsh hashes them with MinHash)");
  if (!has_radius && !has_jaccard)
    printf("%s: no radius bound (neighbourhoods are found by a scan of all pairs)\n", name);
  st = xsq_similarity_check_env(sim, env, (int32_t)samples, (uint64_t)seed);
  if (st != XSQ_OK) {
    rc = fail("check", st);
    goto done;
  }
  printf("%s: ok (%ld sampled pairs of scenario %ld: range, f(p,p) = 1, symmetry, determinism%s)\n",
         name, samples, scenario, has_jaccard ? ", Jaccard bound" : "");
  rc = 0;
done:
  xsq_env_destroy(env);
  xsq_config_destroy(world);
  xsq_similarity_destroy(sim);
  return rc;
}

int main(int argc, char** argv) {
  xsq_registry* registry = NULL;
  xsq_status st;
  int rc = 0;
  const char* command = argc > 1 ? argv[1] : "list";
  if (strcmp(command, "-h") == 0 || strcmp(command, "--help") == 0 ||
      strcmp(command, "help") == 0) {
    usage(stdout);
    return 0;
  }
  if (strcmp(command, "--version") == 0) {
    /* The version built against and the one loaded (they differ after a library upgrade). */
    printf("xsq-plugins %s (libxsq %s loaded, ABI %d)\n", XSQ_VERSION_STRING, xsq_version_string(),
           (int)xsq_abi_version());
    return 0;
  }
  if (strcmp(command, "list") != 0 && strcmp(command, "check") != 0 &&
      strcmp(command, "load") != 0) {
    fprintf(stderr, "xsq-plugins: unknown command '%s'\n", command);
    usage(stderr);
    return 2;
  }
  if ((st = xsq_registry_create(&registry)) != XSQ_OK) return fail("registry", st);
  if (strcmp(command, "load") == 0) {
    int i;
    if (argc < 3) {
      usage(stderr);
      xsq_registry_destroy(registry);
      return 2;
    }
    for (i = 2; i < argc; ++i) {
      st = xsq_registry_load(registry, argv[i]);
      if (st != XSQ_OK) rc = 1; /* listed as refused below */
    }
    list(registry);
  } else if ((st = xsq_registry_scan(registry, NULL)) != XSQ_OK) {
    rc = fail("scan", st);
  } else if (strcmp(command, "list") == 0) {
    if (argc > 2) {
      usage(stderr);
      rc = 2;
    } else {
      list(registry);
    }
  } else {
    rc = check(registry, argc - 2, argv + 2);
  }
  xsq_registry_destroy(registry);
  return rc;
}
