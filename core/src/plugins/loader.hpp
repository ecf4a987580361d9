// The plugin loader, private to the core: the host services handed to plugins, the dlopen of a
// library and the one call of its entry per library and process, the validation of what the entry
// returned, and the file system side of discovery (which files a scan opens, the search path).
// The registry (registry.cpp) keeps the lists; this file knows nothing of them.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/core/plugins/plugin_info.hpp"
#include "xsq/plugin.h"

namespace xsq::plugins {

// ---------------------------------------------------------------------------------------------
// Host services. The message a failing plugin call records (host->set_error) is kept per thread:
// clear it before a plugin call, take it after the call failed.

void clear_plugin_error();
// The recorded message, or "the plugin gave no reason"; clears it.
std::string take_plugin_error();

// ---------------------------------------------------------------------------------------------
// Libraries and descriptors.

struct Library {
  void* handle = nullptr;
  std::string path;
  // What the entry returned for index 0, 1, ... up to its NULL: asked once per loaded library and
  // process, so a plugin's static state is written only while no instance of it exists.
  std::vector<const xsq_similarity_plugin*> descriptors;
  Library(void* h, std::string p) : handle(h), path(std::move(p)) {}
  Library(const Library&) = delete;
  Library& operator=(const Library&) = delete;
  ~Library();  // dlclose
};

// One validated similarity function: the host's copy of its descriptor.
struct Entry {
  PluginInfo info;
  std::shared_ptr<Library> library;  // keeps the code loaded
  xsq_similarity_plugin desc;        // zero beyond the plugin's struct_size
};

// Why a file (or one of its descriptors) is refused; what() starts with the path.
class Refusal : public Error {
 public:
  Refusal(ErrorCode code, const std::string& path, const std::string& what)
      : Error(code, path + ": " + what), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The similarity already loaded under `name` (by the registry asking), or nullptr.
using FindLoaded = std::function<const Entry*(const std::string& name)>;

// Opens the library at `path` (canonical) and validates every descriptor its entry returned:
// ABI major, struct_size, name, required functions, a name twice in the library or already loaded
// (find_loaded). All or nothing. Loads and entry calls are serialised across the process (one
// lock), and the entry of a library is called once per process however many registries load it.
// Throws Refusal.
std::vector<std::shared_ptr<const Entry>> open_library(const std::string& path,
                                                       const FindLoaded& find_loaded);

// ---------------------------------------------------------------------------------------------
// Discovery on the file system.

// The largest file a load or a scan opens: 256 MiB. The shipped plugins are tens of KiB and a
// plugin with debug information a few MiB; a larger file named like a plugin is not one, and
// refusing it before any byte is read keeps a scan from hashing (for the probe cache) gigabytes.
constexpr uint64_t kMaxPluginFileSize = uint64_t{256} << 20;
// "SIZE bytes, over the 268435456-byte limit ..." (the refusal of a larger file).
std::string size_limit_text(int64_t size);

// Canonical path of an existing regular file, or a Refusal(PluginNotLoadable); also refused: a
// file over kMaxPluginFileSize, a file writable by every user, or one under a folder writable by
// every user (check_permissions).
std::string canonical_file(const std::string& path);
// Refuses (Refusal(PluginNotLoadable)) a file that another user could replace: the file writable
// by every user, or any folder from its own up to / writable by every user, unless that folder is
// sticky (like /tmp: an entry in it can be renamed or removed only by its owner, the folder's
// owner or root), belongs to root or this user, and its entry on the path (the file, or the next
// folder) belongs to root or this user too. OpenSSH's check of the paths it trusts (safe_path)
// walks the same chain; it refuses group-writable folders too, which this check leaves to the
// administrator. `path` must be canonical (no symbolic links, absolute).
void check_permissions(const std::string& path);
// The folder of the file holding the core: libxsq.so, or the program that links the core.
std::string core_binary_dir();
// The files a scan of `folder` opens: regular files named libxsq_*.so, in name order (none when
// the folder does not exist or cannot be read).
std::vector<std::string> plugin_files(const std::string& folder);
// The folders a scan reads, in order, without duplicates (PluginRegistry::search_path()).
std::vector<std::string> search_path();

}  // namespace xsq::plugins
