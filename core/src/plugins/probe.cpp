// The out-of-process plugin probe (see probe.hpp).
#include "probe.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "loader.hpp"
#include "probe_cache.hpp"
#include "xsq/core/hash.hpp"

extern char** environ;

#ifndef XSQ_INSTALL_PROBE
#define XSQ_INSTALL_PROBE "/usr/local/lib/xsq/xsq-plugin-probe"
#endif

namespace fs = std::filesystem;

namespace xsq::plugins {

namespace {

constexpr const char* kProbeName = "xsq-plugin-probe";
constexpr size_t kKeptOutput = 2048;
constexpr double kDefaultTimeout = 10.0;  // seconds (XSQ_PLUGIN_PROBE_TIMEOUT)
constexpr double kMaxTimeout = 3600.0;

std::string env_text(const char* name) {
  const char* v = secure_getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

bool executable(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
}

std::vector<std::string> probe_candidates() {
  std::vector<std::string> out;
  const std::string dir = core_binary_dir();
  if (!dir.empty()) {
    out.push_back(dir + "/xsq/" + kProbeName);         // beside libxsq.so: lib/xsq/
    out.push_back(dir + "/../lib/xsq/" + kProbeName);  // beside a program in bin/
  }
  out.push_back(XSQ_INSTALL_PROBE);
  return out;
}

// FNV-1a, 64 bits, over the bytes of the open file `fd` from its start: with size and mtime, the
// cache key of a probe result. At most kMaxPluginFileSize bytes are read (canonical_file refused
// larger files).
std::optional<uint64_t> content_hash(int fd) {
  Fnv1a64 h;
  char buf[65536];
  uint64_t total = 0;
  for (off_t at = 0; total <= kMaxPluginFileSize;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return std::nullopt;
    if (n == 0) break;
    h.update(buf, static_cast<size_t>(n));
    at += n;
    total += static_cast<uint64_t>(n);
  }
  return h.value();
}

// A file descriptor closed when it goes out of scope.
struct Fd {
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
  int fd;
};

std::string signal_text(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  const char* desc = strsignal(sig);
  std::string s = "signal " + std::to_string(sig);
  if (abbrev != nullptr)
    s += std::string(" (SIG") + abbrev + (desc ? std::string(", ") + desc : "") + ")";
  return s;
}

// The last lines the probe printed, for the message (a plugin's abort message, a sanitizer's).
std::string tail_of(const std::string& out) {
  std::string t = out.size() > kKeptOutput ? out.substr(out.size() - kKeptOutput) : out;
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  const auto nl = t.rfind('\n');
  if (nl != std::string::npos) t = t.substr(nl + 1);
  return t;
}

// What one run of the probe said, and whether it says it of the file alone (a verdict another
// process may reuse) or of this moment too (the probe could not start, took too long, was killed).
struct ProbeRun {
  ProbeVerdict verdict;
  bool lasting = true;
};

ProbeRun refused(std::string why, bool lasting = true) {
  return ProbeRun{ProbeVerdict{std::move(why)}, lasting};
}

// The seconds a probe may take: XSQ_PLUGIN_PROBE_TIMEOUT, a decimal number in (0, 3600] (10 when
// unset or empty). Anything else throws Error(InvalidArgument) naming the variable and its value:
// a typo must not silently give the default.
double probe_timeout() {
  const std::string t = env_text("XSQ_PLUGIN_PROBE_TIMEOUT");
  if (t.empty()) return kDefaultTimeout;
  // Digits with at most one '.': no sign, exponent, "inf", hexadecimal or spaces around.
  const bool plain = t.find_first_not_of("0123456789.") == std::string::npos &&
                     std::count(t.begin(), t.end(), '.') <= 1 && t != ".";
  double v = 0.0, scale = 1.0;  // read here, not by strtod: the same whatever the locale
  bool fraction = false;
  for (const char c : plain ? t : std::string()) {
    if (c == '.') {
      fraction = true;
    } else if (fraction) {
      scale /= 10;
      v += (c - '0') * scale;
    } else {
      v = v * 10 + (c - '0');
    }
  }
  if (!(v > 0 && v <= kMaxTimeout))
    throw Error(ErrorCode::InvalidArgument,
                "XSQ_PLUGIN_PROBE_TIMEOUT='" + t +
                    "' is not a number of seconds in (0, 3600] (a decimal such as 10 or 2.5; "
                    "unset, the default is 10)");
  return v;
}

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

// A descriptor that reports the exit of the child `pid` as readable (Linux 5.3), or -1: then its
// exit is checked every few milliseconds.
int open_pidfd(pid_t pid) {
#ifdef SYS_pidfd_open
  const long fd = ::syscall(SYS_pidfd_open, pid, 0);
  if (fd >= 0) {
    ::fcntl(static_cast<int>(fd), F_SETFD, FD_CLOEXEC);
    return static_cast<int>(fd);
  }
#else
  (void)pid;
#endif
  return -1;
}

// Whether the child `pid` has ended, without collecting it: until waitpid, it stays a zombie, so
// neither its id nor that of its process group can be given to another process.
bool has_ended(pid_t pid) {
  siginfo_t info;
  std::memset(&info, 0, sizeof info);
  for (;;) {
    if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0)
      return info.si_pid == pid;
    if (errno != EINTR) return true;  // not our child any more: nothing to wait for
  }
}

}  // namespace

std::string read_text_or_empty(int fd) {
  std::string text;
  char buf[1024];
  for (;;) {
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) return std::string();  // ESRCH for a /proc file whose process has ended
    if (got == 0) return text;
    text.append(buf, static_cast<size_t>(got));
  }
}

namespace {

// The text of a /proc/<pid>/stat file (a few hundred bytes), or "" when the process has gone.
std::string read_proc_stat(const std::string& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return std::string();
  std::string text = read_text_or_empty(fd);
  ::close(fd);
  return text;
}

// The processes of process group `pgid` other than `leader` that have not ended (zombies are not
// counted), from /proc.
size_t others_in_group(pid_t pgid, pid_t leader) {
  size_t n = 0;
  std::error_code ec;
  for (fs::directory_iterator it("/proc", ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    if (std::to_string(leader) == name) continue;
    // Read with read(2), not a stream: a process that ends between open and read makes read
    // fail with ESRCH, which libstdc++'s filebuf turns into an exception. It is simply skipped.
    const std::string stat = read_proc_stat("/proc/" + name + "/stat");
    const auto paren = stat.rfind(')');  // the command name before it may hold anything
    if (paren == std::string::npos) continue;
    char state = 0;
    long ppid = 0, pgrp = 0;
    if (std::sscanf(stat.c_str() + paren + 1, " %c %ld %ld", &state, &ppid, &pgrp) != 3) continue;
    if (pgrp == static_cast<long>(pgid) && state != 'Z' && state != 'X') ++n;
  }
  return n;
}

// Runs the probe on `path`, in a process group of its own (its id is the probe's pid): whatever
// the plugin starts there is ended with it, and the probe's end is seen when it happens, not when
// its output pipe closes (a process the plugin forked may hold that open).
ProbeRun run_probe(const std::string& program, const std::string& path, double timeout_s) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    return refused(std::string("cannot probe: pipe: ") + std::strerror(errno), false);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);  // a new group, whose id is the probe's pid
  std::string arg0 = program, arg1 = path;
  char* argv[] = {arg0.data(), arg1.data(), nullptr};
  // The probe's environment: this one, except that a sanitizer runtime in the probe (a sanitizer
  // build of libxsq) must let a crash be the crash it is (a signal, not its own report and exit
  // status 1) and must not turn a plugin's exit() into a leak report.
  std::vector<std::string> env_strings;
  std::string asan = "ASAN_OPTIONS=", tsan = "TSAN_OPTIONS=";
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry(*e);
    if (entry.rfind(asan, 0) == 0)
      asan = entry + ":";
    else if (entry.rfind(tsan, 0) == 0)
      tsan = entry + ":";
    else
      env_strings.push_back(entry);
  }
  env_strings.push_back(asan + "handle_segv=0:handle_sigbus=0:handle_abort=0:detect_leaks=0");
  env_strings.push_back(tsan + "handle_segv=0:handle_sigbus=0:handle_abort=0");
  std::vector<char*> envp;
  envp.reserve(env_strings.size() + 1);
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, &attr, argv, envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    return refused("cannot run the plugin probe " + program + ": " + std::strerror(rc), false);
  }
  const int pidfd = open_pidfd(pid);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::string output;
  const auto keep = [&output](const char* buf, ssize_t n) {
    output.append(buf, static_cast<size_t>(n));
    if (output.size() > 4 * kKeptOutput) output.erase(0, output.size() - 2 * kKeptOutput);
  };
  bool ended = false, eof = false, timed_out = false;
  // Until the probe ends (or the deadline): its output is read as it comes, and its end is seen
  // on the pidfd (or, without one, by a look every 10 ms), whether or not the pipe is still open.
  for (;;) {
    if (has_ended(pid)) {
      ended = true;
      break;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    struct pollfd pfd[2];
    nfds_t n = 0;
    if (!eof) pfd[n++] = {fds[0], POLLIN, 0};
    if (pidfd >= 0) pfd[n++] = {pidfd, POLLIN, 0};
    const int wait_ms = static_cast<int>(pidfd >= 0 ? left : std::min<long long>(left, 10));
    const int pr = ::poll(pfd, n, wait_ms);
    if (pr < 0 && errno != EINTR) {
      timed_out = true;  // cannot watch it: treated as a probe that does not finish
      break;
    }
    if (pr > 0 && !eof && (pfd[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      char buf[4096];
      const ssize_t got = ::read(fds[0], buf, sizeof buf);
      if (got > 0)
        keep(buf, got);
      else if (got == 0 || errno != EINTR)
        eof = true;  // the probe (and whatever it started) closed its output
    }
  }
  // What the probe wrote before it ended is in the pipe: read what is there without waiting.
  for (int reads = 0; ended && !eof && reads < 64; ++reads) {
    struct pollfd pfd = {fds[0], POLLIN, 0};
    if (::poll(&pfd, 1, 0) <= 0) break;  // nothing more now, and the pipe still open
    char buf[4096];
    const ssize_t got = ::read(fds[0], buf, sizeof buf);
    if (got > 0) {
      keep(buf, got);
    } else if (got == 0 || errno != EINTR) {
      eof = true;
    }
  }
  // What the plugin left running, then the end of the whole group: the probe (if it still runs)
  // and everything it started. The probe is not collected yet, so the group's id is still ours.
  const size_t left_behind = ended ? others_in_group(pid, pid) : 0;
  const bool pipe_held = ended && !eof;
  ::kill(-pid, SIGKILL);
  ::close(fds[0]);
  if (pidfd >= 0) ::close(pidfd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string said = tail_of(output);
  const std::string suffix = said.empty() ? std::string() : "; it printed: " + said;
  if (timed_out)
    return refused("loading it did not finish within " + seconds_text(timeout_s) +
                       " s in the plugin probe (killed, with all it started; "
                       "XSQ_PLUGIN_PROBE_TIMEOUT sets the limit)" +
                       suffix,
                   false);
  // A plugin that leaves processes behind (it forked in a call): refused, whatever else it did.
  std::string left_text;
  if (left_behind > 0 || pipe_held) {
    if (left_behind > 0)
      left_text = std::to_string(left_behind) + " process(es) running" +
                  (pipe_held ? ", holding the probe's output open" : "") +
                  " (ended: a plugin may not leave processes behind)";
    else
      left_text =
          "a process holding the probe's output open, outside the probe's process group (not "
          "ended; a plugin may not leave processes behind)";
  }
  if (WIFSIGNALED(status))
    // SIGKILL comes from outside (the OOM killer, a user): not a verdict on the file.
    return refused(
        "loading or calling it crashed the plugin probe with " + signal_text(WTERMSIG(status)) +
            " (a truncated or corrupt file, or a plugin that faults, aborts or is "
            "killed)" +
            (left_text.empty() ? std::string() : "; the plugin also left " + left_text) + suffix,
        WTERMSIG(status) != SIGKILL || !left_text.empty());
  if (WIFEXITED(status)) {
    const int code = WEXITSTATUS(status);
    const bool finished = output.find("probed ") != std::string::npos;
    if (!left_text.empty()) {
      if (code == 0 && finished)
        return refused("the probe finished, but the plugin left " + left_text);
      return refused("the probe ended with exit status " + std::to_string(code) +
                     ", but the plugin left " + left_text + suffix);
    }
    if (code == 0 && finished) return ProbeRun{};
    if (code == 1 && output.empty()) return ProbeRun{};  // not loadable: the host says why
    return refused("the plugin ended the probe process with exit status " + std::to_string(code) +
                   " before the probe finished (a plugin may not exit)" + suffix);
  }
  return refused(std::string("the plugin probe ended abnormally") + suffix, false);
}

}  // namespace

std::string probe_program() {
  const std::string mode = env_text("XSQ_PLUGIN_PROBE");
  if (mode == "off") return std::string();
  if (!mode.empty()) {
    if (!executable(mode))
      throw Error(ErrorCode::Io, "XSQ_PLUGIN_PROBE='" + mode +
                                     "' is not an executable file (give the path of " + kProbeName +
                                     ", or 'off' to load plugins without a probe)");
    return mode;
  }
  std::string tried;
  for (const auto& c : probe_candidates()) {
    std::error_code ec;
    const fs::path p = fs::weakly_canonical(fs::path(c), ec);
    const std::string s = ec ? c : p.string();
    if (executable(s)) return s;
    tried += (tried.empty() ? "" : ", ") + s;
  }
  throw Error(ErrorCode::Io, std::string("the plugin probe ") + kProbeName +
                                 " was not found (tried " + tried +
                                 "); install it beside libxsq, set XSQ_PLUGIN_PROBE to its path, "
                                 "or XSQ_PLUGIN_PROBE=off to load plugins in the process");
}

void probe_before_load(const std::string& path) {
  std::string program;
  try {
    program = probe_program();
  } catch (const Error& e) {
    throw Refusal(ErrorCode::PluginNotLoadable, path, std::string("not probed: ") + e.what());
  }
  if (program.empty()) return;
  double timeout_s = kDefaultTimeout;
  try {
    timeout_s = probe_timeout();
  } catch (const Error& e) {
    throw Refusal(ErrorCode::PluginNotLoadable, path, std::string("not probed: ") + e.what());
  }
  // The file is opened once: its identity, its first bytes and its hash come from one inode.
  const Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY));
  if (fd.fd < 0)
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  std::string("cannot open: ") + std::strerror(errno));
  struct stat st;
  if (::fstat(fd.fd, &st) != 0)
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  std::string("cannot open: ") + std::strerror(errno));
  if (static_cast<uint64_t>(st.st_size) > kMaxPluginFileSize)  // grown since canonical_file
    throw Refusal(ErrorCode::PluginNotLoadable, path, size_limit_text(st.st_size));
  // A file that does not start like an ELF file is neither hashed nor probed: dlopen reads its
  // header only and refuses it with its own reason ("invalid ELF header", "file too short").
  unsigned char magic[4] = {0, 0, 0, 0};
  ssize_t got = -1;
  do {
    got = ::pread(fd.fd, magic, sizeof magic, 0);
  } while (got < 0 && errno == EINTR);
  if (got != static_cast<ssize_t>(sizeof magic) || std::memcmp(magic,
                                                               "\x7f"
                                                               "ELF",
                                                               4) != 0)
    return;
  const std::optional<uint64_t> hash = content_hash(fd.fd);
  if (!hash)
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  std::string("cannot read: ") + std::strerror(errno));
  ProbedFile file;
  file.path = path;
  file.size = static_cast<int64_t>(st.st_size);
  file.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  file.hash = *hash;
  const std::string key = path + '\n' + std::to_string(file.size) + '\n' +
                          std::to_string(file.mtime_ns) + '\n' + std::to_string(file.hash);
  // First this process's verdicts, then those other processes left in the cache file
  // (probe_cache.hpp), then the probe, whose lasting verdicts go to the file for the next process.
  static std::mutex mutex;
  static std::map<std::string, ProbeVerdict> cache;
  ProbeVerdict verdict;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = cache.find(key);
    if (it != cache.end()) {
      verdict = it->second;
    } else {
      const std::string cache_file = probe_cache_file();
      const std::string host = probe_cache_host(program);
      if (auto kept = probe_cache_lookup(cache_file, host, file)) {
        verdict = std::move(*kept);
        if (verdict.refusal)
          *verdict.refusal += " (the verdict of an earlier probe, kept in " + cache_file +
                              "; XSQ_PLUGIN_CACHE=off probes again)";
      } else {
        ProbeRun run = run_probe(program, path, timeout_s);
        if (run.lasting) probe_cache_store(cache_file, host, file, run.verdict);
        verdict = std::move(run.verdict);
      }
      cache.emplace(key, verdict);
    }
  }
  if (verdict.refusal) throw Refusal(ErrorCode::PluginNotLoadable, path, *verdict.refusal);
}

bool is_mapped(const void* p, size_t n) {
  if (p == nullptr) return false;
  const long page = ::sysconf(_SC_PAGESIZE);
  const uintptr_t a = reinterpret_cast<uintptr_t>(p);
  if (n == 0) n = 1;
  if (a + n < a) return false;
  const uintptr_t first = a & ~static_cast<uintptr_t>(page - 1);
  const uintptr_t last = (a + n - 1) & ~static_cast<uintptr_t>(page - 1);
  for (uintptr_t q = first;; q += static_cast<uintptr_t>(page)) {
    unsigned char vec = 0;
    if (::mincore(reinterpret_cast<void*>(q), static_cast<size_t>(page), &vec) != 0) return false;
    if (q == last) break;
  }
  return true;
}

}  // namespace xsq::plugins
