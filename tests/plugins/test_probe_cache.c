/* The probe verdicts kept across processes (XSQ_PLUGIN_CACHE, $XDG_CACHE_HOME/xsq/probe-cache-v1),
 * through the C ABI. Every load happens in a child process (fork), so the parent's own per-process
 * verdicts never answer; the probe is a script that records each run and then runs the real probe.
 * Asserted: a second process reuses both kinds of verdict without running the probe; a file whose
 * content changed under the same size and mtime is probed again; a corrupt, truncated, altered or
 * unreadable cache is ignored and rewritten; concurrent writers leave every entry; a cache folder
 * that cannot be created, or XSQ_PLUGIN_CACHE=off, means no cache and loads still work. Every test
 * uses a scratch folder: none touches the user's cache. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>
#include <dirent.h>

#include "xsq/xsq.h"

#define FIXTURES XSQ_TEST_FIXTURE_DIR
#define PLUGINS XSQ_TEST_PLUGIN_DIR
#define PROBE XSQ_TEST_LIB_DIR "/xsq/xsq-plugin-probe"
#define GAUSSIAN PLUGINS "/libxsq_gaussian.so"
#define ABORTS FIXTURES "/crash/libxsq_abort.so"

enum { kPath = PATH_MAX + 128 };

/* A scratch folder with the counting probe (probe.sh, which appends its argument to runs). */
typedef struct scratch {
  char dir[PATH_MAX];
  char runs[kPath];
  char probe[kPath];
} scratch;

static void scratch_path(const scratch* s, const char* name, char* out) {
  snprintf(out, kPath, "%s/%s", s->dir, name);
}

static void scratch_open(scratch* s) {
  FILE* f;
  snprintf(s->dir, sizeof s->dir, "%s/xsq-probe-cache-XXXXXX", P_tmpdir);
  assert_non_null(mkdtemp(s->dir));
  scratch_path(s, "runs", s->runs);
  scratch_path(s, "probe.sh", s->probe);
  f = fopen(s->probe, "w");
  assert_non_null(f);
  fprintf(f, "#!/bin/sh\necho \"$1\" >> '%s'\nexec '%s' \"$@\"\n", s->runs, PROBE);
  assert_int_equal(fclose(f), 0);
  assert_int_equal(chmod(s->probe, 0755), 0);
  setenv("XSQ_PLUGIN_PROBE", s->probe, 1);
  unsetenv("XSQ_PLUGIN_CACHE");
  unsetenv("XDG_CACHE_HOME");
}

static void scratch_close(scratch* s) {
  char cmd[kPath + 16];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", s->dir);
  assert_int_equal(system(cmd), 0);
  unsetenv("XSQ_PLUGIN_PROBE");
  unsetenv("XSQ_PLUGIN_CACHE");
  unsetenv("XDG_CACHE_HOME");
}

/* How many times the probe has run. */
static int probe_runs(const scratch* s) {
  FILE* f = fopen(s->runs, "r");
  int runs = 0, c;
  if (f == NULL) return 0;
  while ((c = fgetc(f)) != EOF) runs += c == '\n';
  fclose(f);
  return runs;
}

/* Writes `from`'s bytes to `to`, then zeros up to `size` bytes in all (an ELF file loads the same
 * with bytes after its end). size 0: the file as it is. */
static void write_plugin(const char* from, const char* to, long size) {
  FILE* in = fopen(from, "rb");
  FILE* out = fopen(to, "wb");
  char buf[4096];
  long total = 0;
  size_t n;
  assert_non_null(in);
  assert_non_null(out);
  while ((n = fread(buf, 1, sizeof buf, in)) > 0) {
    assert_int_equal(fwrite(buf, 1, n, out), n);
    total += (long)n;
  }
  for (; total < size; ++total) assert_int_equal(fputc(0, out), 0);
  fclose(in);
  assert_int_equal(fclose(out), 0);
  assert_int_equal(chmod(to, 0644), 0);
}

static void write_text(const char* path, const char* text, size_t n) {
  FILE* f = fopen(path, "wb");
  assert_non_null(f);
  assert_int_equal(fwrite(text, 1, n, f), n);
  assert_int_equal(fclose(f), 0);
}

/* The whole file in a malloc'd string (caller frees), or NULL; its length in *n. */
static char* read_text(const char* path, size_t* n) {
  FILE* f = fopen(path, "rb");
  char* text;
  long size;
  if (f == NULL) return NULL;
  fseek(f, 0, SEEK_END);
  size = ftell(f);
  fseek(f, 0, SEEK_SET);
  text = malloc((size_t)size + 1);
  assert_non_null(text);
  *n = fread(text, 1, (size_t)size, f);
  text[*n] = '\0';
  fclose(f);
  return text;
}

static int starts_with_header(const char* path) {
  size_t n = 0;
  char* text = read_text(path, &n);
  const int ok = text != NULL && strncmp(text, "xsq-probe-cache 1\n", 18) == 0;
  free(text);
  return ok;
}

/* In a child process: loads each of `paths`, each into a registry of its own (copies of one plugin
 * declare the same name); NULL `needles[i]` means the load
 * must succeed, otherwise it must be refused with a message holding needles[i] (and, for the
 * needles after a '|', not holding what follows it). Returns the child's exit status: 0 when every
 * load went as expected. */
static int load_in_child(const char* const* paths, const char* const* needles, size_t n) {
  const pid_t pid = fork();
  int status = 0;
  assert_true(pid >= 0);
  if (pid == 0) {
    size_t i;
    for (i = 0; i < n; ++i) {
      xsq_registry* r = NULL;
      xsq_status st;
      char message[4 * PATH_MAX], want[2 * PATH_MAX], *bar;
      if (xsq_registry_create(&r) != XSQ_OK) _exit(10);
      st = xsq_registry_load(r, paths[i]);
      snprintf(message, sizeof message, "%s", st == XSQ_OK ? "" : xsq_last_error());
      xsq_registry_destroy(r);
      if (needles[i] == NULL) {
        if (st != XSQ_OK) {
          fprintf(stderr, "child: %s: %s\n", paths[i], message);
          _exit(11);
        }
        continue;
      }
      snprintf(want, sizeof want, "%s", needles[i]);
      bar = strchr(want, '|');
      if (bar != NULL) *bar++ = '\0';
      if (st != XSQ_ERR_PLUGIN_NOT_LOADABLE || strstr(message, want) == NULL ||
          (bar != NULL && strstr(message, bar) != NULL)) {
        fprintf(stderr, "child: %s: status %d, '%s', expected '%s'\n", paths[i], (int)st, message,
                needles[i]);
        _exit(12);
      }
    }
    _exit(0);
  }
  while (waitpid(pid, &status, 0) < 0) assert_int_equal(errno, EINTR);
  assert_true(WIFEXITED(status));
  return WEXITSTATUS(status);
}

static void load_one(const char* path, const char* needle) {
  assert_int_equal(load_in_child(&path, &needle, 1), 0);
}

static const char* const kCached = "the verdict of an earlier probe";

/* (1) A second process reuses the verdicts of the first, an accepted and a refused file, from
 * $XDG_CACHE_HOME/xsq/probe-cache-v1 without running the probe; with XSQ_PLUGIN_CACHE=off it
 * probes again. */
static void test_second_process_reuses_verdicts(void** state) {
  scratch s;
  char cache_home[kPath], cache_file[kPath + 32], good[kPath], bad[kPath];
  const char* paths[2];
  const char* first[2] = {NULL, "SIGABRT|earlier probe"};
  const char* second[2];
  char cached_needle[kPath + 128];
  (void)state;
  scratch_open(&s);
  scratch_path(&s, "cache", cache_home);
  snprintf(cache_file, sizeof cache_file, "%s/xsq/probe-cache-v1", cache_home);
  scratch_path(&s, "libxsq_good.so", good);
  scratch_path(&s, "libxsq_bad.so", bad);
  write_plugin(GAUSSIAN, good, 0);
  write_plugin(ABORTS, bad, 0);
  paths[0] = good;
  paths[1] = bad;
  setenv("XDG_CACHE_HOME", cache_home, 1);

  assert_int_equal(load_in_child(paths, first, 2), 0);
  assert_int_equal(probe_runs(&s), 2);
  assert_true(starts_with_header(cache_file));

  /* The refusal read from the cache is the probe's, and names the cache and how to probe again. */
  second[0] = NULL;
  second[1] = cached_needle;
  snprintf(cached_needle, sizeof cached_needle, "SIGABRT");
  assert_int_equal(load_in_child(paths, second, 2), 0);
  assert_int_equal(probe_runs(&s), 2);
  snprintf(cached_needle, sizeof cached_needle, "%s, kept in %s; XSQ_PLUGIN_CACHE=off", kCached,
           cache_file);
  assert_int_equal(load_in_child(paths, second, 2), 0);
  assert_int_equal(probe_runs(&s), 2);

  setenv("XSQ_PLUGIN_CACHE", "off", 1);
  assert_int_equal(load_in_child(paths, first, 2), 0);
  assert_int_equal(probe_runs(&s), 4);
  setenv("XSQ_PLUGIN_CACHE", "0", 1);
  assert_int_equal(load_in_child(paths, first, 2), 0);
  assert_int_equal(probe_runs(&s), 6);
  scratch_close(&s);
}

/* Where the file is: XSQ_PLUGIN_CACHE names it; without it, a relative XDG_CACHE_HOME is ignored
 * (the XDG base directory specification) and $HOME/.cache is used. */
static void test_cache_location(void** state) {
  scratch s;
  char home[kPath], explicit_file[kPath], home_file[kPath + 32], good[kPath];
  struct stat st;
  char* old_home = getenv("HOME") != NULL ? strdup(getenv("HOME")) : NULL;
  (void)state;
  scratch_open(&s);
  scratch_path(&s, "libxsq_good.so", good);
  write_plugin(GAUSSIAN, good, 0);
  scratch_path(&s, "a/b/chosen-cache", explicit_file);
  setenv("XSQ_PLUGIN_CACHE", explicit_file, 1);
  load_one(good, NULL);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 1);
  assert_true(starts_with_header(explicit_file));
  unsetenv("XSQ_PLUGIN_CACHE");

  scratch_path(&s, "home", home);
  assert_int_equal(mkdir(home, 0700), 0);
  snprintf(home_file, sizeof home_file, "%s/.cache/xsq/probe-cache-v1", home);
  setenv("HOME", home, 1);
  setenv("XDG_CACHE_HOME", "relative/cache", 1);
  load_one(good, NULL); /* a new cache: probed */
  assert_int_equal(probe_runs(&s), 2);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 2);
  assert_true(starts_with_header(home_file));
  assert_int_equal(stat("relative", &st), -1);
  /* The folders it creates are private (mode 0700). */
  snprintf(home_file, sizeof home_file, "%s/.cache/xsq", home);
  assert_int_equal(stat(home_file, &st), 0);
  assert_int_equal(st.st_mode & 0777, 0700);
  if (old_home != NULL) setenv("HOME", old_home, 1);
  free(old_home);
  scratch_close(&s);
}

/* (2) The content changes but size and mtime are restored (utimensat): the hash tells, and the
 * file is probed again; here the new content aborts, so a cache that trusted size and mtime alone
 * would let the host load it. */
static void test_changed_content_same_size_and_mtime(void** state) {
  scratch s;
  char cache_file[kPath], plugin[kPath];
  struct stat a, b, st;
  struct timespec times[2];
  long size;
  (void)state;
  scratch_open(&s);
  assert_int_equal(stat(GAUSSIAN, &a), 0);
  assert_int_equal(stat(ABORTS, &b), 0);
  size = (long)(a.st_size > b.st_size ? a.st_size : b.st_size) + 64;
  scratch_path(&s, "probe-cache", cache_file);
  scratch_path(&s, "libxsq_changing.so", plugin);
  setenv("XSQ_PLUGIN_CACHE", cache_file, 1);
  write_plugin(GAUSSIAN, plugin, size);
  assert_int_equal(stat(plugin, &a), 0);
  load_one(plugin, NULL);
  load_one(plugin, NULL);
  assert_int_equal(probe_runs(&s), 1);

  write_plugin(ABORTS, plugin, size);
  times[0] = a.st_atim;
  times[1] = a.st_mtim;
  assert_int_equal(utimensat(AT_FDCWD, plugin, times, 0), 0);
  assert_int_equal(stat(plugin, &st), 0);
  assert_int_equal(st.st_size, a.st_size);
  assert_int_equal(st.st_mtim.tv_sec, a.st_mtim.tv_sec);
  assert_int_equal(st.st_mtim.tv_nsec, a.st_mtim.tv_nsec);
  load_one(plugin, "SIGABRT|earlier probe");
  assert_int_equal(probe_runs(&s), 2);
  /* The new verdict replaced the old one. */
  load_one(plugin, "SIGABRT");
  assert_int_equal(probe_runs(&s), 2);
  scratch_close(&s);
}

/* Replaces the first occurrence of `from` in the file by `to` (the rest of the file unchanged). */
static void edit_file(const char* path, const char* from, const char* to) {
  size_t n = 0;
  char* text = read_text(path, &n);
  char* at;
  FILE* f;
  assert_non_null(text);
  at = strstr(text, from);
  assert_non_null(at);
  f = fopen(path, "wb");
  assert_non_null(f);
  fwrite(text, 1, (size_t)(at - text), f);
  fputs(to, f);
  fputs(at + strlen(from), f);
  assert_int_equal(fclose(f), 0);
  free(text);
}

/* (3) A cache file that is junk, empty, truncated, of another version, or altered so that its
 * check fails is ignored (the file is probed: no crash, no error) and replaced by a whole one that
 * the next process uses. */
static void test_corrupt_cache_ignored_and_rewritten(void** state) {
  scratch s;
  char cache_file[kPath], good[kPath], bad[kPath];
  char* whole;
  size_t n = 0;
  int runs;
  static const char junk[] = "not a cache\n\0\xff\xfe binary \n end\t1\t0\n";
  (void)state;
  scratch_open(&s);
  scratch_path(&s, "probe-cache", cache_file);
  scratch_path(&s, "libxsq_good.so", good);
  scratch_path(&s, "libxsq_bad.so", bad);
  write_plugin(GAUSSIAN, good, 0);
  write_plugin(ABORTS, bad, 0);
  setenv("XSQ_PLUGIN_CACHE", cache_file, 1);

  write_text(cache_file, junk, sizeof junk - 1);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 1);
  assert_true(starts_with_header(cache_file));
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 1);

  write_text(cache_file, "", 0);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 2);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 2);

  /* Truncated at every length but the whole: ignored each time. */
  whole = read_text(cache_file, &n);
  assert_non_null(whole);
  runs = probe_runs(&s);
  for (size_t cut = 1; cut < n; cut += 7) {
    write_text(cache_file, whole, cut);
    load_one(good, NULL);
    assert_int_equal(probe_runs(&s), ++runs);
  }
  free(whole);

  /* Another format version: ignored. */
  edit_file(cache_file, "xsq-probe-cache 1", "xsq-probe-cache 2");
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), ++runs);

  /* An entry altered to accept the aborting plugin: the check at the end no longer matches, so
   * the cache is not trusted and the file is probed (and refused) again. */
  load_one(bad, "SIGABRT");
  assert_int_equal(probe_runs(&s), ++runs);
  load_one(bad, kCached);
  assert_int_equal(probe_runs(&s), runs);
  {
    char* text = read_text(cache_file, &n);
    char* line = strstr(text, "\trefused\t");
    char* eol;
    assert_non_null(line);
    eol = strchr(line, '\n');
    *eol = '\0';
    edit_file(cache_file, line, "\tok\t");
    free(text);
  }
  load_one(bad, "SIGABRT|earlier probe");
  assert_int_equal(probe_runs(&s), ++runs);
  load_one(bad, kCached);
  assert_int_equal(probe_runs(&s), runs);

  /* Unreadable: a folder where the file should be. No cache, every load probed, still loaded. */
  assert_int_equal(unlink(cache_file), 0);
  assert_int_equal(mkdir(cache_file, 0700), 0);
  load_one(good, NULL);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), runs + 2);
  scratch_close(&s);
}

/* (4) Several processes probe and write at once, each its own files: the cache ends whole, with
 * every entry (a writer merges what the others wrote), and no temporary file is left. */
static void test_concurrent_writers(void** state) {
  enum { kChildren = 6, kFiles = 4 };
  scratch s;
  char cache_file[kPath + 32], cache_dir[kPath];
  char plugins[kChildren * kFiles][kPath];
  const char* paths[kChildren * kFiles];
  const char* needles[kChildren * kFiles];
  pid_t pids[kChildren];
  int gate[2];
  DIR* d;
  struct dirent* e;
  int i, others = 0;
  (void)state;
  scratch_open(&s);
  scratch_path(&s, "cache", cache_dir);
  snprintf(cache_file, sizeof cache_file, "%s/probe-cache", cache_dir);
  setenv("XSQ_PLUGIN_CACHE", cache_file, 1);
  for (i = 0; i < kChildren * kFiles; ++i) {
    char name[64];
    snprintf(name, sizeof name, "libxsq_copy%02d.so", i);
    scratch_path(&s, name, plugins[i]);
    write_plugin(GAUSSIAN, plugins[i], 0);
    paths[i] = plugins[i];
    needles[i] = NULL;
  }
  assert_int_equal(pipe(gate), 0);
  for (i = 0; i < kChildren; ++i) {
    pids[i] = fork();
    assert_true(pids[i] >= 0);
    if (pids[i] == 0) {
      char c;
      close(gate[1]);
      if (read(gate[0], &c, 1) != 0) _exit(20); /* all start when the gate closes */
      _exit(load_in_child(paths + i * kFiles, needles + i * kFiles, kFiles));
    }
  }
  close(gate[0]);
  close(gate[1]);
  for (i = 0; i < kChildren; ++i) {
    int status = 0;
    assert_int_equal(waitpid(pids[i], &status, 0), pids[i]);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 0);
  }
  assert_int_equal(probe_runs(&s), kChildren * kFiles);
  assert_true(starts_with_header(cache_file));
  /* One process loads all of them: every verdict is in the cache. */
  assert_int_equal(load_in_child(paths, needles, kChildren * kFiles), 0);
  assert_int_equal(probe_runs(&s), kChildren * kFiles);
  d = opendir(cache_dir);
  assert_non_null(d);
  while ((e = readdir(d)) != NULL)
    if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0 &&
        strcmp(e->d_name, "probe-cache") != 0 && strcmp(e->d_name, "probe-cache.lock") != 0) {
      fprintf(stderr, "left in the cache folder: %s\n", e->d_name);
      ++others;
    }
  closedir(d);
  assert_int_equal(others, 0);
  scratch_close(&s);
}

/* (5) A cache folder that cannot be created (its parent is a regular file: refused even to root)
 * or written: the plugin loads, and every process probes. */
static void test_unwritable_cache_folder(void** state) {
  scratch s;
  char blocker[kPath], below[kPath + 32], good[kPath], ro[kPath], ro_file[kPath + 32];
  (void)state;
  scratch_open(&s);
  scratch_path(&s, "libxsq_good.so", good);
  write_plugin(GAUSSIAN, good, 0);
  scratch_path(&s, "a-file", blocker);
  write_text(blocker, "x", 1);
  setenv("XDG_CACHE_HOME", blocker, 1);
  load_one(good, NULL);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 2);
  snprintf(below, sizeof below, "%s/sub/probe-cache", blocker);
  setenv("XSQ_PLUGIN_CACHE", below, 1);
  load_one(good, NULL);
  load_one(good, NULL);
  assert_int_equal(probe_runs(&s), 4);
  if (geteuid() != 0) { /* root writes through a read-only mode */
    scratch_path(&s, "read-only", ro);
    assert_int_equal(mkdir(ro, 0500), 0);
    snprintf(ro_file, sizeof ro_file, "%s/probe-cache", ro);
    setenv("XSQ_PLUGIN_CACHE", ro_file, 1);
    load_one(good, NULL);
    load_one(good, NULL);
    assert_int_equal(probe_runs(&s), 6);
    assert_int_equal(chmod(ro, 0700), 0);
  }
  scratch_close(&s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_second_process_reuses_verdicts),
      cmocka_unit_test(test_cache_location),
      cmocka_unit_test(test_changed_content_same_size_and_mtime),
      cmocka_unit_test(test_corrupt_cache_ignored_and_rewritten),
      cmocka_unit_test(test_concurrent_writers),
      cmocka_unit_test(test_unwritable_cache_folder),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
