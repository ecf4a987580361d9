#include "xsq/core/plugin_registry.hpp"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <system_error>
#include <utility>

#include "xsq/core/rng.hpp"
#include "xsq/plugin.h"

#ifndef XSQ_INSTALL_PLUGIN_DIR
#define XSQ_INSTALL_PLUGIN_DIR "/usr/local/lib/xsq/plugins"
#endif

namespace fs = std::filesystem;

namespace xsq {

namespace {

// ---------------------------------------------------------------------------------------------
// Host services handed to plugins. The message of a failing plugin call is kept per thread.

thread_local std::string plugin_error_message;

void host_set_error(const char* message) {
  try {
    plugin_error_message = message != nullptr ? message : "";
  } catch (...) {
    // Out of memory while copying the message: the call still fails, without a message.
  }
}

const xsq_plugin_host kHost = {XSQ_PLUGIN_ABI_VERSION, sizeof(xsq_plugin_host), &host_set_error};

void clear_plugin_error() {
  plugin_error_message.clear();
}

std::string take_plugin_error() {
  std::string m = std::move(plugin_error_message);
  plugin_error_message.clear();
  if (m.empty()) return "the plugin gave no reason";
  return m;
}

static_assert(sizeof(PairView) == sizeof(xsq_pair), "PairView and xsq_pair share one layout");
static_assert(offsetof(PairView, state) == offsetof(xsq_pair, state), "PairView::state");
static_assert(offsetof(PairView, state_len) == offsetof(xsq_pair, state_len), "state_len");
static_assert(offsetof(PairView, action) == offsetof(xsq_pair, action), "PairView::action");
static_assert(offsetof(PairView, action_len) == offsetof(xsq_pair, action_len), "action_len");

inline const xsq_pair* as_pairs(const PairView* p) {
  return reinterpret_cast<const xsq_pair*>(p);
}

constexpr uint32_t kMaxDescriptors = 256;
constexpr size_t kMaxNameLength = 64;
constexpr size_t kMaxTextLength = 4096;
// Radius bounds are widened by this relative amount, so that rounding in the evaluation of f can
// never exclude a pair with f >= delta from a radius search.
constexpr double kRadiusSlack = 1e-9;

std::string format_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string format_short(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string format_vector(const double* v, size_t n) {
  std::string s = "[";
  const size_t shown = std::min<size_t>(n, 8);
  for (size_t i = 0; i < shown; ++i) {
    if (i > 0) s += ", ";
    s += format_short(v[i]);
  }
  if (shown < n) s += ", ... (" + std::to_string(n) + " values)";
  return s + "]";
}

std::string format_pair(const PairView& p) {
  return "(state " + format_vector(p.state, p.state_len) + ", action " +
         format_vector(p.action, p.action_len) + ")";
}

// A bounded copy of a C string owned by a plugin (which might lack its NUL).
std::string plugin_string(const char* s, size_t limit) {
  if (s == nullptr) return std::string();
  const size_t n = strnlen(s, limit + 1);
  std::string out(s, std::min(n, limit));
  if (n > limit) out += "...";
  return out;
}

bool valid_name(const char* name) {
  if (name == nullptr) return false;
  const size_t n = strnlen(name, kMaxNameLength + 1);
  if (n == 0 || n > kMaxNameLength) return false;
  for (size_t i = 0; i < n; ++i) {
    const char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

std::string strip_prefix(const std::string& text, const std::string& prefix) {
  if (text.compare(0, prefix.size(), prefix) == 0) return text.substr(prefix.size());
  return text;
}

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
  ~Library() {
    if (handle != nullptr) dlclose(handle);
  }
};

// One validated similarity function: the host's copy of its descriptor.
struct Entry {
  PluginInfo info;
  std::shared_ptr<Library> library;  // keeps the code loaded
  xsq_similarity_plugin desc;        // zero beyond the plugin's struct_size
};

class Refusal : public Error {
 public:
  Refusal(ErrorCode code, const std::string& path, const std::string& what)
      : Error(code, path + ": " + what), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace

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

// Loading and the calls of plugin entries are serialised across the process: two registries may
// load the same library (one dlopen handle) at once, and a plugin keeps the host table in a static
// (xsq/plugin.h promises that the entry is never called from two threads at once).
std::mutex& entry_mutex() {
  static std::mutex m;
  return m;
}

// The Library of the shared object at `path`: the one already loaded in this process (by any
// registry), or a new one whose entry is called here, once. The caller holds entry_mutex().
std::shared_ptr<Library> open_shared(const std::string& path) {
  static std::map<void*, std::weak_ptr<Library>> loaded;
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* err = dlerror();
    std::string why = err != nullptr ? err : "unknown dlopen error";
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  "not loadable: " + strip_prefix(why, path + ": "));
  }
  for (auto it = loaded.begin(); it != loaded.end();)
    it = it->second.expired() ? loaded.erase(it) : std::next(it);
  const auto known = loaded.find(handle);
  if (known != loaded.end()) {
    std::shared_ptr<Library> library = known->second.lock();
    dlclose(handle);  // the Library holds its own reference
    return library;
  }
  auto library = std::make_shared<Library>(handle, path);

  dlerror();
  void* symbol = dlsym(handle, XSQ_PLUGIN_ENTRY_SYMBOL);
  if (symbol == nullptr)
    throw Refusal(ErrorCode::PluginNoEntry, path,
                  "no entry symbol '" XSQ_PLUGIN_ENTRY_SYMBOL
                  "' (not a libxsq similarity plugin, or built without exporting it)");
  xsq_plugin_entry_fn entry;
  static_assert(sizeof entry == sizeof symbol, "function and object pointers of one size");
  std::memcpy(&entry, &symbol, sizeof entry);
  for (uint32_t index = 0;; ++index) {
    if (index == kMaxDescriptors)
      throw Refusal(ErrorCode::PluginContract, path,
                    XSQ_PLUGIN_ENTRY_SYMBOL " did not end its list with NULL within " +
                        std::to_string(kMaxDescriptors) + " descriptors");
    clear_plugin_error();
    const xsq_similarity_plugin* d = entry(XSQ_PLUGIN_ABI_VERSION, index, &kHost);
    if (d == nullptr) break;
    library->descriptors.push_back(d);
  }
  loaded[handle] = library;
  return library;
}

// Opens and validates one library; the caller holds the state's mutex (always taken before
// entry_mutex()). Throws Refusal.
std::vector<std::shared_ptr<const Entry>> open_library(const State& state,
                                                       const std::string& path) {
  std::lock_guard<std::mutex> entry_lock(entry_mutex());
  const std::shared_ptr<Library> library = open_shared(path);
  std::vector<std::shared_ptr<const Entry>> found;
  for (uint32_t index = 0; index < library->descriptors.size(); ++index) {
    const xsq_similarity_plugin* d = library->descriptors[index];

    const std::string which = "descriptor " + std::to_string(index);

    const uint32_t major = XSQ_PLUGIN_ABI_VERSION_MAJOR(d->abi_version);
    if (major != XSQ_PLUGIN_ABI_MAJOR)
      throw Refusal(ErrorCode::PluginAbiMismatch, path,
                    "plugin ABI mismatch: " + which + " was built for plugin ABI " +
                        std::to_string(major) + "." +
                        std::to_string(XSQ_PLUGIN_ABI_VERSION_MINOR(d->abi_version)) +
                        ", this libxsq supports " + std::to_string(XSQ_PLUGIN_ABI_MAJOR) +
                        ".x (rebuild the plugin against this xsq/plugin.h)");
    if (d->struct_size < XSQ_SIMILARITY_PLUGIN_SIZE_1_0)
      throw Refusal(ErrorCode::PluginStructSize, path,
                    which + " has struct_size " + std::to_string(d->struct_size) +
                        ", smaller than the " + std::to_string(XSQ_SIMILARITY_PLUGIN_SIZE_1_0) +
                        " bytes of a plugin ABI 1.0 descriptor");
    if (!valid_name(d->name))
      throw Refusal(ErrorCode::PluginInvalidName, path,
                    "invalid similarity name " +
                        (d->name == nullptr ? std::string("NULL")
                                            : "'" + plugin_string(d->name, kMaxNameLength) + "'") +
                        " (" + which + "): a name is 1 to " + std::to_string(kMaxNameLength) +
                        " characters of [a-z0-9_]");
    const std::string name(d->name);

    auto e = std::make_shared<Entry>();
    std::memset(&e->desc, 0, sizeof e->desc);
    std::memcpy(&e->desc, d, std::min<size_t>(d->struct_size, sizeof e->desc));
    std::string missing;
    if (e->desc.create == nullptr) missing += missing.empty() ? "create" : ", create";
    if (e->desc.destroy == nullptr) missing += missing.empty() ? "destroy" : ", destroy";
    if (e->desc.evaluate == nullptr) missing += missing.empty() ? "evaluate" : ", evaluate";
    if (!missing.empty())
      throw Refusal(
          ErrorCode::PluginMissingFunction, path,
          "similarity '" + name + "' (" + which + ") lacks the required function(s) " + missing);

    for (const auto& other : found)
      if (other->info.name == name)
        throw Refusal(ErrorCode::PluginDuplicate, path,
                      "the library declares the similarity '" + name + "' twice");
    if (const Entry* first = state.find(name))
      throw Refusal(ErrorCode::PluginDuplicate, path,
                    "a similarity named '" + name + "' is already loaded from " + first->info.path +
                        "; this one is shadowed");

    e->info.name = name;
    e->info.description = plugin_string(d->description, kMaxTextLength);
    e->info.version = plugin_string(d->version, kMaxNameLength);
    e->info.path = path;
    e->library = library;
    found.push_back(std::move(e));
  }
  if (found.empty())
    throw Refusal(ErrorCode::PluginNoEntry, path,
                  XSQ_PLUGIN_ENTRY_SYMBOL " returned no similarity (NULL for index 0)");
  return found;
}

// Canonical path of an existing file, or a Refusal(PluginNotLoadable).
std::string canonical_file(const std::string& path) {
  if (path.empty()) throw Refusal(ErrorCode::PluginNotLoadable, "\"\"", "empty path");
  std::error_code ec;
  fs::path p = fs::canonical(fs::path(path), ec);
  if (ec) throw Refusal(ErrorCode::PluginNotLoadable, path, "cannot open: " + ec.message());
  if (!fs::is_regular_file(p, ec))
    throw Refusal(ErrorCode::PluginNotLoadable, p.string(), "not a regular file");
  return p.string();
}

// Loads `path` (already canonical) into the state; the caller holds the mutex.
size_t add_library(State& state, const std::string& path) {
  state.seen.insert(path);
  if (state.loaded.count(path) != 0) return 0;
  std::vector<std::shared_ptr<const Entry>> found;
  try {
    found = open_library(state, path);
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

bool is_plugin_file_name(const std::string& name) {
  const std::string prefix = "libxsq_", suffix = ".so";
  return name.size() > prefix.size() + suffix.size() &&
         name.compare(0, prefix.size(), prefix) == 0 &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

size_t scan_one_folder(State& state, const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return 0;
  std::vector<std::string> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!is_plugin_file_name(name)) continue;
    std::error_code fec;
    if (!fs::is_regular_file(it->path(), fec)) continue;
    files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  size_t added = 0;
  for (const auto& f : files) {
    std::string path;
    try {
      path = canonical_file(f);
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

// The file holding this code: libxsq.so, or the executable when the core is linked statically.
std::string core_binary_dir() {
  Dl_info info;
  void* extra = nullptr;
  void* self = reinterpret_cast<void*>(&core_binary_dir);
  std::string file;
  if (dladdr1(self, &info, &extra, RTLD_DL_LINKMAP) != 0) {
    const auto* map = static_cast<const struct link_map*>(extra);
    const bool main_program = map != nullptr && (map->l_name == nullptr || map->l_name[0] == '\0');
    if (!main_program && info.dli_fname != nullptr && std::strchr(info.dli_fname, '/') != nullptr)
      file = info.dli_fname;
  }
  std::error_code ec;
  if (file.empty()) file = fs::read_symlink("/proc/self/exe", ec).string();
  if (file.empty()) return std::string();
  fs::path p = fs::weakly_canonical(fs::path(file), ec);
  if (ec) p = fs::path(file);
  return p.parent_path().string();
}

std::shared_ptr<Similarity> create_from(const State& state, const std::string& name,
                                        const std::string& params);

}  // namespace

// ---------------------------------------------------------------------------------------------
// A similarity function served by a plugin.

namespace {

class PluginSimilarity final : public Similarity {
 public:
  PluginSimilarity(std::shared_ptr<const Entry> entry, const std::string& params)
      : entry_(std::move(entry)) {
    const xsq_similarity_plugin& d = entry_->desc;
    clear_plugin_error();
    instance_ = d.create(params.c_str());
    if (instance_ == nullptr)
      fail(ErrorCode::PluginCreate,
           label() + ": create failed with parameters \"" + params + "\": " + take_plugin_error());
    if (d.radius != nullptr) {
      double r = 0.0;
      clear_plugin_error();
      const int rc = d.radius(instance_, 0.5, &r);
      if (rc < 0) {
        const std::string why = take_plugin_error();
        d.destroy(instance_);
        fail(ErrorCode::PluginCreate, label() + ": radius query failed: " + why);
      }
      has_radius_ = rc > 0;
    }
  }
  ~PluginSimilarity() override { entry_->desc.destroy(instance_); }
  PluginSimilarity(const PluginSimilarity&) = delete;
  PluginSimilarity& operator=(const PluginSimilarity&) = delete;

  std::string name() const override { return entry_->info.name; }
  const std::string& path() const { return entry_->info.path; }
  std::string label() const { return "similarity '" + entry_->info.name + "' (" + path() + ")"; }

  // The plugin's values, unchecked (for check_similarity).
  void evaluate_raw(const PairView& p, const PairView* batch, size_t n, double* out) const {
    if (n == 0) return;
    clear_plugin_error();
    if (entry_->desc.evaluate(instance_, as_pairs(&p), as_pairs(batch), n, out) != 0)
      fail(ErrorCode::InvalidArgument, label() + ": evaluate failed: " + take_plugin_error());
  }

  void evaluate(const PairView& p, const PairView* batch, size_t n, double* out) const override {
    evaluate_raw(p, batch, n, out);
    for (size_t i = 0; i < n; ++i) {
      const double v = out[i];
      if (!(v >= 0.0 && v <= 1.0))
        fail(ErrorCode::Numeric, label() + " returned " + format_number(v) +
                                     (std::isfinite(v) ? ", outside [0, 1]," : "") + " for pair " +
                                     std::to_string(i) + " of a batch of " + std::to_string(n) +
                                     ": p = " + format_pair(p) + ", q = " + format_pair(batch[i]));
    }
  }

  bool has_radius() const override { return has_radius_; }

  double radius(double delta) const override {
    if (!has_radius_) fail(ErrorCode::InvalidArgument, label() + " has no radius bound");
    if (std::isnan(delta))
      fail(ErrorCode::OutOfRange, label() + ": radius bound asked for delta NaN");
    // Outside (0, 1] no plugin call is needed: all pairs qualify for delta <= 0, none for delta
    // > 1.
    if (delta <= 0.0) return std::numeric_limits<double>::infinity();
    if (delta > 1.0) return 0.0;
    double r = 0.0;
    clear_plugin_error();
    const int rc = entry_->desc.radius(instance_, delta, &r);
    if (rc < 0)
      fail(ErrorCode::InvalidArgument, label() + ": radius failed: " + take_plugin_error());
    if (rc == 0)
      fail(ErrorCode::PluginContract,
           label() + " declared a radius bound but gave none for delta " + format_number(delta));
    if (!std::isfinite(r) || r < 0.0)
      fail(ErrorCode::Numeric, label() + " returned the radius bound " + format_number(r) +
                                   " for delta " + format_number(delta) +
                                   " (must be finite and >= 0)");
    return r + kRadiusSlack * (1.0 + r);
  }

 private:
  std::shared_ptr<const Entry> entry_;
  void* instance_ = nullptr;
  bool has_radius_ = false;
};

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
        fail(ErrorCode::UnknownName, "no similarity named '" + name +
                                         "': no plugin is loaded (the scan path is " + dirs +
                                         "; set XSQ_PLUGIN_PATH to change it)");
      }
      fail(ErrorCode::UnknownName,
           "no similarity named '" + name + "' is loaded (loaded: " + loaded_names(state) + ")");
    }
  }
  return std::make_shared<PluginSimilarity>(std::move(entry), params);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// PluginRegistry.

PluginRegistry::PluginRegistry() : state_(std::make_shared<State>()) {}
PluginRegistry::~PluginRegistry() = default;

void PluginRegistry::load(const std::string& path) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  std::string canonical;
  try {
    canonical = canonical_file(path);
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
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("XSQ_PLUGIN_PATH")) {
    const std::string text(env);
    size_t start = 0;
    while (start <= text.size()) {
      size_t end = text.find(':', start);
      if (end == std::string::npos) end = text.size();
      if (end > start) candidates.push_back(text.substr(start, end - start));
      start = end + 1;
    }
  } else {
    const std::string dir = core_binary_dir();
    if (!dir.empty()) {
      candidates.push_back(dir);
      candidates.push_back(dir + "/xsq/plugins");
      candidates.push_back(dir + "/../lib/xsq/plugins");
    }
    candidates.push_back(XSQ_INSTALL_PLUGIN_DIR);
  }
  std::vector<std::string> out;
  for (const auto& c : candidates) {
    std::error_code ec;
    fs::path p = fs::weakly_canonical(fs::path(c), ec);
    std::string s = ec ? fs::path(c).lexically_normal().string() : p.string();
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  return out;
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
  if (index >= state_->infos.size())
    fail(ErrorCode::OutOfRange, "loaded plugin index " + std::to_string(index) + " outside [0, " +
                                    std::to_string(state_->infos.size()) + ")");
  return state_->infos[index];
}

const PluginRefusal& PluginRegistry::refused_at(size_t index) const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (index >= state_->refusals.size())
    fail(ErrorCode::OutOfRange, "refused plugin index " + std::to_string(index) + " outside [0, " +
                                    std::to_string(state_->refusals.size()) + ")");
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

// ---------------------------------------------------------------------------------------------
// The contract check.

namespace {

struct Sampled {
  int32_t s, a;
  PairView view;
};

std::string pair_id(const Sampled& p) {
  return "(s=" + std::to_string(p.s) + ",a=" + std::to_string(p.a) + ")";
}

}  // namespace

void check_similarity(const Similarity& f, const Matrix& xs, const Matrix& ms,
                      const CheckOptions& options) {
  if (xs.rows() < 1 || ms.rows() < 1)
    fail(ErrorCode::InvalidArgument, "check: the features describe no state or no action");
  if (options.samples < 1)
    fail(ErrorCode::InvalidArgument,
         "check: samples must be >= 1, got " + std::to_string(options.samples));
  if (!(options.tolerance >= 0.0))
    fail(ErrorCode::InvalidArgument, "check: tolerance must be >= 0");

  const auto* plugin = dynamic_cast<const PluginSimilarity*>(&f);
  const std::string who = plugin != nullptr ? plugin->label() : "similarity '" + f.name() + "'";
  auto contract = [&](const char* property, int32_t sample, const std::string& what) {
    fail(ErrorCode::PluginContract, who + " breaks the contract (" + property + ") on sample " +
                                        std::to_string(sample) + ": " + what);
  };
  auto eval = [&](const char* call, int32_t sample, const Sampled& p, const Sampled* q, size_t n,
                  double* out) {
    PairView batch[2];
    for (size_t i = 0; i < n; ++i) batch[i] = q[i].view;
    if (plugin != nullptr) {
      plugin->evaluate_raw(p.view, batch, n, out);
    } else {
      try {
        f.evaluate(p.view, batch, n, out);
      } catch (const Error& e) {
        if (e.code() != ErrorCode::Numeric) throw;
        contract("range", sample, std::string(call) + ": " + e.what());
      }
    }
    for (size_t i = 0; i < n; ++i)
      if (!(out[i] >= 0.0 && out[i] <= 1.0))
        contract("range", sample,
                 "f(" + pair_id(p) + ", " + pair_id(q[i]) + ") = " + format_number(out[i]) +
                     " is not a number in [0, 1]");
  };

  const int64_t ds = xs.cols(), da = ms.cols();
  auto sample_pair = [&](Rng& rng) {
    Sampled p;
    p.s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(xs.rows())));
    p.a = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(ms.rows())));
    p.view = PairView{xs.row(p.s).data(), static_cast<size_t>(ds), ms.row(p.a).data(),
                      static_cast<size_t>(da)};
    return p;
  };

  Rng rng(derive_seed(options.seed, 0x636865636b));  // "check"
  const double tol = options.tolerance;
  for (int32_t k = 0; k < options.samples; ++k) {
    const Sampled p = sample_pair(rng);
    const Sampled q = sample_pair(rng);
    const Sampled pq[2] = {p, q}, qp[2] = {q, p};
    double a[2], b[2], c[2], d[2];
    eval("f(p, [p, q])", k, p, pq, 2, a);  // f(p,p), f(p,q)
    eval("f(q, [q, p])", k, q, qp, 2, b);  // f(q,q), f(q,p)
    if (std::fabs(a[0] - 1.0) > tol)
      contract("identity", k,
               "f(p, p) = " + format_number(a[0]) + " for p = " + pair_id(p) + " " +
                   format_pair(p.view) + ", expected 1");
    if (std::fabs(b[0] - 1.0) > tol)
      contract("identity", k,
               "f(p, p) = " + format_number(b[0]) + " for p = " + pair_id(q) + " " +
                   format_pair(q.view) + ", expected 1");
    if (std::fabs(a[1] - b[1]) > tol)
      contract("symmetry", k,
               "f(" + pair_id(p) + ", " + pair_id(q) + ") = " + format_number(a[1]) + " but f(" +
                   pair_id(q) + ", " + pair_id(p) + ") = " + format_number(b[1]));
    eval("f(p, [p, q]) again", k, p, pq, 2, c);
    if (std::memcmp(a, c, sizeof a) != 0)
      contract("determinism", k,
               "the same call f(" + pair_id(p) + ", [" + pair_id(p) + ", " + pair_id(q) +
                   "]) gave " + format_number(a[0]) + ", " + format_number(a[1]) + " and then " +
                   format_number(c[0]) + ", " + format_number(c[1]));
    eval("f(p, [q, p])", k, p, qp, 2, d);
    if (std::fabs(d[0] - a[1]) > tol || std::fabs(d[1] - a[0]) > tol)
      contract("determinism", k,
               "f(" + pair_id(p) + ", ...) depends on the batch order: [" + pair_id(p) + ", " +
                   pair_id(q) + "] gave " + format_number(a[0]) + ", " + format_number(a[1]) +
                   ", the reversed batch " + format_number(d[1]) + ", " + format_number(d[0]));
  }
}

}  // namespace xsq
