// The similarity plugin registry (docs/similarity.md, docs/tutorials/similarity-plugin.md):
// finds, loads and validates libxsq_*.so plugin libraries (the ABI of xsq/plugin.h), and creates
// xsq::Similarity instances from them by name and parameter text.
//
// Discovery, only when asked:
//   1. explicit load(path) calls, in call order;
//   2. scan(): the folders of XSQ_PLUGIN_PATH (':'-separated; when the variable is set it replaces
//      the defaults), else the defaults: the folder of the binary holding the core (libxsq.so,
//      found with dladdr), its xsq/plugins subfolder, ../lib/xsq/plugins beside it (for
//      executables in bin/), and the install folder XSQ_INSTALL_PLUGIN_DIR.
// Only files named libxsq_*.so are opened by a scan, in name order within a folder. A refused file
// does not stop the scan. When two plugins have the same name the first one found wins; the later
// file is refused with PluginDuplicate, naming both paths.
//
// Thread safety: all members may be called concurrently (an internal mutex guards the lists).
// Strings returned by loaded()/refused() entries stay valid until the registry is destroyed.
//
// The implementation lives in core/src/plugins/: registry.cpp (this class: the lists, load, scan,
// create), loader.cpp (host services, dlopen and the entry call, descriptor validation, the files
// a scan opens, the search path), plugin_similarity.cpp (the xsq::Similarity over a plugin
// instance) and contract.cpp (check_similarity, declared in xsq/core/plugins/contract.hpp).
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugins/contract.hpp"     // CheckOptions, check_similarity
#include "xsq/core/plugins/plugin_info.hpp"  // PluginInfo, PluginRefusal
#include "xsq/core/similarity.hpp"

namespace xsq {

class PluginRegistry {
 public:
  PluginRegistry();
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  // Loads one library (any file name). A library already loaded by this registry (same canonical
  // path) is not loaded again. Throws Error with the refusal's code and message (which starts with
  // the path) and also records the refusal in refused(). All descriptors of a library are
  // validated before any is added: a library loads completely or not at all.
  void load(const std::string& path);
  // Scans search_path() for libxsq_*.so files not seen before by this registry; returns the number
  // of similarity functions added. Never throws for a refused file (see refused()).
  size_t scan();
  // Loads the folder's libxsq_*.so files (as scan() does for each folder of the search path).
  size_t scan_folder(const std::string& folder);

  // The folders scan() reads, in order (existing or not), without duplicates.
  static std::vector<std::string> search_path();

  // Snapshots of the lists, in load order.
  std::vector<PluginInfo> loaded() const;
  std::vector<PluginRefusal> refused() const;
  size_t num_loaded() const;
  size_t num_refused() const;
  // Borrowed entries: valid until the registry is destroyed. Throw Error(OutOfRange).
  const PluginInfo& loaded_at(size_t index) const;
  const PluginRefusal& refused_at(size_t index) const;
  bool contains(const std::string& name) const;

  // Creates a similarity instance; the library stays loaded while the instance lives, even after
  // the registry is destroyed. Its evaluate() checks every value (Error(Numeric) naming the
  // plugin, its path, the pair's index and both pairs' features); a failure the plugin reports is
  // Error(InvalidArgument) with its message. Its radius(delta) is the plugin's bound widened to
  // R + 1e-9 * (1 + R) against rounding, +infinity for delta <= 0 and 0 for delta > 1. Throws
  // Error(UnknownName) naming the function and listing the loaded ones, or Error(PluginCreate) with
  // the plugin's message.
  std::shared_ptr<Similarity> create(const std::string& name, const std::string& params) const;
  // A factory over this registry's plugins. It keeps the registry's plugin list alive, so it may
  // outlive the registry object (plugins loaded later through this registry are visible to it).
  SimilarityFactory factory() const;

  // The process-wide registry, scanned once on first use (thread-safe). Never destroyed.
  static PluginRegistry& shared();

  struct State;  // implementation detail

 private:
  std::shared_ptr<State> state_;
};

// The factory of the process-wide registry: what make_agent() uses to resolve `similarity`.
SimilarityFactory default_similarity_factory();

}  // namespace xsq
