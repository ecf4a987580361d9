// PluginRegistry (xsq/core/plugin_registry.hpp): the lists of loaded similarity functions and
// refused files, load() and scan() over the loader (loader.hpp), and create() of plugin-backed
// similarities (plugin_similarity.hpp).
#include "xsq/core/plugin_registry.hpp"

#include <algorithm>
#include <deque>
#include <mutex>
#include <set>
#include <utility>

#include "loader.hpp"
#include "plugin_similarity.hpp"

namespace xsq {

using plugins::Entry;
using plugins::Refusal;

struct PluginRegistry::State {
  mutable std::mutex mutex;
  std::deque<std::shared_ptr<const Entry>> entries;
  std::deque<PluginInfo> infos;  // parallel to entries, for borrowed access
  std::deque<PluginRefusal> refusals;
  std::set<std::string> seen;    // canonical paths a scan does not open again
  std::set<std::string> loaded;  // canonical paths of loaded libraries

  const Entry* find(const std::string& name) const {
    for (const auto& e : entries)
      if (e->info.name == name) return e.get();
    return nullptr;
  }
  std::shared_ptr<const Entry> find_shared(const std::string& name) const {
    for (const auto& e : entries)
      if (e->info.name == name) return e;
    return nullptr;
  }
  void record(const Refusal& r) {
    for (const auto& old : refusals)
      if (old.path == r.path() && old.code == r.code() && old.message == r.what()) return;
    refusals.push_back(PluginRefusal{r.path(), r.code(), r.what()});
  }
};

namespace {

using State = PluginRegistry::State;

// Loads `path` (already canonical) into the state; the caller holds the state's mutex (always
// taken before the loader's process-wide lock).
size_t add_library(State& state, const std::string& path) {
  state.seen.insert(path);
  if (state.loaded.count(path) != 0) return 0;
  std::vector<std::shared_ptr<const Entry>> found;
  try {
    found =
        plugins::open_library(path, [&state](const std::string& name) { return state.find(name); });
  } catch (const Refusal& r) {
    state.record(r);
    throw;
  }
  for (auto& e : found) {
    state.infos.push_back(e->info);
    state.entries.push_back(std::move(e));
  }
  state.loaded.insert(path);
  return found.size();
}

size_t scan_one_folder(State& state, const std::string& folder) {
  size_t added = 0;
  for (const auto& f : plugins::plugin_files(folder)) {
    std::string path;
    try {
      path = plugins::canonical_file(f);
    } catch (const Refusal& r) {
      state.record(r);
      continue;
    }
    if (state.seen.count(path) != 0) continue;
    try {
      added += add_library(state, path);
    } catch (const Refusal&) {
      // Recorded in the refused list; the scan goes on.
    }
  }
  return added;
}

std::string loaded_names(const State& state) {
  std::vector<std::string> names;
  for (const auto& e : state.entries) names.push_back(e->info.name);
  std::sort(names.begin(), names.end());
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::shared_ptr<Similarity> create_from(const State& state, const std::string& name,
                                        const std::string& params) {
  std::shared_ptr<const Entry> entry;
  {
    std::lock_guard<std::mutex> lock(state.mutex);
    entry = state.find_shared(name);
    if (entry == nullptr) {
      if (state.entries.empty()) {
        std::string dirs;
        for (const auto& d : PluginRegistry::search_path()) dirs += (dirs.empty() ? "" : ":") + d;
        // Why the files found there were not loaded, when some were: the first three reasons.
        std::string refused;
        const size_t shown = std::min<size_t>(state.refusals.size(), 3);
        for (size_t i = 0; i < shown; ++i) refused += "; refused: " + state.refusals[i].message;
        if (state.refusals.size() > shown)
          refused += "; and " + std::to_string(state.refusals.size() - shown) + " more refused";
        fail(ErrorCode::UnknownName, "no similarity named '" + name +
                                         "': no plugin is loaded (the scan path is " + dirs +
                                         "; set XSQ_PLUGIN_PATH to change it)" + refused);
      }
      fail(ErrorCode::UnknownName,
           "no similarity named '" + name + "' is loaded (loaded: " + loaded_names(state) + ")");
    }
  }
  return std::make_shared<plugins::PluginSimilarity>(std::move(entry), params);
}

}  // namespace

PluginRegistry::PluginRegistry() : state_(std::make_shared<State>()) {}
PluginRegistry::~PluginRegistry() = default;

void PluginRegistry::load(const std::string& path) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  std::string canonical;
  try {
    canonical = plugins::canonical_file(path);
  } catch (const Refusal& r) {
    state_->record(r);
    throw;
  }
  add_library(*state_, canonical);
}

size_t PluginRegistry::scan() {
  const auto folders = search_path();
  std::lock_guard<std::mutex> lock(state_->mutex);
  size_t added = 0;
  for (const auto& f : folders) added += scan_one_folder(*state_, f);
  return added;
}

size_t PluginRegistry::scan_folder(const std::string& folder) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return scan_one_folder(*state_, folder);
}

std::vector<std::string> PluginRegistry::search_path() {
  return plugins::search_path();
}

std::vector<PluginInfo> PluginRegistry::loaded() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return std::vector<PluginInfo>(state_->infos.begin(), state_->infos.end());
}

std::vector<PluginRefusal> PluginRegistry::refused() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return std::vector<PluginRefusal>(state_->refusals.begin(), state_->refusals.end());
}

size_t PluginRegistry::num_loaded() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->infos.size();
}

size_t PluginRegistry::num_refused() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->refusals.size();
}

const PluginInfo& PluginRegistry::loaded_at(size_t index) const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  check_id(static_cast<int64_t>(index), static_cast<int64_t>(state_->infos.size()),
           "loaded plugin index");
  return state_->infos[index];
}

const PluginRefusal& PluginRegistry::refused_at(size_t index) const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  check_id(static_cast<int64_t>(index), static_cast<int64_t>(state_->refusals.size()),
           "refused plugin index");
  return state_->refusals[index];
}

bool PluginRegistry::contains(const std::string& name) const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->find(name) != nullptr;
}

std::shared_ptr<Similarity> PluginRegistry::create(const std::string& name,
                                                   const std::string& params) const {
  return create_from(*state_, name, params);
}

SimilarityFactory PluginRegistry::factory() const {
  std::shared_ptr<const State> state = state_;
  return [state](const std::string& name, const std::string& params) {
    return create_from(*state, name, params);
  };
}

PluginRegistry& PluginRegistry::shared() {
  static PluginRegistry* registry = [] {
    auto* r = new PluginRegistry();
    r->scan();
    return r;
  }();
  return *registry;
}

SimilarityFactory default_similarity_factory() {
  return [](const std::string& name, const std::string& params) {
    return PluginRegistry::shared().create(name, params);
  };
}

}  // namespace xsq
