/* xsq-plugin-probe: loads one plugin file in a process of its own and exercises everything a load
 * and a first use run, so that a file that would crash its host crashes this process instead.
 *
 *   xsq-plugin-probe FILE
 *
 * The host (core/src/plugins/probe.cpp) runs it before it dlopens a file it has not loaded yet,
 * and refuses the file when the probe dies by a signal, exits with another status than 0 or 1, or
 * does not finish in time. What it runs: dlopen, the entry for index 0, 1, ... until NULL (at most
 * 256), a read of every descriptor's fields and strings; for each descriptor of this ABI major with
 * the required functions: create("") and, when that gives an instance, evaluate on sample pairs,
 * radius and jaccard_bound (if any) and destroy. A plugin that refuses "" or reports an error is
 * not at fault here: the host's own validation and contract checks decide about those.
 *
 * Exit status: 0 exercised, 1 the file could not be opened or has no entry (the host's own load
 * gives the exact reason), 2 bad usage. */
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

#include "xsq/plugin.h"

static void probe_set_error(const char* message) {
  (void)message;
}

static const xsq_plugin_host probe_host = {XSQ_PLUGIN_ABI_VERSION, sizeof(xsq_plugin_host),
                                           &probe_set_error};

/* Reads a plugin string up to a bound (a missing NUL is the host's to refuse, not a crash). */
static size_t touch_string(const char* s) {
  return s != NULL ? strnlen(s, 4097) : 0;
}

static void exercise(const xsq_similarity_plugin* d) {
  static const double xs[4][2] = {{0.1, 0.2}, {0.1, 0.2}, {0.5, 0.9}, {0.0, 0.0}};
  static const double ms[4][2] = {{1.0, 0.0}, {0.0, 1.0}, {1.0, 0.0}, {-1.0, -1.0}};
  xsq_pair pairs[4];
  double out[4];
  double r = 0.0;
  void* instance;
  int i;
  xsq_similarity_plugin desc;
  memset(&desc, 0, sizeof desc);
  /* Whole members only, as the host copies them (core/src/plugins/loader.cpp). */
  memcpy(&desc, d,
         d->struct_size >= XSQ_SIMILARITY_PLUGIN_SIZE_1_1 ? XSQ_SIMILARITY_PLUGIN_SIZE_1_1
                                                          : XSQ_SIMILARITY_PLUGIN_SIZE_1_0);
  if (desc.create == NULL || desc.destroy == NULL || desc.evaluate == NULL) return;
  instance = desc.create("");
  if (instance == NULL) return;
  for (i = 0; i < 4; ++i) {
    pairs[i].state = xs[i];
    pairs[i].state_len = 2;
    pairs[i].action = ms[i];
    pairs[i].action_len = 2;
  }
  (void)desc.evaluate(instance, &pairs[0], pairs, 4, out);
  (void)desc.evaluate(instance, &pairs[3], pairs, 1, out);
  if (desc.radius != NULL) (void)desc.radius(instance, 0.8, &r);
  if (desc.jaccard_bound != NULL) (void)desc.jaccard_bound(instance, 0.8, &r);
  desc.destroy(instance);
}

int main(int argc, char** argv) {
  void* handle;
  void* symbol;
  xsq_plugin_entry_fn entry;
  unsigned index;
  if (argc != 2) {
    fprintf(stderr, "usage: xsq-plugin-probe FILE\n");
    return 2;
  }
  handle = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (handle == NULL) return 1;
  symbol = dlsym(handle, XSQ_PLUGIN_ENTRY_SYMBOL);
  if (symbol == NULL) return 1;
  memcpy(&entry, &symbol, sizeof entry);
  for (index = 0; index < 256; ++index) {
    const xsq_similarity_plugin* d = entry(XSQ_PLUGIN_ABI_VERSION, index, &probe_host);
    if (d == NULL) break;
    /* Every field the host reads. A bad pointer faults here. */
    if (XSQ_PLUGIN_ABI_VERSION_MAJOR(d->abi_version) != XSQ_PLUGIN_ABI_MAJOR) continue;
    if (d->struct_size < XSQ_SIMILARITY_PLUGIN_SIZE_1_0) continue;
    (void)touch_string(d->name);
    (void)touch_string(d->description);
    (void)touch_string(d->version);
    exercise(d);
  }
  printf("probed %u descriptor(s)\n", index);
  return 0;
}
