// The probe verdicts kept across processes (see probe_cache.hpp).
//
// The file, text in UTF-8 or whatever bytes the paths hold:
//
//   xsq-probe-cache 1
//   HOST \t PATH \t SIZE \t MTIME_NS \t HASH \t ok|refused \t REASON      (one line per entry)
//   end \t COUNT \t CHECK
//
// HASH and CHECK are 16 hexadecimal digits; CHECK is FNV-1a 64 of every byte before the end line,
// so a truncated or altered file is recognised as such and ignored. In HOST, PATH and REASON a
// backslash, tab, newline or carriage return is written \\, \t, \n or \r.
#include "probe_cache.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "xsq/core/hash.hpp"
#include "xsq/plugin.h"

#ifndef XSQ_CORE_VERSION
#define XSQ_CORE_VERSION "unknown"
#endif

namespace fs = std::filesystem;

namespace xsq::plugins {

namespace {

constexpr const char* kHeader = "xsq-probe-cache 1\n";
constexpr size_t kMaxFileSize = size_t{16} << 20;  // a larger file is not ours: ignored
constexpr size_t kMaxEntries = 4096;               // beyond, the oldest keys are dropped
constexpr int kLockAttempts = 200;                 // 10 ms apart: 2 s, then no write

struct Record {
  int64_t size = 0;
  int64_t mtime_ns = 0;
  uint64_t hash = 0;
  ProbeVerdict verdict;
};

// (host, canonical path) -> the identity the file had when probed, and the verdict.
using Entries = std::map<std::pair<std::string, std::string>, Record>;

std::string env_text(const char* name) {
  const char* v = secure_getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

int64_t mtime_ns_of(const struct stat& st) {
  return static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

std::string hex16(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '\\':
        out += "\\\\";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::optional<std::string> unescape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\') {
      out += s[i];
      continue;
    }
    if (++i == s.size()) return std::nullopt;
    switch (s[i]) {
      case '\\':
        out += '\\';
        break;
      case 't':
        out += '\t';
        break;
      case 'n':
        out += '\n';
        break;
      case 'r':
        out += '\r';
        break;
      default:
        return std::nullopt;
    }
  }
  return out;
}

std::optional<int64_t> parse_i64(const std::string& s) {
  if (s.empty() || s.size() > 20) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return std::nullopt;
  return static_cast<int64_t>(v);
}

std::optional<uint64_t> parse_hex16(const std::string& s) {
  if (s.size() != 16) return std::nullopt;
  uint64_t v = 0;
  for (const char c : s) {
    v <<= 4;
    if (c >= '0' && c <= '9')
      v |= static_cast<uint64_t>(c - '0');
    else if (c >= 'a' && c <= 'f')
      v |= static_cast<uint64_t>(c - 'a' + 10);
    else
      return std::nullopt;
  }
  return v;
}

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  for (;;) {
    const size_t tab = line.find('\t', start);
    fields.push_back(
        line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
    if (tab == std::string::npos) break;
    start = tab + 1;
  }
  return fields;
}

// The entries of a file's text, or nothing when it is not a whole cache file of this format.
std::optional<Entries> parse(const std::string& text) {
  const size_t header = std::string(kHeader).size();
  if (text.compare(0, header, kHeader) != 0 || text.empty() || text.back() != '\n')
    return std::nullopt;
  const size_t last = text.rfind('\n', text.size() - 2);  // the newline before the end line
  if (last == std::string::npos || last + 1 < header) return std::nullopt;
  const auto end = split_tabs(text.substr(last + 1, text.size() - last - 2));
  if (end.size() != 3 || end[0] != "end") return std::nullopt;
  const auto count = parse_i64(end[1]);
  const auto check = parse_hex16(end[2]);
  if (!count || !check || fnv1a64(text.substr(0, last + 1)) != *check) return std::nullopt;
  Entries entries;
  int64_t lines = 0;
  for (size_t pos = header; pos < last + 1;) {
    const size_t nl = text.find('\n', pos);
    const auto f = split_tabs(text.substr(pos, nl - pos));
    pos = nl + 1;
    ++lines;
    if (f.size() != 7) return std::nullopt;
    auto host = unescape(f[0]), path = unescape(f[1]), reason = unescape(f[6]);
    const auto size = parse_i64(f[2]), mtime = parse_i64(f[3]);
    const auto hash = parse_hex16(f[4]);
    if (!host || !path || !reason || !size || !mtime || !hash) return std::nullopt;
    Record r{*size, *mtime, *hash, {}};
    if (f[5] == "refused")
      r.verdict.refusal = std::move(*reason);
    else if (f[5] != "ok" || !reason->empty())
      return std::nullopt;
    entries[{std::move(*host), std::move(*path)}] = std::move(r);
  }
  if (lines != *count) return std::nullopt;
  return entries;
}

std::string serialise(const Entries& entries) {
  std::string text = kHeader;
  for (const auto& [key, r] : entries) {
    text += escape(key.first) + '\t' + escape(key.second) + '\t' + std::to_string(r.size) + '\t' +
            std::to_string(r.mtime_ns) + '\t' + hex16(r.hash) + '\t' +
            (r.verdict.refusal ? "refused\t" + escape(*r.verdict.refusal) : std::string("ok\t")) +
            '\n';
  }
  const uint64_t check = fnv1a64(text);
  text += "end\t" + std::to_string(entries.size()) + '\t' + hex16(check) + '\n';
  return text;
}

// The entries of the cache file, parsed once per version of the file (a writer replaces it, so a
// new version is a new inode): empty when the file is missing or unusable.
Entries read_entries(const std::string& file) {
  static std::mutex mutex;
  static struct {
    std::string file;
    dev_t dev = 0;
    ino_t ino = 0;
    off_t size = -1;
    int64_t mtime_ns = 0;
    Entries entries;
  } memo;
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return {};
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size < 0 ||
      static_cast<size_t>(st.st_size) > kMaxFileSize) {
    ::close(fd);
    return {};
  }
  std::lock_guard<std::mutex> lock(mutex);
  if (memo.file == file && memo.dev == st.st_dev && memo.ino == st.st_ino &&
      memo.size == st.st_size && memo.mtime_ns == mtime_ns_of(st)) {
    ::close(fd);
    return memo.entries;
  }
  std::string text(static_cast<size_t>(st.st_size), '\0');
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  ::close(fd);
  if (got != text.size()) return {};
  Entries entries = parse(text).value_or(Entries{});
  memo.file = file;
  memo.dev = st.st_dev;
  memo.ino = st.st_ino;
  memo.size = st.st_size;
  memo.mtime_ns = mtime_ns_of(st);
  memo.entries = entries;
  return entries;
}

// mkdir -p with mode 0700 (the XDG base directory specification's mode for folders it creates).
bool make_folders(const fs::path& folder) {
  fs::path prefix;
  for (const auto& part : folder) {
    prefix /= part;
    if (::mkdir(prefix.c_str(), 0700) != 0 && errno != EEXIST) return false;
  }
  struct stat st;
  return ::stat(folder.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// A file descriptor closed when it goes out of scope.
struct Descriptor {
  explicit Descriptor(int f) : fd(f) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
  int fd;
};

bool write_all(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

// Whether the file at `path` still has the identity an entry recorded.
bool unchanged(const std::string& path, const Record& r) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && st.st_size == r.size && mtime_ns_of(st) == r.mtime_ns;
}

}  // namespace

std::string probe_cache_file() {
  const std::string choice = env_text("XSQ_PLUGIN_CACHE");
  if (choice == "off" || choice == "0") return std::string();
  if (!choice.empty()) return choice;
  std::string base = env_text("XDG_CACHE_HOME");
  if (base.empty() || base[0] != '/') {
    const std::string home = env_text("HOME");
    if (home.empty() || home[0] != '/') return std::string();
    base = home + "/.cache";
  }
  return base + "/xsq/probe-cache-v1";
}

std::string probe_cache_host(const std::string& probe_program) {
  struct stat st;
  std::string probe = probe_program;
  if (::stat(probe_program.c_str(), &st) == 0)
    probe += ' ' + std::to_string(st.st_size) + ' ' + std::to_string(mtime_ns_of(st));
  return "libxsq " XSQ_CORE_VERSION " plugin-abi " + hex16(XSQ_PLUGIN_ABI_VERSION) + " probe " +
         probe;
}

std::optional<ProbeVerdict> probe_cache_lookup(const std::string& cache_file,
                                               const std::string& host, const ProbedFile& file) {
  if (cache_file.empty()) return std::nullopt;
  try {
    const Entries entries = read_entries(cache_file);
    const auto it = entries.find({host, file.path});
    if (it == entries.end()) return std::nullopt;
    const Record& r = it->second;
    if (r.size != file.size || r.mtime_ns != file.mtime_ns || r.hash != file.hash)
      return std::nullopt;
    return r.verdict;
  } catch (const std::exception&) {  // out of memory: no cache, the probe runs
    return std::nullopt;
  }
}

namespace {

bool store(const std::string& cache_file, const std::string& host, const ProbedFile& file,
           const ProbeVerdict& verdict) {
  const fs::path target(cache_file);
  if (target.has_parent_path() && !make_folders(target.parent_path())) return false;
  // Writers take turns (the lock file is never replaced, so all of them lock the same inode);
  // readers take no lock: they read whichever whole version of the file rename() left.
  const std::string lock_path = cache_file + ".lock";
  const Descriptor lock(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOCTTY, 0600));
  if (lock.fd < 0) return false;
  bool locked = false;
  for (int attempt = 0; attempt < kLockAttempts; ++attempt) {
    if (::flock(lock.fd, LOCK_EX | LOCK_NB) == 0) {
      locked = true;
      break;
    }
    if (errno != EWOULDBLOCK && errno != EINTR) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!locked) return false;
  Entries entries = read_entries(cache_file);
  for (auto it = entries.begin(); it != entries.end();) {
    if (!unchanged(it->first.second, it->second))
      it = entries.erase(it);
    else
      ++it;
  }
  for (auto it = entries.begin(); entries.size() >= kMaxEntries && it != entries.end();)
    it = entries.erase(it);
  entries[{host, file.path}] = Record{file.size, file.mtime_ns, file.hash, verdict};
  const std::string text = serialise(entries);
  std::string temp = cache_file + ".tmp.XXXXXX";
  const int fd = ::mkostemp(temp.data(), O_CLOEXEC);
  bool written = false;
  if (fd >= 0) {
    written = write_all(fd, text);
    written = ::close(fd) == 0 && written;
    written = written && ::rename(temp.c_str(), cache_file.c_str()) == 0;
    if (!written) ::unlink(temp.c_str());
  }
  return written;  // closing the lock file releases the lock
}

}  // namespace

bool probe_cache_store(const std::string& cache_file, const std::string& host,
                       const ProbedFile& file, const ProbeVerdict& verdict) {
  if (cache_file.empty()) return false;
  try {
    return store(cache_file, host, file, verdict);
  } catch (const std::exception&) {  // out of memory: not written (the lock file is closed)
    return false;
  }
}

}  // namespace xsq::plugins
