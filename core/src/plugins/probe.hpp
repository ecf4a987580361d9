// The out-of-process probe of a plugin file (the model: GStreamer's plugin scanner). Before the
// host dlopens a file it has not loaded yet, the helper program xsq-plugin-probe
// (core/probe/xsq_plugin_probe.c) loads it and runs its entry and functions in a process of its
// own (and process group: killed when the probe ends, with all the plugin started); a file that
// crashes, aborts, exits, hangs or leaves processes behind there is refused with what happened,
// and the host is untouched. A file that does not start with the ELF magic is not probed (dlopen
// refuses it reading its header only). Results are cached by path, size, modification time and a
// hash of the content, per process and across processes (probe_cache.hpp: XSQ_PLUGIN_CACHE), so
// each file is probed once.
//
// XSQ_PLUGIN_PROBE (read with secure_getenv) selects the mode: unset or empty, the probe found
// beside libxsq (or the executable that links the core) or in the install folder; "off", no probe
// (files are loaded in the host directly: a file that crashes ends the host); any other value, the
// path of the probe program. XSQ_PLUGIN_PROBE_TIMEOUT: seconds before a probe is killed, a plain
// decimal in (0, 3600] (default 10); another value refuses every file probed, naming it.
#pragma once

#include <string>
#include <vector>

namespace xsq::plugins {

// Throws Refusal when probing is on and the probe shows that loading `path` (canonical) would
// harm the host, or when no probe program can be found (naming the places tried and the way to
// turn probing off). Returns normally when probing is off.
void probe_before_load(const std::string& path);

// The probe program that probe_before_load uses ("" when probing is off), or throws Error(Io)
// listing the places tried.
std::string probe_program();

// What read(2) gives from `fd` up to its end, or "" when a read fails. The probe reads the
// /proc/<pid>/stat files of other processes with it: a process that ends between open and read
// makes read fail with ESRCH, and that file is then skipped (a std::ifstream read through
// istreambuf_iterator threw instead, and the load failed as an internal error).
std::string read_text_or_empty(int fd);

// Whether the pages of [p, p + n) are mapped in this process (no read happens).
bool is_mapped(const void* p, size_t n);

}  // namespace xsq::plugins
