// The out-of-process plugin probe (see probe.hpp).
#include "probe.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/stat.h>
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
#include <fstream>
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

// FNV-1a, 64 bits, over the file's bytes: with size and mtime, the cache key of a probe result.
std::optional<uint64_t> content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Fnv1a64 h;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof buf);
    h.update(buf, static_cast<size_t>(in.gcount()));
  }
  return h.value();
}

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

// Runs the probe on `path`.
ProbeRun run_probe(const std::string& program, const std::string& path, double timeout_s) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    return refused(std::string("cannot probe: pipe: ") + std::strerror(errno), false);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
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
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv, envp.data());
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    return refused("cannot run the plugin probe " + program + ": " + std::strerror(rc), false);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::string output;
  bool timed_out = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    struct pollfd pfd = {fds[0], POLLIN, 0};
    const int pr = ::poll(&pfd, 1, static_cast<int>(left));
    if (pr < 0 && errno == EINTR) continue;
    if (pr <= 0) {  // 0: the deadline passed; < 0: poll failed (then waitpid says what happened)
      timed_out = pr == 0;
      break;
    }
    char buf[4096];
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the probe (and whatever it started) closed its output
    output.append(buf, static_cast<size_t>(n));
    if (output.size() > 4 * kKeptOutput) output.erase(0, output.size() - 2 * kKeptOutput);
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string said = tail_of(output);
  const std::string suffix = said.empty() ? std::string() : "; it printed: " + said;
  if (timed_out)
    return refused("loading it did not finish within " + seconds_text(timeout_s) +
                       " s in the plugin probe (killed; XSQ_PLUGIN_PROBE_TIMEOUT sets the limit)" +
                       suffix,
                   false);
  if (WIFSIGNALED(status))
    // SIGKILL comes from outside (the OOM killer, a user): not a verdict on the file.
    return refused("loading or calling it crashed the plugin probe with " +
                       signal_text(WTERMSIG(status)) +
                       " (a truncated or corrupt file, or a plugin that faults, aborts or is "
                       "killed)" +
                       suffix,
                   WTERMSIG(status) != SIGKILL);
  if (WIFEXITED(status)) {
    const int code = WEXITSTATUS(status);
    const bool finished = output.find("probed ") != std::string::npos;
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
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    throw Refusal(ErrorCode::PluginNotLoadable, path,
                  std::string("cannot open: ") + std::strerror(errno));
  const std::optional<uint64_t> hash = content_hash(path);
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
