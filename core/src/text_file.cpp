#include "xsq/core/text_file.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Closes the descriptor on every path out.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

namespace testing_only {

namespace {
std::atomic<long> g_fault_at{-1};  // -1: not yet read from XSQ_FAULT_INJECT
std::atomic<long> g_fault_points{0};

long fault_at() {
  long at = g_fault_at.load();
  if (at < 0) {
    const char* v = std::getenv("XSQ_FAULT_INJECT");
    at = v != nullptr ? std::max(0L, std::strtol(v, nullptr, 10)) : 0;
    long unset = -1;
    if (!g_fault_at.compare_exchange_strong(unset, at)) at = g_fault_at.load();
  }
  return at;
}
}  // namespace

void set_io_fault(long n) {
  g_fault_at = std::max(0L, n);
  g_fault_points = 0;
}

long io_fault_points() {
  return g_fault_points.load();
}

bool io_fault() {
  const long at = fault_at();
  if (at <= 0) return false;
  if (++g_fault_points != at) return false;
  errno = EIO;
  return true;
}

void alloc_fault() {
  if (io_fault()) throw std::bad_alloc();
}

}  // namespace testing_only

std::string describe_char(unsigned char ch) {
  char buf[64];
  if (ch >= 0x20 && ch < 0x7f) {
    std::snprintf(buf, sizeof buf, "'%c'", static_cast<char>(ch));
  } else {
    std::snprintf(buf, sizeof buf, "with code %u (0x%02X)", static_cast<unsigned>(ch),
                  static_cast<unsigned>(ch));
  }
  return buf;
}

std::string byte_size_text(size_t bytes) {
  if (bytes % (size_t{1} << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

std::string read_text_file(const std::string& path, size_t max_bytes, const std::string& what) {
  const std::string name = what + " '" + path + "'";
  const auto io = [&](const char* verb, const std::string& why) {
    fail(ErrorCode::Io, std::string(verb) + " " + name + ": " + why);
  };
  // stat() first: it does not open, so a FIFO cannot block it.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) io("cannot open", std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    io("cannot open", std::string("it is ") + kind_of(st.st_mode) + ", not a regular file");
  // O_NONBLOCK: should the path have become a FIFO since, opening it does not wait for a writer.
  Fd f{::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) io("cannot open", std::strerror(errno));
  if (::fstat(f.fd, &st) != 0) io("cannot read", std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    io("cannot open", std::string("it is ") + kind_of(st.st_mode) + ", not a regular file");
  const auto too_big = [&](const std::string& size) {
    fail(ErrorCode::Parse, path + ": " + size + " is more than the " + what + " size cap of " +
                               byte_size_text(max_bytes));
  };
  if (static_cast<unsigned long long>(st.st_size) > max_bytes)
    too_big(std::to_string(static_cast<long long>(st.st_size)) + " bytes");
  std::string text;
  text.resize(static_cast<size_t>(st.st_size));
  size_t have = 0;
  // Read to the end, not to the size of fstat: the file may grow (or be a /proc file of size 0),
  // but never past the cap.
  while (true) {
    if (have == text.size()) {
      if (text.size() > max_bytes) too_big("more than " + std::to_string(max_bytes) + " bytes");
      text.resize(std::min(max_bytes + 1, std::max<size_t>(4096, text.size() * 2)));
    }
    const ssize_t n = ::read(f.fd, &text[have], text.size() - have);
    if (n < 0) {
      if (errno == EINTR) continue;
      io("cannot read", std::strerror(errno));
    }
    if (n == 0) break;
    have += static_cast<size_t>(n);
  }
  if (have > max_bytes) too_big("more than " + std::to_string(max_bytes) + " bytes");
  text.resize(have);
  return text;
}

namespace {

// Removes the files "<prefix><pid>" in `dir` whose process is gone (a kill during a write).
void remove_stale_temporaries(const std::string& dir, const std::string& prefix) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return;
  std::vector<std::string> stale;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string tail = name.substr(prefix.size());
    if (tail.empty() || tail.size() > 10 ||
        tail.find_first_not_of("0123456789") != std::string::npos)
      continue;
    const long pid = std::strtol(tail.c_str(), nullptr, 10);
    if (pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) stale.push_back(name);
  }
  ::closedir(d);
  for (const std::string& name : stale) ::unlink((dir + "/" + name).c_str());
}

}  // namespace

void check_replaceable(const std::string& path, const std::string& what) {
  struct stat st {};
  // lstat: a symbolic link is itself what a rename would replace.
  if (::lstat(path.c_str(), &st) != 0 || S_ISREG(st.st_mode)) return;
  const std::string label = what.empty() ? std::string() : what + " ";
  if (S_ISLNK(st.st_mode))
    fail(ErrorCode::Io, "cannot write " + label + "'" + path +
                            "': it is a symbolic link; saving replaces the link, not its target: "
                            "give the target's path");
  fail(ErrorCode::Io, "cannot write " + label + "'" + path + "': it is " + kind_of(st.st_mode) +
                          ", not a regular file; only a regular file is replaced");
}

void write_file_atomic(const std::string& path, const std::string& bytes, const std::string& what) {
  const size_t slash = path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::string label = what.empty() ? std::string() : what + " ";
  if (name.empty() || name == "." || name == "..")
    fail(ErrorCode::Io, "cannot write " + label + "'" + path + "': it names a folder, not a file");
  // Before anything is created beside it (a device's folder is /dev), and again before the rename.
  check_replaceable(path, what);
  const std::string prefix = "." + name + ".tmp-";
  // The folder's part of `path` as given, its slash included ("/" for "/a": not "//.a.tmp-").
  const std::string tmp = (slash == std::string::npos ? std::string() : path.substr(0, slash + 1)) +
                          prefix + std::to_string(::getpid());
  remove_stale_temporaries(dir, prefix);
  const auto failed = [&](const std::string& file, const std::string& step, int err, bool made) {
    if (made) ::unlink(tmp.c_str());
    fail(ErrorCode::Io, "cannot write " + label + "'" + file + "': " + step +
                            (step.empty() ? "" : ": ") + std::strerror(err));
  };
  using testing_only::io_fault;
  testing_only::alloc_fault();
  ::unlink(tmp.c_str());  // a leftover of a dead process that had our pid
  Fd f{io_fault()
           ? -1
           : ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644)};
  if (f.fd < 0) failed(tmp, "", errno, false);
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = io_fault() ? -1 : ::write(f.fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) failed(tmp, "", n < 0 ? errno : EIO, true);
    done += static_cast<size_t>(n);
  }
  if (io_fault() || ::fsync(f.fd) != 0) failed(tmp, "fsync", errno, true);
  const int fd = f.fd;
  f.fd = -1;
  if (io_fault()) {
    ::close(fd);
    errno = EIO;
    failed(tmp, "", errno, true);
  }
  if (::close(fd) != 0) failed(tmp, "", errno, true);
  try {
    check_replaceable(path, what);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (io_fault() || ::rename(tmp.c_str(), path.c_str()) != 0)
    failed(path, "cannot rename '" + tmp + "' to it", errno, true);
  // The rename is durable once the folder is: fsync it.
  Fd d{io_fault() ? -1 : ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)};
  if (d.fd < 0 || io_fault() || ::fsync(d.fd) != 0)
    failed(path, "fsync of its folder '" + dir + "'", errno, false);
}

}  // namespace xsq
