/* The out-of-process plugin probe, through the C ABI: files that would crash, abort, end or hang a
 * host that loaded them are refused with what happened, and the host goes on; a truncated copy of a
 * shipped plugin (a partly copied install) is refused at every length; a descriptor pointer into
 * unmapped memory is refused also without the probe; probe results are cached in the process by
 * file identity (with XSQ_PLUGIN_CACHE=off: the cross-process cache is test_probe_cache.c); files
 * and folders writable by every user are refused, and so are files under a parent folder every
 * user can write (but a sticky one of root's or this user's, like /tmp); a plugin whose evaluate
 * forks is refused promptly and its processes are ended; a file over the size limit is refused
 * before it is read, and one that is not ELF is not probed; an invalid XSQ_PLUGIN_PROBE_TIMEOUT is
 * refused, naming it. */
#include <dirent.h>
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
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "xsq/xsq.h"

#define FIXTURES XSQ_TEST_FIXTURE_DIR
#define PLUGINS XSQ_TEST_PLUGIN_DIR
#define PROBE XSQ_TEST_LIB_DIR "/xsq/xsq-plugin-probe"

static void assert_contains(const char* text, const char* needle) {
  if (strstr(text, needle) == NULL) fail_msg("'%s' does not contain '%s'", text, needle);
}

static char* fixture(const char* relative) {
  static char out[PATH_MAX];
  char joined[PATH_MAX];
  snprintf(joined, sizeof joined, "%s/%s", FIXTURES, relative);
  if (realpath(joined, out) == NULL) snprintf(out, PATH_MAX, "%s", joined);
  return out;
}

/* A fresh folder of its own under the build's temporary space. */
static void temp_folder(char* out, size_t n) {
  snprintf(out, n, "%s/xsq-probe-XXXXXX", P_tmpdir);
  assert_non_null(mkdtemp(out));
}

/* Copies the first `limit` bytes of `from` (all of it for SIZE_MAX) to `to` with `mode`. */
static long copy_file(const char* from, const char* to, size_t limit, mode_t mode) {
  FILE* in = fopen(from, "rb");
  FILE* out = fopen(to, "wb");
  char buf[4096];
  size_t total = 0, n;
  assert_non_null(in);
  assert_non_null(out);
  while (total < limit && (n = fread(buf, 1, sizeof buf, in)) > 0) {
    if (n > limit - total) n = limit - total;
    assert_int_equal(fwrite(buf, 1, n, out), n);
    total += n;
  }
  fclose(in);
  fclose(out);
  assert_int_equal(chmod(to, mode), 0);
  return (long)total;
}

/* Loads `path` into `r`, printing the library's message when that fails. */
static void expect_loads(xsq_registry* r, const char* path) {
  const xsq_status status = xsq_registry_load(r, path);
  if (status != XSQ_OK) print_message("%s: %s\n", path, xsq_last_error());
  assert_int_equal(status, XSQ_OK);
}

/* Loads `path` into a fresh registry; it must be refused with `expected` and a message holding
 * `needle`. Returns nothing; the host must still be running afterwards (it is: we are here). */
static void expect_refused_path(const char* path, xsq_status expected, const char* needle) {
  xsq_registry* r = NULL;
  int32_t n = -1;
  const char *rpath = NULL, *rmessage = NULL;
  xsq_status rstatus = XSQ_OK;
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  assert_int_equal(xsq_registry_load(r, path), expected);
  assert_contains(xsq_last_error(), path);
  assert_contains(xsq_last_error(), needle);
  assert_int_equal(xsq_registry_num_refused(r, &n), XSQ_OK);
  assert_int_equal(n, 1);
  assert_int_equal(xsq_registry_refused(r, 0, &rpath, &rstatus, &rmessage), XSQ_OK);
  assert_int_equal(rstatus, expected);
  assert_contains(rmessage, needle);
  xsq_registry_destroy(r);
}

static void test_bad_descriptor_pointer(void** state) {
  (void)state;
  expect_refused_path(fixture("crash/libxsq_badptr.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "crashed the plugin probe with signal 11 (SIGSEGV");
}

static void test_bad_descriptor_pointer_without_probe(void** state) {
  (void)state;
  setenv("XSQ_PLUGIN_PROBE", "off", 1);
  expect_refused_path(fixture("crash/libxsq_badptr.so"), XSQ_ERR_PLUGIN_CONTRACT,
                      "descriptor pointer (index 0) that points into no mapped memory");
  unsetenv("XSQ_PLUGIN_PROBE");
}

static void test_abort_in_evaluate(void** state) {
  (void)state;
  expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "with signal 6 (SIGABRT");
}

static void test_exit_in_create(void** state) {
  (void)state;
  expect_refused_path(fixture("crash/libxsq_exit.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "ended the probe process with exit status 3");
}

static void test_hang_in_entry(void** state) {
  (void)state;
  setenv("XSQ_PLUGIN_PROBE_TIMEOUT", "1", 1);
  expect_refused_path(fixture("crash/libxsq_hang.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "did not finish within 1 s in the plugin probe (killed");
  unsetenv("XSQ_PLUGIN_PROBE_TIMEOUT");
}

/* A scan of the crash folder refuses all four and goes on. */
static void test_scan_of_crashing_plugins(void** state) {
  xsq_registry* r = NULL;
  int32_t loaded = -1, refused = -1;
  (void)state;
  setenv("XSQ_PLUGIN_PROBE_TIMEOUT", "1", 1);
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  (void)xsq_registry_scan_folder(r, fixture("crash"), NULL);
  assert_int_equal(xsq_registry_num_loaded(r, &loaded), XSQ_OK);
  assert_int_equal(xsq_registry_num_refused(r, &refused), XSQ_OK);
  assert_int_equal(loaded, 0);
  assert_int_equal(refused, 4);
  xsq_registry_destroy(r);
  unsetenv("XSQ_PLUGIN_PROBE_TIMEOUT");
}

/* head -c N of a shipped plugin, for lengths through the whole file: every copy is refused, or
 * loaded when only the section headers at the end are cut (they are not needed to run); none ends
 * this process. */
static void test_truncated_plugin(void** state) {
  char dir[PATH_MAX], path[PATH_MAX + 64];
  const char* whole = PLUGINS "/libxsq_gaussian.so";
  struct stat st;
  const size_t lengths[] = {0, 16, 64, 1000, 3000, 8192, 20000};
  size_t i, crashed = 0;
  (void)state;
  assert_int_equal(stat(whole, &st), 0);
  temp_folder(dir, sizeof dir);
  for (i = 0; i < sizeof lengths / sizeof lengths[0] + 2; ++i) {
    const size_t n = i < sizeof lengths / sizeof lengths[0]
                         ? lengths[i]
                         : (i == sizeof lengths / sizeof lengths[0] ? (size_t)st.st_size / 2
                                                                    : (size_t)st.st_size - 1);
    xsq_registry* r = NULL;
    int32_t loaded = -1;
    const char *rpath = NULL, *rmessage = NULL;
    xsq_status rstatus = XSQ_OK;
    if (n >= (size_t)st.st_size) continue;
    /* A new file each time: rewriting a loaded library's file in place changes its mapped pages
     * in every process that loaded it (why installers rename), which is not what is tested. */
    snprintf(path, sizeof path, "%s/libxsq_trunc_%zu.so", dir, n);
    copy_file(whole, path, n, 0644);
    assert_int_equal(xsq_registry_create(&r), XSQ_OK);
    if (xsq_registry_load(r, path) == XSQ_OK) {
      /* Only what is not loaded at run time was cut (section headers, debug information): a
       * working plugin, which must then work. */
      xsq_similarity* f = NULL;
      const double x[2] = {0.1, 0.2}, m[2] = {1.0, 0.0};
      const xsq_pair p = {x, 2, m, 2};
      double v = -1.0;
      assert_int_equal(xsq_similarity_create(r, "gaussian", "", &f), XSQ_OK);
      assert_int_equal(xsq_similarity_evaluate(f, &p, &p, 1, &v), XSQ_OK);
      assert_true(v == 1.0);
      xsq_similarity_destroy(f);
      printf("head -c %zu: loaded, works\n", n);
    } else {
      assert_int_equal(xsq_registry_num_loaded(r, &loaded), XSQ_OK);
      assert_int_equal(loaded, 0);
      assert_int_equal(xsq_registry_refused(r, 0, &rpath, &rstatus, &rmessage), XSQ_OK);
      if (strstr(rmessage, "crashed the plugin probe") != NULL) ++crashed;
      printf("head -c %zu: %s\n", n, rmessage);
    }
    xsq_registry_destroy(r);
    unlink(path);
  }
  /* The reported defect: 3000 bytes give a file that dlopen maps and then faults on. */
  assert_true(crashed >= 1);
  rmdir(dir);
}

/* A probe per file identity: the same refused file twice, one probe run; touched, a second. */
static void test_probe_results_cached(void** state) {
  char dir[PATH_MAX], script[PATH_MAX + 32], count[PATH_MAX + 32], copy[PATH_MAX + 32];
  FILE* f;
  int runs = 0, c;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(script, sizeof script, "%s/probe.sh", dir);
  snprintf(count, sizeof count, "%s/count", dir);
  snprintf(copy, sizeof copy, "%s/libxsq_abort_copy.so", dir);
  copy_file(fixture("crash/libxsq_abort.so"), copy, SIZE_MAX, 0644);
  f = fopen(script, "w");
  assert_non_null(f);
  fprintf(f, "#!/bin/sh\necho run >> '%s'\nexec '%s' \"$@\"\n", count, PROBE);
  fclose(f);
  assert_int_equal(chmod(script, 0755), 0);
  setenv("XSQ_PLUGIN_PROBE", script, 1);
  expect_refused_path(copy, XSQ_ERR_PLUGIN_NOT_LOADABLE, "SIGABRT");
  expect_refused_path(copy, XSQ_ERR_PLUGIN_NOT_LOADABLE, "SIGABRT");
  f = fopen(count, "r");
  assert_non_null(f);
  while ((c = fgetc(f)) != EOF) runs += c == '\n';
  fclose(f);
  assert_int_equal(runs, 1);
  /* Another content (one byte appended): probed again. */
  f = fopen(copy, "ab");
  assert_non_null(f);
  fputc(0, f);
  fclose(f);
  expect_refused_path(copy, XSQ_ERR_PLUGIN_NOT_LOADABLE, "SIGABRT");
  f = fopen(count, "r");
  runs = 0;
  while ((c = fgetc(f)) != EOF) runs += c == '\n';
  fclose(f);
  assert_int_equal(runs, 2);
  unsetenv("XSQ_PLUGIN_PROBE");
  unlink(script);
  unlink(count);
  unlink(copy);
  rmdir(dir);
}

static void test_probe_program_missing(void** state) {
  (void)state;
  setenv("XSQ_PLUGIN_PROBE", "/nonexistent/xsq-plugin-probe", 1);
  expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "not probed: XSQ_PLUGIN_PROBE='/nonexistent/xsq-plugin-probe' is not an "
                      "executable file");
  unsetenv("XSQ_PLUGIN_PROBE");
}

/* Files and folders every user can write are refused; a sticky folder (like /tmp) with a file of
 * this user is accepted. */
static void test_world_writable(void** state) {
  char dir[PATH_MAX], path[PATH_MAX + 32];
  xsq_registry* r = NULL;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(path, sizeof path, "%s/libxsq_ww.so", dir);
  copy_file(PLUGINS "/libxsq_gaussian.so", path, SIZE_MAX, 0666);
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, "the file is writable by every user");
  assert_int_equal(chmod(path, 0644), 0);
  assert_int_equal(chmod(dir, 0777), 0);
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, "is writable by every user");
  assert_int_equal(chmod(dir, 01777), 0);
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  expect_loads(r, path);
  xsq_registry_destroy(r);
  unlink(path);
  rmdir(dir);
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec / 1e9;
}

/* The number of processes in process group `pgid` that are not zombies (a zombie is ended: it
 * waits for its parent, init for an orphan, to collect it), from /proc. */
static int live_in_group(long pgid) {
  DIR* d = opendir("/proc");
  struct dirent* e;
  int n = 0;
  assert_non_null(d);
  while ((e = readdir(d)) != NULL) {
    char path[300], text[1024];
    FILE* f;
    size_t got;
    const char* close_paren;
    char state = 0;
    long ppid = 0, pgrp = 0;
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    snprintf(path, sizeof path, "/proc/%s/stat", e->d_name);
    f = fopen(path, "r");
    if (f == NULL) continue;
    got = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[got] = '\0';
    close_paren = strrchr(text, ')');
    if (close_paren == NULL || sscanf(close_paren + 1, " %c %ld %ld", &state, &ppid, &pgrp) != 3)
      continue;
    if (pgrp == pgid && state != 'Z') ++n;
  }
  closedir(d);
  return n;
}

/* Waits up to 2 s for the processes of group `pgid` to end (SIGKILL is delivered asynchronously).
 */
static int group_ends(long pgid) {
  const double until = now_s() + 2.0;
  while (live_in_group(pgid) > 0) {
    if (now_s() > until) return 0;
    usleep(10000);
  }
  return 1;
}

/* The process ids the fork fixture's child wrote: its own and its process group's. */
static void read_pids(const char* file, long* pid, long* pgid) {
  FILE* f = fopen(file, "r");
  assert_non_null(f);
  assert_int_equal(fscanf(f, "%ld %ld", pid, pgid), 2);
  fclose(f);
}

/* The reported defect: a plugin whose evaluate forks a child that keeps the probe's output pipe
 * open kept a scan waiting for the whole time-out (10 s), was reported as not finishing although
 * the probe had, and left the child running. Now the scan returns as soon as the probe has ended,
 * the message says what happened, and the probe's process group (the probe and all it started) is
 * gone. */
static void test_fork_in_evaluate(void** state) {
  char dir[PATH_MAX], pids[PATH_MAX + 32];
  xsq_registry* r = NULL;
  int32_t loaded = -1, refused = -1;
  const char *rpath = NULL, *rmessage = NULL;
  xsq_status rstatus = XSQ_OK;
  long pid = 0, pgid = 0;
  double start, took;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(pids, sizeof pids, "%s/pids", dir);
  setenv("XSQ_FIXTURE_FORK_PIDS", pids, 1);
  unsetenv("XSQ_PLUGIN_PROBE_TIMEOUT"); /* the default, 10 s */
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  start = now_s();
  (void)xsq_registry_scan_folder(r, fixture("fork"), NULL);
  took = now_s() - start;
  printf("scan of fork/: %.3f s\n", took);
  assert_int_equal(xsq_registry_num_loaded(r, &loaded), XSQ_OK);
  assert_int_equal(xsq_registry_num_refused(r, &refused), XSQ_OK);
  assert_int_equal(loaded, 0);
  assert_int_equal(refused, 1);
  assert_int_equal(xsq_registry_refused(r, 0, &rpath, &rstatus, &rmessage), XSQ_OK);
  printf("%s\n", rmessage);
  assert_int_equal(rstatus, XSQ_ERR_PLUGIN_NOT_LOADABLE);
  assert_contains(rmessage, fixture("fork/libxsq_fork.so"));
  assert_contains(rmessage, "the probe finished, but the plugin left");
  assert_contains(rmessage, "holding the probe's output open");
  assert_true(took < 3.0);
  read_pids(pids, &pid, &pgid);
  assert_true(pgid != pid); /* the child is in the probe's group, not a group of its own */
  assert_true(group_ends(pgid));
  xsq_registry_destroy(r);
  unsetenv("XSQ_FIXTURE_FORK_PIDS");
  unlink(pids);
  rmdir(dir);
}

/* The same with a child that closes its inherited output: the probe's pipe ends with the probe, so
 * only the processes left show what happened. They are ended and the file is refused. */
static void test_fork_in_evaluate_closing_output(void** state) {
  char dir[PATH_MAX], pids[PATH_MAX + 32], copy[PATH_MAX + 32];
  long pid = 0, pgid = 0;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(pids, sizeof pids, "%s/pids", dir);
  snprintf(copy, sizeof copy, "%s/libxsq_fork_closing.so", dir);
  copy_file(fixture("fork/libxsq_fork.so"), copy, SIZE_MAX, 0644);
  setenv("XSQ_FIXTURE_FORK_PIDS", pids, 1);
  setenv("XSQ_FIXTURE_FORK_CLOSE", "1", 1);
  expect_refused_path(copy, XSQ_ERR_PLUGIN_NOT_LOADABLE, "the probe finished, but the plugin left");
  read_pids(pids, &pid, &pgid);
  assert_true(group_ends(pgid));
  unsetenv("XSQ_FIXTURE_FORK_PIDS");
  unsetenv("XSQ_FIXTURE_FORK_CLOSE");
  unlink(pids);
  unlink(copy);
  rmdir(dir);
}

/* The reported defect: a 2 GB file named like a plugin stalled every scan for the time a hash of
 * all of it took. A file over the limit (256 MiB) is refused before any byte is read, naming its
 * size and the limit; a sparse file makes the test fast. */
static void test_file_over_size_limit(void** state) {
  char dir[PATH_MAX], path[PATH_MAX + 32];
  int fd;
  double start, took;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(path, sizeof path, "%s/libxsq_huge.so", dir);
  fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  assert_true(fd >= 0);
  assert_int_equal(write(fd, "\177ELF", 4), 4); /* an ELF start does not help it */
  assert_int_equal(ftruncate(fd, (off_t)2147483648LL), 0);
  close(fd);
  start = now_s();
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE,
                      "2147483648 bytes, over the 268435456-byte limit");
  took = now_s() - start;
  printf("2 GiB file refused in %.3f s\n", took);
  assert_true(took < 1.0);
  unlink(path);
  rmdir(dir);
}

/* A file that does not start like an ELF file is neither hashed nor probed: dlopen reads its
 * header only, and refuses it with its reason. The probe program here counts its runs. */
static void test_not_elf_not_probed(void** state) {
  char dir[PATH_MAX], script[PATH_MAX + 32], count[PATH_MAX + 32], path[PATH_MAX + 32];
  struct stat st;
  int fd;
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(script, sizeof script, "%s/probe.sh", dir);
  snprintf(count, sizeof count, "%s/count", dir);
  snprintf(path, sizeof path, "%s/libxsq_zeros.so", dir);
  {
    FILE* f = fopen(script, "w");
    assert_non_null(f);
    fprintf(f, "#!/bin/sh\necho run >> '%s'\nexec '%s' \"$@\"\n", count, PROBE);
    fclose(f);
  }
  assert_int_equal(chmod(script, 0755), 0);
  fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  assert_true(fd >= 0);
  assert_int_equal(ftruncate(fd, (off_t)64 << 20), 0); /* 64 MiB of zeros, sparse */
  close(fd);
  setenv("XSQ_PLUGIN_PROBE", script, 1);
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, "not loadable: ");
  unsetenv("XSQ_PLUGIN_PROBE");
  assert_int_not_equal(stat(count, &st), 0); /* the probe never ran */
  unlink(script);
  unlink(path);
  rmdir(dir);
}

/* The reported defect: a parent of the plugin's folder that every user can write was accepted,
 * although anyone could rename the folder away and put another in its place. Each folder up to /
 * is checked; a sticky one (like /tmp) is accepted when it belongs to root or this user and the
 * entry below it (the next folder of the path) too. */
static void test_world_writable_parent(void** state) {
  char top[PATH_MAX], mid[PATH_MAX + 8], low[PATH_MAX + 16], path[PATH_MAX + 32];
  xsq_registry* r = NULL;
  (void)state;
  temp_folder(top, sizeof top);
  snprintf(mid, sizeof mid, "%s/a", top);
  snprintf(low, sizeof low, "%s/b", mid);
  snprintf(path, sizeof path, "%s/libxsq_deep.so", low);
  assert_int_equal(mkdir(mid, 0755), 0);
  assert_int_equal(mkdir(low, 0755), 0);
  copy_file(PLUGINS "/libxsq_gaussian.so", path, SIZE_MAX, 0644);
  assert_int_equal(chmod(top, 0777), 0); /* two levels above the file */
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, top);
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, "is writable by every user");
  assert_int_equal(chmod(top, 0755), 0);
  assert_int_equal(chmod(mid, 0777), 0); /* the folder's parent */
  expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, mid);
  assert_int_equal(chmod(mid, 01777), 0); /* sticky, this user's: accepted */
  assert_int_equal(xsq_registry_create(&r), XSQ_OK);
  expect_loads(r, path);
  xsq_registry_destroy(r);
  if (geteuid() == 0) {
    /* Sticky, but the folder below it belongs to another user, who can rename it: refused. */
    assert_int_equal(chown(low, 65534, 65534), 0);
    expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, "belongs to another user");
    assert_int_equal(chown(low, 0, 0), 0);
    /* Sticky, but of another user, who can rename anything in it: refused. */
    assert_int_equal(chown(mid, 65534, 65534), 0);
    expect_refused_path(path, XSQ_ERR_PLUGIN_NOT_LOADABLE, mid);
    assert_int_equal(chown(mid, 0, 0), 0);
  }
  assert_int_equal(chmod(mid, 0755), 0);
  unlink(path);
  rmdir(low);
  rmdir(mid);
  rmdir(top);
}

/* The reported defect: an invalid XSQ_PLUGIN_PROBE_TIMEOUT was ignored for the default 10 s. It is
 * refused like an invalid XSQ_PLUGIN_PROBE: the file is not probed, hence not loaded, and the
 * message names the variable and its value. */
static void test_invalid_probe_timeout(void** state) {
  const char* const bad[] = {"abc", "-1", "0", "1e9", "3601", "inf", "nan", " 5", "5s", "0x10"};
  size_t i;
  (void)state;
  for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
    char needle[64];
    setenv("XSQ_PLUGIN_PROBE_TIMEOUT", bad[i], 1);
    snprintf(needle, sizeof needle, "XSQ_PLUGIN_PROBE_TIMEOUT='%s'", bad[i]);
    expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE, needle);
    expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE,
                        "not a number of seconds in (0, 3600]");
  }
  /* Valid values: the probe runs (and refuses this file for what it does). */
  setenv("XSQ_PLUGIN_PROBE_TIMEOUT", "2.5", 1);
  expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE, "SIGABRT");
  setenv("XSQ_PLUGIN_PROBE_TIMEOUT", "", 1); /* empty: the default */
  expect_refused_path(fixture("crash/libxsq_abort.so"), XSQ_ERR_PLUGIN_NOT_LOADABLE, "SIGABRT");
  unsetenv("XSQ_PLUGIN_PROBE_TIMEOUT");
}

/* A fractional time-out is named as given. */
static void test_fractional_timeout_named(void** state) {
  char dir[PATH_MAX], copy[PATH_MAX + 32];
  (void)state;
  temp_folder(dir, sizeof dir);
  snprintf(copy, sizeof copy, "%s/libxsq_hang_copy.so", dir);
  copy_file(fixture("crash/libxsq_hang.so"), copy, SIZE_MAX, 0644);
  setenv("XSQ_PLUGIN_PROBE_TIMEOUT", "0.5", 1);
  expect_refused_path(copy, XSQ_ERR_PLUGIN_NOT_LOADABLE, "did not finish within 0.5 s");
  unsetenv("XSQ_PLUGIN_PROBE_TIMEOUT");
  unlink(copy);
  rmdir(dir);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_bad_descriptor_pointer),
      cmocka_unit_test(test_bad_descriptor_pointer_without_probe),
      cmocka_unit_test(test_abort_in_evaluate),
      cmocka_unit_test(test_exit_in_create),
      cmocka_unit_test(test_hang_in_entry),
      cmocka_unit_test(test_scan_of_crashing_plugins),
      cmocka_unit_test(test_truncated_plugin),
      cmocka_unit_test(test_probe_results_cached),
      cmocka_unit_test(test_probe_program_missing),
      cmocka_unit_test(test_world_writable),
      cmocka_unit_test(test_fork_in_evaluate),
      cmocka_unit_test(test_fork_in_evaluate_closing_output),
      cmocka_unit_test(test_file_over_size_limit),
      cmocka_unit_test(test_not_elf_not_probed),
      cmocka_unit_test(test_world_writable_parent),
      cmocka_unit_test(test_invalid_probe_timeout),
      cmocka_unit_test(test_fractional_timeout_named),
  };
  /* These tests are of the probe itself: no verdict comes from the cross-process cache (that is
   * test_probe_cache.c), so each file's first load in this process runs the probe. */
  setenv("XSQ_PLUGIN_CACHE", "off", 1);
  return cmocka_run_group_tests(tests, NULL, NULL);
}
