// The plugin loader: host services, dlopen and the entry call, descriptor validation, the files a
// scan opens and the search path (see loader.hpp).
#include "loader.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <system_error>

#include "probe.hpp"

#ifndef XSQ_INSTALL_PLUGIN_DIR
#define XSQ_INSTALL_PLUGIN_DIR "/usr/local/lib/xsq/plugins"
#endif

namespace fs = std::filesystem;

namespace xsq::plugins {

// ---------------------------------------------------------------------------------------------
// Host services handed to plugins. The message of a failing plugin call is kept per thread.

namespace {

thread_local std::string plugin_error_message;

void host_set_error(const char* message) {
  try {
    plugin_error_message = message != nullptr ? message : "";
  } catch (...) {
    // Out of memory while copying the message: the call still fails, without a message.
  }
}

const xsq_plugin_host kHost = {XSQ_PLUGIN_ABI_VERSION, sizeof(xsq_plugin_host), &host_set_error};

}  // namespace

void clear_plugin_error() {
  plugin_error_message.clear();
}

std::string take_plugin_error() {
  std::string m = std::move(plugin_error_message);
  plugin_error_message.clear();
  if (m.empty()) return "the plugin gave no reason";
  return m;
}

// ---------------------------------------------------------------------------------------------
// Loading and validation.

Library::~Library() {
  if (handle != nullptr) dlclose(handle);
}

namespace {

constexpr uint32_t kMaxDescriptors = 256;
constexpr size_t kMaxNameLength = 64;
constexpr size_t kMaxTextLength = 4096;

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

// Loading and the calls of plugin entries are serialised across the process: two registries may
// load the same library (one dlopen handle) at once, and a plugin keeps the host table in a static
// (xsq/plugin.h promises that the entry is never called from two threads at once).
std::mutex& entry_mutex() {
  static std::mutex m;
  return m;
}

// The Library of the shared object at `path`: the one already loaded in this process (by any
// registry), or a new one whose entry is called here, once. The caller holds entry_mutex().
// A library whose entry has run stays loaded until the process exits: it is never dlclose'd, so
// its entry runs once per process and its static state (the host table) is written exactly once,
// before any instance exists, whatever registries come and go on other threads. (Closing it when
// its last registry went away let a later load call the entry again, writing the host table with
// no ordering against another thread's last reads of it: a race ThreadSanitizer reported.)
std::shared_ptr<Library> open_shared(const std::string& path) {
  static std::map<void*, std::shared_ptr<Library>> loaded;
  // A file this process has not loaded yet is first loaded and exercised by the out-of-process
  // probe (probe.hpp): one that would crash, abort, exit or hang is refused before the host maps
  // it.
  if (void* already = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NOLOAD)) {
    dlclose(already);
  } else {
    probe_before_load(path);
  }
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* err = dlerror();
    std::string why = err != nullptr ? err : "unknown dlopen error";
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  "not loadable: " + strip_prefix(why, path + ": "));
  }
  const auto known = loaded.find(handle);
  if (known != loaded.end()) {
    dlclose(handle);  // the Library holds its own reference
    return known->second;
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
    // A descriptor pointer into unmapped memory is refused before it is read (without the probe,
    // or for a plugin whose entry answers differently in the host, it would fault here).
    if (!is_mapped(d, 2 * sizeof(uint32_t)) || !is_mapped(d, d->struct_size))
      throw Refusal(ErrorCode::PluginContract, path,
                    XSQ_PLUGIN_ENTRY_SYMBOL " returned a descriptor pointer (index " +
                        std::to_string(index) + ") that points into no mapped memory");
    library->descriptors.push_back(d);
  }
  loaded[handle] = library;
  return library;
}

}  // namespace

std::vector<std::shared_ptr<const Entry>> open_library(const std::string& path,
                                                       const FindLoaded& find_loaded) {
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
    for (const char* text : {d->name, d->description, d->version})
      if (text != nullptr && !is_mapped(text, 1))
        throw Refusal(ErrorCode::PluginContract, path,
                      which + " has a name, description or version pointer into no mapped memory");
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
    // Whole members only: those of the newest layout the plugin's struct_size covers (the rest
    // stay NULL, even when struct_size ends inside one).
    const size_t copied = d->struct_size >= XSQ_SIMILARITY_PLUGIN_SIZE_1_1
                              ? XSQ_SIMILARITY_PLUGIN_SIZE_1_1
                              : XSQ_SIMILARITY_PLUGIN_SIZE_1_0;
    std::memcpy(&e->desc, d, copied);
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
    if (const Entry* first = find_loaded(name))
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

// ---------------------------------------------------------------------------------------------
// Discovery on the file system.

std::string size_limit_text(int64_t size) {
  return std::to_string(size) + " bytes, over the " + std::to_string(kMaxPluginFileSize) +
         "-byte limit of a plugin file (not a plugin; refused unread)";
}

void check_permissions(const std::string& path) {
  struct stat file;
  if (::stat(path.c_str(), &file) != 0) return;  // reported by the load itself
  if (file.st_mode & S_IWOTH)
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  "refused: the file is writable by every user (anyone could replace the code "
                  "this process would run; chmod o-w it)");
  const auto trusted = [](uid_t uid) { return uid == 0 || uid == ::geteuid(); };
  // From the file's folder up to /: each folder, and the entry in it that the path goes through.
  fs::path entry(path);
  uid_t entry_uid = file.st_uid;
  for (fs::path dir = entry.parent_path();; dir = dir.parent_path()) {
    struct stat folder;
    if (::stat(dir.c_str(), &folder) != 0) return;
    if (folder.st_mode & S_IWOTH) {
      const bool own = dir == fs::path(path).parent_path();
      const bool sticky = (folder.st_mode & S_ISVTX) != 0;
      const bool folder_trusted = trusted(folder.st_uid);
      const bool entry_trusted = trusted(entry_uid);
      if (!sticky || !folder_trusted || !entry_trusted) {
        std::string why;
        if (own)
          why = std::string("refused: its folder ") + dir.string() + " is writable by every user" +
                (!sticky           ? ""
                 : !folder_trusted ? " and belongs to another user"
                                   : " and the file belongs to another user") +
                " (anyone could put code there for this process to run)";
        else
          why = "refused: its parent folder " + dir.string() + " is writable by every user" +
                (!sticky           ? ""
                 : !folder_trusted ? " and belongs to another user"
                                   : " and " + entry.string() + " belongs to another user") +
                " (anyone could rename " + entry.string() +
                " away and put a folder of other code in its place)";
        throw Refusal(ErrorCode::PluginNotLoadable, path, why);
      }
    }
    if (dir == dir.parent_path()) break;  // the root
    entry = dir;
    entry_uid = folder.st_uid;
  }
}

std::string canonical_file(const std::string& path) {
  if (path.empty()) throw Refusal(ErrorCode::PluginNotLoadable, "\"\"", "empty path");
  std::error_code ec;
  fs::path p = fs::canonical(fs::path(path), ec);
  if (ec) throw Refusal(ErrorCode::PluginNotLoadable, path, "cannot open: " + ec.message());
  if (!fs::is_regular_file(p, ec))
    throw Refusal(ErrorCode::PluginNotLoadable, p.string(), "not a regular file");
  struct stat st;
  if (::stat(p.c_str(), &st) == 0 && static_cast<uint64_t>(st.st_size) > kMaxPluginFileSize)
    throw Refusal(ErrorCode::PluginNotLoadable, p.string(), size_limit_text(st.st_size));
  check_permissions(p.string());
  return p.string();
}

namespace {

bool is_plugin_file_name(const std::string& name) {
  const std::string prefix = "libxsq_", suffix = ".so";
  return name.size() > prefix.size() + suffix.size() &&
         name.compare(0, prefix.size(), prefix) == 0 &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

// The folder of the file holding this code: libxsq.so, or the executable when the core is linked
// statically.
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

std::vector<std::string> plugin_files(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return {};
  std::vector<std::string> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!is_plugin_file_name(name)) continue;
    std::error_code fec;
    if (!fs::is_regular_file(it->path(), fec)) continue;
    files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::string> search_path() {
  std::vector<std::string> candidates;
  // secure_getenv: like ld.so with LD_LIBRARY_PATH, a privileged (setuid) program ignores it.
  if (const char* env = secure_getenv("XSQ_PLUGIN_PATH")) {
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

}  // namespace xsq::plugins
