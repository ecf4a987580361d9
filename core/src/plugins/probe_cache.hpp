// The probe verdicts kept across processes (the model: GStreamer's registry cache), so that a run
// of many processes does not fork the plugin probe (probe.hpp) for every plugin in every process.
//
// One file, by default $XDG_CACHE_HOME/xsq/probe-cache-v1 ($HOME/.cache/xsq/probe-cache-v1 when
// XDG_CACHE_HOME is unset, empty or not absolute). XSQ_PLUGIN_CACHE (read with secure_getenv, as
// XDG_CACHE_HOME and HOME are: a setuid program has no cache) chooses: unset or empty, that
// default; "off" or "0", no cache; any other value, the path of the file.
//
// An entry is keyed by the host (this libxsq's version, its plugin ABI version, and the probe
// program's path, size and modification time: a new libxsq or probe never trusts an old verdict)
// and the plugin file (canonical path, size, modification time in ns, FNV-1a 64 of the content).
// Writers merge with what the file holds when they write, under an flock on FILE.lock, and replace
// it by rename() of a temporary file in the same folder: a reader never sees a half-written file.
// A file that is missing, unreadable, truncated, corrupt or of another format holds no entries (and
// is replaced by the next write); a folder that cannot be created or written means no cache. None
// of these is an error: the cache only ever saves a probe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace xsq::plugins {

// The identity of a plugin file.
struct ProbedFile {
  std::string path;  // canonical
  int64_t size = 0;
  int64_t mtime_ns = 0;
  uint64_t hash = 0;  // FNV-1a 64 of the content
};

// What the probe said: nothing (the file may be loaded) or the reason to refuse it.
struct ProbeVerdict {
  std::optional<std::string> refusal;
};

// The cache file in use, "" when there is none (XSQ_PLUGIN_CACHE=off, or no HOME).
std::string probe_cache_file();

// The key of the host that probes with `probe_program`: libxsq's version, the plugin ABI version,
// the probe's path, size and modification time.
std::string probe_cache_host(const std::string& probe_program);

// The verdict that `cache_file` holds for `file` probed by `host`, or nothing (no entry, or no
// usable file).
std::optional<ProbeVerdict> probe_cache_lookup(const std::string& cache_file,
                                               const std::string& host, const ProbedFile& file);

// Adds the verdict to `cache_file` (creating its folder), merged with the entries the file holds
// now; entries of files that have changed or gone are dropped. Returns whether the file was
// written; a failure is silent otherwise.
bool probe_cache_store(const std::string& cache_file, const std::string& host,
                       const ProbedFile& file, const ProbeVerdict& verdict);

}  // namespace xsq::plugins
