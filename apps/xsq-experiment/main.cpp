// xsq-experiment: the paper's experiment protocol (docs/protocol.md) as one command. See
// usage_text() in cli.cpp for the options, README.md beside this file for a walk-through and
// SUMMARY_SCHEMA.md for summary.json.
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <fstream>
#include <new>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "pool.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/outputs.hpp"
#include "xsq/experiment/paper.hpp"
#include "xsq/experiment/spec.hpp"

extern char** environ;

namespace fs = std::filesystem;
using namespace xsq_experiment;
using xsq::output_files;
using xsq::Part;
using xsq::part_file_name;
using xsq::read_part;
using xsq::write_outputs;
using xsq::write_part;

namespace {

// The one place the similarity plugins are wired in: the factory of the process-wide plugin
// registry (scanned on first use: XSQ_PLUGIN_PATH, else the plugin folders beside this binary and
// the install folder). Algorithms without a similarity (q) never call it.
xsq::SimilarityFactory similarity_factory() {
  return xsq::default_similarity_factory();
}

std::string exe_dir() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : self.parent_path().string();
}

// A data file shipped with the runner: beside the executable as xsq-experiment-<name> (build
// tree), in the install tree's share/xsq/xsq-experiment/<name>, or in the source tree; empty when
// none is found.
std::string find_data_file(const std::string& name) {
  std::vector<std::string> candidates;
  const std::string dir = exe_dir();
  if (!dir.empty()) {
    candidates.push_back(dir + "/xsq-experiment-" + name);
    candidates.push_back(dir + "/../share/xsq/xsq-experiment/" + name);
  }
#ifdef XSQ_EXPERIMENT_SOURCE_DIR
  candidates.push_back(std::string(XSQ_EXPERIMENT_SOURCE_DIR) + "/" + name);
#endif
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
  }
  return std::string();
}

std::string find_plot_script() {
  return find_data_file("plot.py");
}

// The paper's figures (paper-figures.tsv, found like plot.py). A missing file only drops the
// paper's columns and names, with a warning; a malformed one is an error naming file and line.
xsq::PaperFigures load_paper_figures() {
  const std::string path = find_data_file("paper-figures.tsv");
  if (path.empty()) {
    std::cerr << "xsq-experiment: warning: paper-figures.tsv was not found beside the program; "
                 "the tables have no paper columns\n";
    return xsq::PaperFigures();
  }
  return xsq::PaperFigures::load(path);
}

// The interpreter: $XSQ_PYTHON, else Debian's /usr/bin/python3 (which python3-matplotlib serves),
// else python3 on PATH.
std::string find_python() {
  if (const char* p = std::getenv("XSQ_PYTHON"); p != nullptr && *p != '\0') return p;
  if (access("/usr/bin/python3", X_OK) == 0) return "/usr/bin/python3";
  return "python3";
}

// Draws the figures of `dir` into `dir`. Prints what went wrong and how to plot by hand when it
// could not; returns false only when the script itself failed (a bug worth an exit status).
bool draw_figures(const std::string& dir, const std::string& final_dir) {
  const std::string script = find_plot_script();
  const std::string python = find_python();
  const std::string by_hand = "  " + python + " " + (script.empty() ? "plot.py" : script) + " " +
                              final_dir + "/summary.json " + final_dir;
  if (script.empty()) {
    std::cerr << "xsq-experiment: figures not drawn: plot.py was not found beside the program; "
                 "draw them with plot.py from apps/xsq-experiment:\n"
              << by_hand << "\n";
    return true;
  }
  const std::string summary = dir + "/summary.json";
  std::vector<char*> argv = {const_cast<char*>(python.c_str()), const_cast<char*>(script.c_str()),
                             const_cast<char*>(summary.c_str()), const_cast<char*>(dir.c_str()),
                             nullptr};
  pid_t pid = 0;
  if (posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    std::cerr << "xsq-experiment: figures not drawn: cannot start '" << python
              << "' (set XSQ_PYTHON to a python3 with matplotlib); to draw them:\n"
              << by_hand << "\n";
    return true;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  if (code == 0) return true;
  if (code == 3 || code == 127) {
    std::cerr << "xsq-experiment: figures not drawn: " << python
              << " cannot import matplotlib (apt-get install python3-matplotlib, or set "
                 "XSQ_PYTHON); everything else is written. To draw them later:\n"
              << by_hand << "\n";
    return true;
  }
  std::cerr << "xsq-experiment: plotting failed (" << python << " " << script << " exited with "
            << code << "); the other outputs are complete\n";
  return false;
}

std::string normalized_out(const std::string& out) {
  fs::path p = fs::path(out).lexically_normal();
  if (p.filename().empty() && p.has_parent_path()) p = p.parent_path();
  // "." or "..": the folder's own name, so that the new folder can be built beside it.
  if (p.filename() == "." || p.filename() == "..") {
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
    if (!ec) p = c;
  }
  return p.string();
}

// The folder that holds `out` ("." for a bare name).
fs::path parent_of(const std::string& out) {
  const fs::path parent = fs::path(out).parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

// True when process `pid` is a running xsq-experiment (its /proc/PID/comm), so that a staging
// folder of that pid may still be in use.
bool live_runner(long pid) {
  if (pid <= 0) return false;
  if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  if (!std::getline(comm, name)) return true;  // no /proc: assume it is one
  return name == "xsq-experiment";
}

// Removes what interrupted runs left beside `out` (or, for parts, in the folder `out`): the
// staging folders "<out>.partial-<pid>" (and "-old") and the temporary part files
// ".<part>.tmp-<pid>" of processes that are gone or are not xsq-experiment, saying so on stderr.
void remove_stale(const fs::path& dir, const std::string& prefix, const std::string& out = "") {
  std::vector<std::pair<fs::path, long>> stale;
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    std::string tail = name.substr(prefix.size());
    if (tail.size() > 4 && tail.compare(tail.size() - 4, 4, "-old") == 0)
      tail.resize(tail.size() - 4);
    if (tail.empty() || tail.size() > 10 ||
        tail.find_first_not_of("0123456789") != std::string::npos)
      continue;
    const long pid = std::strtol(tail.c_str(), nullptr, 10);
    if (pid == static_cast<long>(getpid()) || live_runner(pid)) continue;
    stale.emplace_back(it->path(), pid);
  }
  for (const auto& [path, pid] : stale) {
    const bool alive = ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
    const std::string why =
        " (process " + std::to_string(pid) + (alive ? " is not an xsq-experiment)" : " is gone)");
    std::error_code rm;
    // "-old": the previous outputs, moved aside by the two-rename fallback of commit(); when the
    // run was killed before the new ones took their place, they are put back.
    const std::string name = path.filename().string();
    if (!out.empty() && name.size() > 4 && name.compare(name.size() - 4, 4, "-old") == 0 &&
        !fs::exists(fs::symlink_status(out, rm)) && ::rename(path.c_str(), out.c_str()) == 0) {
      std::cerr << "xsq-experiment: restored '" << out << "' from '" << path.string()
                << "', left by an interrupted run" << why << "\n";
      continue;
    }
    fs::remove_all(path, rm);
    if (rm)
      std::cerr << "xsq-experiment: warning: cannot remove the stale '" << path.string()
                << "' of an interrupted run" << why << ": " << rm.message() << "\n";
    else
      std::cerr << "xsq-experiment: removed '" << path.string() << "', left by an interrupted run"
                << why << "\n";
  }
}

// The first bytes of summary.json in `dir` name this tool's schema.
bool written_by_us(const fs::path& dir) {
  struct stat st {};
  const std::string summary = (dir / "summary.json").string();
  if (::stat(summary.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  std::ifstream in(summary, std::ios::binary);
  char buf[128] = {};
  in.read(buf, sizeof buf - 1);
  return std::string(buf, static_cast<size_t>(in.gcount()))
             .rfind("{\n  \"schema\": \"xsq-experiment/summary/1\",", 0) == 0;
}

// --out must be a folder this tool may replace as a whole: absent, empty, or holding a
// summary.json of schema xsq-experiment/summary/1 (then its other regular files are carried over
// into the new folder); never a filesystem root, a mount point or a symbolic link.
void check_out(const std::string& out) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(fs::absolute(out, ec), ec);
  if (!ec && canonical == canonical.root_path())
    throw UsageError("--out " + out + ": refusing to write into a filesystem root; give a folder");
  struct stat st {};
  if (::lstat(out.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw UsageError("--out " + out + ": " + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode))
    throw UsageError("--out " + out +
                     ": is a symbolic link; give the folder it points to (the folder is replaced "
                     "as a whole)");
  if (!S_ISDIR(st.st_mode)) throw UsageError("--out " + out + ": exists and is not a folder");
  struct stat up {};
  if (::stat(parent_of(out).c_str(), &up) == 0 && up.st_dev != st.st_dev)
    throw UsageError("--out " + out +
                     ": is a mount point, which cannot be replaced as a whole; give a folder "
                     "inside it");
  if (fs::is_empty(out, ec)) return;
  if (!written_by_us(out))
    throw UsageError("--out " + out +
                     ": refusing to replace a folder that xsq-experiment did not write (it is not "
                     "empty and has no summary.json of schema xsq-experiment/summary/1)");
  for (const auto& e : fs::directory_iterator(out, ec)) {
    std::error_code tec;
    if (!e.is_regular_file(tec) || e.is_symlink(tec))
      throw UsageError("--out " + out + ": holds '" + e.path().filename().string() +
                       "', which is not a regular file; the folder is replaced as a whole, so "
                       "move it away first");
  }
}

// A folder to write the outputs into before they are complete: "<out>.partial-<pid>" beside it.
// First removes the staging folders of earlier runs that were interrupted.
std::string make_staging(const std::string& out) {
  check_out(out);
  std::error_code ec;
  const fs::path staging = fs::path(out + ".partial-" + std::to_string(getpid()));
  if (staging.has_parent_path()) fs::create_directories(staging.parent_path(), ec);
  remove_stale(parent_of(out), fs::path(out).filename().string() + ".partial-", out);
  if (ec || !fs::create_directory(staging, ec) || ec)
    throw UsageError("--out " + out + ": cannot create '" + staging.string() + "'" +
                     (ec ? ": " + ec.message() : std::string()));
  return staging.string();
}

// renameat2(RENAME_EXCHANGE): swaps two paths atomically. False with errno set when it fails.
bool exchange_paths(const std::string& a, const std::string& b) {
#ifdef SYS_renameat2
  return ::syscall(SYS_renameat2, AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), 1 << 1) == 0;
#else
  errno = ENOSYS;
  return false;
#endif
}

// Makes the staged outputs `out`, so that `out` is at every instant either wholly the old folder
// or wholly the new one: a rename when `out` does not exist, else the two folders are swapped
// (renameat2 RENAME_EXCHANGE) and the old one, now at the staging name, is removed. Regular files
// of the old folder that are not outputs are hard-linked (else copied) into the new one first.
void commit(const std::string& staging, const std::string& out) {
  std::error_code ec;
  struct stat st {};
  if (::lstat(out.c_str(), &st) != 0 && errno == ENOENT) {
    if (::rename(staging.c_str(), out.c_str()) == 0) return;
    if (errno != EEXIST && errno != ENOTEMPTY)
      throw std::runtime_error("cannot rename '" + staging + "' to '" + out +
                               "': " + std::strerror(errno));
  }
  check_out(out);  // it may have changed during the run
  const auto& outputs = output_files();
  for (const auto& e : fs::directory_iterator(out, ec)) {
    const std::string name = e.path().filename().string();
    if (std::find(outputs.begin(), outputs.end(), name) != outputs.end()) continue;
    const fs::path to = fs::path(staging) / name;
    if (::link(e.path().c_str(), to.c_str()) != 0) {
      std::error_code cec;
      fs::copy_file(e.path(), to, cec);
      if (cec)
        throw std::runtime_error("cannot carry '" + e.path().string() + "' over into '" + staging +
                                 "': " + cec.message());
    }
  }
  if (ec) throw std::runtime_error("cannot list '" + out + "': " + ec.message());
  if (exchange_paths(staging, out)) {
    fs::remove_all(staging, ec);  // the old outputs, now at the staging name
  } else if (errno == ENOSYS || errno == EINVAL) {
    // No RENAME_EXCHANGE on this filesystem (e.g. NFS): two renames. `out` is missing for an
    // instant but never mixed.
    const std::string old = staging + "-old";
    if (::rename(out.c_str(), old.c_str()) != 0)
      throw std::runtime_error("cannot rename '" + out + "' to '" + old +
                               "': " + std::strerror(errno));
    if (::rename(staging.c_str(), out.c_str()) != 0) {
      const int err = errno;
      ::rename(old.c_str(), out.c_str());
      throw std::runtime_error("cannot rename '" + staging + "' to '" + out +
                               "': " + std::strerror(err));
    }
    fs::remove_all(old, ec);
  } else {
    throw std::runtime_error("cannot exchange '" + staging + "' and '" + out +
                             "': " + std::strerror(errno));
  }
  if (ec)
    std::cerr << "xsq-experiment: warning: cannot remove the replaced outputs: " << ec.message()
              << "\n";
}

std::string files_written(const std::string& dir) {
  std::string s;
  std::error_code ec;
  for (const auto& name : output_files())
    if (fs::exists(fs::path(dir) / name, ec)) s += (s.empty() ? "" : ", ") + name;
  return s;
}

// Writes every output of a complete job list into `out`; returns the exit status.
int finish(const Command& cmd, const RunSpec& spec, const xsq::ExperimentPlan& plan,
           const std::vector<xsq::Job>& jobs,
           const std::vector<std::vector<xsq::EvalPoint>>& curves, const xsq::PaperFigures& paper,
           const std::string& staging, const std::string& out) {
  bool plotted = true;
  try {
    write_outputs(staging, spec, plan, jobs, curves, paper);
    if (cmd.plot) {
      const auto t0 = std::chrono::steady_clock::now();
      plotted = draw_figures(staging, out);
      char took[96];
      std::snprintf(took, sizeof took, "figures in %.2f s",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      if (plotted) std::cerr << "xsq-experiment: " << took << "\n";
    }
    commit(staging, out);
  } catch (const std::bad_alloc&) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    std::cerr << "xsq-experiment: out of memory writing the outputs; '" << out
              << "' is unchanged\n";
    return 1;
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    std::cerr << "xsq-experiment: " << e.what() << "\n";
    return 1;
  }
  std::cout << "xsq-experiment: wrote " << out << "/ (" << files_written(out) << ")\n";
  return plotted ? 0 : 1;
}

// Runs f(), which reads inputs; running out of memory there is bad input (exit 2).
template <typename F>
auto reading_inputs(F f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    throw UsageError("out of memory reading the inputs (map, MDP file or parts): too large");
  }
}

// The return bounds of every world of `plan` (configuration-major), for check_part_curve. An error
// names `where`, the part whose description made the plan.
std::vector<std::optional<xsq::ReturnBounds>> world_bounds(const xsq::ExperimentPlan& plan,
                                                           const std::string& where) {
  std::vector<std::optional<xsq::ReturnBounds>> bounds;
  for (size_t c = 0; c < plan.configs.size(); ++c)
    for (size_t s = 0; s < plan.scenarios.size(); ++s)
      bounds.push_back(as_usage_error([&] {
        try {
          return xsq::return_bounds(*xsq::make_world(plan, c, s));
        } catch (const xsq::Error& e) {
          xsq::fail(e.code(), where + ", field 'spec': " + e.what());
        }
      }));
  return bounds;
}

// What the description of a part makes: the specification (which must read back exactly as it
// was written), its plan and full job list (as many runs as the part announces), and the return
// bounds of its worlds. Throws UsageError "<prefix>part 'FILE', field 'spec': ...".
struct PartExperiment {
  RunSpec spec;
  xsq::ExperimentPlan plan;
  std::vector<xsq::Job> jobs;
  std::vector<std::optional<xsq::ReturnBounds>> bounds;
};

PartExperiment experiment_of(const Part& part, const std::string& prefix) {
  const std::string where = prefix + "part '" + part.path + "'";
  PartExperiment x;
  x.spec = as_usage_error([&] {
    try {
      return xsq::deserialize_spec(part.spec_lines);
    } catch (const xsq::Error& e) {
      xsq::fail(e.code(), where + ", field 'spec': " + e.what());
    }
  });
  // The description must read back as it was written (serialize_spec is canonical).
  if (xsq::serialize_spec(x.spec) != part.spec_lines)
    throw UsageError(where +
                     ", field 'spec': the experiment description does not read back as "
                     "xsq-experiment writes it (edited?)");
  x.plan = as_usage_error([&] {
    try {
      return xsq::build_plan(x.spec);
    } catch (const xsq::Error& e) {
      xsq::fail(e.code(), where + ", field 'spec': " + e.what());
    }
  });
  x.jobs = make_jobs(x.plan);
  if (x.jobs.size() != part.total_jobs)
    throw UsageError(prefix + "the parts announce " + std::to_string(part.total_jobs) +
                     " runs but their specification makes " + std::to_string(x.jobs.size()));
  x.bounds = world_bounds(x.plan, where);
  return x;
}

// Checks every run of part `p` against the plan its description makes (`jobs` its full job list):
// each run is one of its shard's, not already in `filled` (which it then marks), and its curve is
// one a run could give. Throws UsageError naming the file, the line and the field.
void check_part_runs(const xsq::ExperimentPlan& plan, const std::vector<xsq::Job>& jobs,
                     const std::vector<std::optional<xsq::ReturnBounds>>& bounds, const Part& p,
                     std::vector<bool>& filled) {
  for (size_t k = 0; k < p.runs.size(); ++k) {
    const auto& r = p.runs[k];
    const std::string where = "part '" + p.path + "', line " + std::to_string(p.run_lines.at(k));
    if (r.first >= jobs.size() || r.first % p.count != p.shard - 1 || filled[r.first])
      throw UsageError(where + ", field 'run': run " + std::to_string(r.first) +
                       " is not one of its shard's or is repeated");
    const xsq::Job& job = jobs[r.first];
    as_usage_error([&] {
      xsq::check_part_curve(plan, job, r.second,
                            bounds[job.config * plan.scenarios.size() + job.scenario],
                            where + " (" + describe_job(plan, job) + ")");
    });
    filled[r.first] = true;
  }
}

// --resume: true when `path` already holds shard `cmd.shard` of this experiment, intact (its
// checksums, description, counts and curves hold), so that the shard need not run. False when
// there is no such file, or when it is damaged (said on stderr: the shard runs again and replaces
// it). A part of another experiment at that name is refused (UsageError), not replaced.
bool intact_part_exists(const Command& cmd, const xsq::ExperimentPlan& plan,
                        const std::vector<xsq::Job>& all, const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 && errno == ENOENT) return false;
  const auto damaged = [&](const std::string& why) {
    std::cerr << "xsq-experiment: --resume: " << why << "; running shard " << cmd.shard << "/"
              << cmd.shard_count << " again\n";
    return false;
  };
  Part p;
  try {
    p = read_part(path);
  } catch (const xsq::Error& e) {
    return damaged(e.what());
  } catch (const std::bad_alloc&) {
    return damaged("part '" + path + "': out of memory reading it");
  }
  if (p.shard != cmd.shard || p.count != cmd.shard_count)
    return damaged("part '" + path + "' holds shard " + std::to_string(p.shard) + "/" +
                   std::to_string(p.count) + " (renamed?)");
  if (p.spec_lines != xsq::serialize_spec(cmd.spec) || p.total_jobs != all.size())
    throw UsageError("--resume: '" + path + "' is shard " + std::to_string(p.shard) + "/" +
                     std::to_string(p.count) +
                     " of another experiment (its description differs from these options); "
                     "give another --out, or remove the file to run this one");
  try {
    std::vector<bool> filled(all.size(), false);
    check_part_runs(plan, all, world_bounds(plan, "part '" + path + "'"), p, filled);
  } catch (const UsageError& e) {
    return damaged(e.what());
  }
  return true;
}

int run(const Command& cmd) {
  const xsq::ExperimentPlan plan =
      reading_inputs([&] { return as_usage_error([&] { return xsq::build_plan(cmd.spec); }); });
  // One similarity instance per name and parameters for all the runs (what they build from it is
  // then built once).
  const xsq::SimilarityFactory factory = xsq::shared_similarity_factory(similarity_factory());
  try {
    reading_inputs([&] { xsq::validate_plan(plan, factory); });
  } catch (const xsq::Error& e) {
    throw UsageError(e.what());
  }
  // Read before any run, so that a malformed file stops the runner at once; a shard writes no
  // tables and needs none.
  const xsq::PaperFigures paper =
      cmd.shard_count > 0 ? xsq::PaperFigures() : as_usage_error(load_paper_figures);
  const std::vector<xsq::Job> all = make_jobs(plan);
  const std::vector<xsq::Job> jobs =
      cmd.shard_count > 0 ? xsq::shard_jobs(all, cmd.shard, cmd.shard_count) : all;
  size_t threads = cmd.threads;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());

  const std::string out = normalized_out(cmd.out);
  std::string staging;
  std::string part_path;
  if (cmd.shard_count > 0) {
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec))
      throw UsageError("--out " + out + ": exists and is not a folder");
    const fs::path canonical = fs::weakly_canonical(fs::absolute(out, ec), ec);
    if (!ec && canonical == canonical.root_path())
      throw UsageError("--out " + out +
                       ": refusing to write into a filesystem root; give a folder");
    fs::create_directories(out, ec);
    if (ec) throw UsageError("--out " + out + ": cannot create it: " + ec.message());
    const std::string name = part_file_name(cmd.shard, cmd.shard_count);
    remove_stale(out, "." + name + ".tmp-");
    part_path = (fs::path(out) / name).string();
    if (cmd.resume && intact_part_exists(cmd, plan, all, part_path)) {
      std::cerr << "xsq-experiment: shard " << cmd.shard << "/" << cmd.shard_count
                << " is already done: " << part_path << " is intact (" << jobs.size()
                << " runs); nothing to run (--resume)\n";
      std::cout << "xsq-experiment: kept " << part_path
                << "; when every shard is done: xsq-experiment merge --out RESULTS " << out << "\n";
      return 0;
    }
  } else {
    staging = make_staging(out);
  }

  std::cerr << "xsq-experiment: " << jobs.size() << " runs";
  if (cmd.shard_count > 0)
    std::cerr << " (shard " << cmd.shard << "/" << cmd.shard_count << " of " << all.size() << ")";
  std::cerr << ": " << plan.configs.size() << " configuration(s) x " << plan.scenarios.size()
            << " scenario(s) x " << plan.algorithms.size() << " algorithm(s) x "
            << plan.seeds.size() << " seed(s), " << cmd.spec.steps << " steps each, on "
            << std::min(threads, std::max<size_t>(1, jobs.size())) << " thread(s)\n";

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<xsq::EvalPoint>> curves;
  try {
    curves = run_jobs(plan, jobs, threads, factory);
  } catch (const RunError& e) {
    std::error_code ec;
    if (!staging.empty()) fs::remove_all(staging, ec);
    std::cerr << "xsq-experiment: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::error_code ec;
    if (!staging.empty()) fs::remove_all(staging, ec);
    std::cerr << "xsq-experiment: out of memory during the runs (" << jobs.size()
              << " runs; fewer at once with --shard I/N)\n";
    return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  char rate[128];
  std::snprintf(rate, sizeof rate, "%zu runs in %.2f s (%.1f runs/s)", jobs.size(), seconds,
                seconds > 0 ? static_cast<double>(jobs.size()) / seconds : 0.0);
  std::cerr << "xsq-experiment: " << rate << "\n";

  if (cmd.shard_count > 0) {
    Part part;
    part.spec_lines = xsq::serialize_spec(cmd.spec);
    part.shard = cmd.shard;
    part.count = cmd.shard_count;
    part.total_jobs = all.size();
    for (size_t i = 0; i < jobs.size(); ++i) part.runs.emplace_back(jobs[i].index, curves[i]);
    try {
      write_part(part_path, part);
    } catch (const std::exception& e) {
      std::cerr << "xsq-experiment: " << e.what() << "\n";
      return 1;
    }
    std::cout << "xsq-experiment: wrote " << part_path
              << "; when every shard is done: xsq-experiment merge --out RESULTS " << out << "\n";
    return 0;
  }
  return finish(cmd, cmd.spec, plan, all, curves, paper, staging, out);
}

int merge_parts(const Command& cmd);

// `text` as one word of a POSIX shell command line: as it is when it is made of characters no
// shell reads specially, else in single quotes.
std::string shell_word(const std::string& text) {
  const bool plain = !text.empty() && text.find_first_not_of(
                                          "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                          "0123456789_-+=/.,:@%") == std::string::npos;
  if (plain) return text;
  std::string q = "'";
  for (const char c : text) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string shell_words(const std::vector<std::string>& words) {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : " ") + shell_word(w);
  return s;
}

// "1-3,5,7-8": the numbers (ascending) with runs of consecutive ones as ranges (Slurm's --array
// syntax).
std::string ranges_text(const std::vector<size_t>& v) {
  std::string s;
  for (size_t k = 0; k < v.size();) {
    size_t e = k;
    while (e + 1 < v.size() && v[e + 1] == v[e] + 1) ++e;
    s += (s.empty() ? "" : ",") + std::to_string(v[k]);
    if (e > k) s += (e == k + 1 ? "," : "-") + std::to_string(v[e]);
    k = e + 1;
  }
  return s;
}

// The shard I and count N of a file named part-I-of-N.xsqpart (as part_file_name writes it, so no
// leading zeros); false for any other name.
bool parse_part_name(const std::string& name, size_t& shard, size_t& count) {
  unsigned long long i = 0, n = 0;
  char tail = 0;
  if (std::sscanf(name.c_str(), "part-%llu-of-%llu.xsqpar%c", &i, &n, &tail) != 3 || tail != 't')
    return false;
  if (i < 1 || n < 1 || i > n || n > xsq::kMaxShards) return false;
  shard = static_cast<size_t>(i);
  count = static_cast<size_t>(n);
  return part_file_name(shard, count) == name;
}

// `xsq-experiment status DIR`: the shards of the parts in DIR, done, missing and corrupt, and the
// commands that run the missing ones (with the options the parts' description gives back) and
// merge them. Exit 0 when every shard is done, 1 when some are missing or corrupt.
int status(const Command& cmd) {
  const std::string dir = cmd.inputs.at(0);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw UsageError("status: '" + dir + "' is not a folder (give the --out of the shards)");
  std::map<size_t, std::map<size_t, std::string>> by_count;  // N -> I -> file
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    size_t i = 0, n = 0;
    if (parse_part_name(it->path().filename().string(), i, n)) by_count[n][i] = it->path().string();
  }
  if (ec) throw UsageError("status: cannot list '" + dir + "': " + ec.message());
  if (by_count.empty())
    throw UsageError("status: '" + dir + "' holds no part file (part-I-of-N.xsqpart)");
  if (by_count.size() > 1) {
    std::string counts;
    for (const auto& [n, files] : by_count)
      counts += (counts.empty() ? "" : ", ") + std::to_string(files.size()) + " of " +
                std::to_string(n) + " shards";
    throw UsageError("status: '" + dir + "' holds the parts of sweeps split differently (" +
                     counts + "); give a folder with the parts of one sweep");
  }
  const size_t count = by_count.begin()->first;
  const auto& files = by_count.begin()->second;

  // Read every part; a part that cannot be read, or holds another shard than its name, is corrupt.
  std::map<size_t, Part> parts;
  std::map<size_t, std::string> corrupt;  // shard -> why
  for (const auto& [i, path] : files) {
    try {
      Part p = reading_inputs([&] { return as_usage_error([&] { return read_part(path); }); });
      if (p.shard != i || p.count != count)
        corrupt[i] = "part '" + path + "' holds shard " + std::to_string(p.shard) + "/" +
                     std::to_string(p.count) + " (renamed?)";
      else
        parts.emplace(i, std::move(p));
    } catch (const UsageError& e) {
      corrupt[i] = e.what();
    }
  }
  // The experiment: the description most parts give (the lowest shard's among equals); a part with
  // another one is of another experiment.
  std::map<std::pair<std::vector<std::string>, size_t>, size_t> votes;
  for (const auto& [i, p] : parts) ++votes[{p.spec_lines, p.total_jobs}];
  const Part* reference = nullptr;
  size_t best = 0;
  for (const auto& [i, p] : parts) {
    const size_t v = votes[{p.spec_lines, p.total_jobs}];
    if (v > best) {
      best = v;
      reference = &p;
    }
  }
  std::optional<PartExperiment> x;
  if (reference != nullptr) {
    try {
      x = experiment_of(*reference, "");
    } catch (const UsageError& e) {
      // The description itself is bad: every part that shares it is corrupt.
      for (const auto& [i, p] : parts)
        if (p.spec_lines == reference->spec_lines) corrupt[i] = e.what();
    }
  }
  std::vector<size_t> done, missing, bad;
  for (size_t i = 1; i <= count; ++i) {
    if (corrupt.count(i) != 0) {
      bad.push_back(i);
      continue;
    }
    const auto it = parts.find(i);
    if (it == parts.end()) {
      missing.push_back(i);
      continue;
    }
    const Part& p = it->second;
    if (!x) {
      bad.push_back(i);
      continue;
    }
    if (p.spec_lines != reference->spec_lines || p.total_jobs != reference->total_jobs) {
      corrupt[i] = "part '" + p.path + "' is of another experiment than '" + reference->path +
                   "' (its description differs): move it away before running the shard again";
      bad.push_back(i);
      continue;
    }
    try {
      std::vector<bool> filled(x->jobs.size(), false);
      check_part_runs(x->plan, x->jobs, x->bounds, p, filled);
      done.push_back(i);
    } catch (const UsageError& e) {
      corrupt[i] = e.what();
      bad.push_back(i);
    }
  }

  std::cout << dir << ": " << count << " shard(s)";
  if (x)
    std::cout << " of " << x->jobs.size() << " runs (" << x->plan.configs.size()
              << " configuration(s) x " << x->plan.scenarios.size() << " scenario(s) x "
              << x->plan.algorithms.size() << " algorithm(s) x " << x->plan.seeds.size()
              << " seed(s), " << x->spec.steps << " steps each)";
  std::cout << "\n";
  const auto line = [](const char* what, const std::vector<size_t>& v) {
    std::cout << "  " << what << v.size() << (v.empty() ? "" : ": " + ranges_text(v)) << "\n";
  };
  line("done:    ", done);
  line("missing: ", missing);
  line("corrupt: ", bad);
  for (const auto& [i, why] : corrupt) std::cout << "    shard " << i << ": " << why << "\n";
  const std::string merge_line = "  xsq-experiment merge --out RESULTS " + shell_word(dir) + "\n";
  if (missing.empty() && bad.empty()) {
    std::cout << "every shard is done; merge them:\n" << merge_line;
    return 0;
  }
  std::vector<size_t> todo = missing;
  todo.insert(todo.end(), bad.begin(), bad.end());
  std::sort(todo.begin(), todo.end());
  std::string options = "OPTIONS";
  if (x) {
    const std::vector<std::string> args = command_line_of(x->spec);
    options = shell_words(args);
    // The options must give the parts' description back (a --map or MDP file is read again).
    std::vector<std::string> argv_text = {"xsq-experiment"};
    argv_text.insert(argv_text.end(), args.begin(), args.end());
    for (const char* a : {"--shard", "1/1", "--out", "x"}) argv_text.emplace_back(a);
    std::vector<char*> argv;
    for (auto& a : argv_text) argv.push_back(a.data());
    bool same = false;
    try {
      same = xsq::serialize_spec(
                 parse_command_line(static_cast<int>(argv.size()), argv.data()).spec) ==
             reference->spec_lines;
    } catch (const std::exception&) {
      same = false;
    }
    if (!same)
      std::cout << "note: these options no longer give the parts' description exactly (a map "
                   "or MDP file they name moved or changed?); run the shards with the options "
                   "the sweep was started with\n";
  } else {
    std::cout << "note: no intact part tells the experiment; OPTIONS are those the sweep was "
                 "started with\n";
  }
  const std::string n = std::to_string(count);
  std::cout << "to run the missing and corrupt shards (--resume keeps any that is done "
               "meanwhile):\n";
  if (todo.size() == 1) {
    std::cout << "  xsq-experiment " << options << " --shard " << todo[0] << "/" << n << " --out "
              << shell_word(dir) << " --resume\n";
  } else {
    // The shards as shell words: "1 $(seq 3 40)" for "1,3-40".
    std::cout << "  for i in";
    std::stringstream items(ranges_text(todo));
    for (std::string item; std::getline(items, item, ',');) {
      const auto dash = item.find('-');
      std::cout << " "
                << (dash == std::string::npos
                        ? item
                        : "$(seq " + item.substr(0, dash) + " " + item.substr(dash + 1) + ")");
    }
    std::cout << "; do xsq-experiment " << options << " --shard \"$i/" << n << "\" --out "
              << shell_word(dir) << " --resume; done\n";
  }
  std::cout << "or as a Slurm job array (slurm_array.sh, installed beside this program's "
               "README):\n"
            << "  TASKS=" << ranges_text(todo) << " PARTS=" << shell_word(dir)
            << " slurm_array.sh submit " << n << " " << options << "\n"
            << "then merge them:\n"
            << merge_line;
  return 1;
}

int merge(const Command& cmd) {
  // Running out of memory before the outputs are written is a part too large (exit 2); while
  // writing them, finish() reports it (exit 1).
  return reading_inputs([&] { return merge_parts(cmd); });
}

int merge_parts(const Command& cmd) {
  // The part files, in argument order (a folder's parts in name order).
  std::vector<std::string> files;
  for (const auto& in : cmd.inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(in, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("part-", 0) == 0 && e.path().extension() == ".xsqpart")
          found.push_back(e.path().string());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) throw UsageError("merge: no part-*.xsqpart file in '" + in + "'");
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(in, ec)) {
      files.push_back(in);
    } else {
      throw UsageError("merge: '" + in + "' is neither a folder nor a part file");
    }
  }
  std::vector<Part> parts;
  for (const auto& f : files) {
    try {
      parts.push_back(as_usage_error([&] { return read_part(f); }));
    } catch (const std::bad_alloc&) {
      throw UsageError("merge: part '" + f + "': out of memory reading it");
    }
  }
  const Part& first = parts.front();
  std::map<size_t, std::string> shards;
  for (const auto& p : parts) {
    if (p.spec_lines != first.spec_lines || p.count != first.count ||
        p.total_jobs != first.total_jobs)
      throw UsageError("merge: '" + p.path + "' is a part of another experiment than '" +
                       first.path + "'");
    if (!shards.emplace(p.shard, p.path).second)
      throw UsageError("merge: shard " + std::to_string(p.shard) + "/" + std::to_string(p.count) +
                       " is given twice ('" + shards[p.shard] + "' and '" + p.path + "')");
  }
  std::string missing;
  for (size_t i = 1; i <= first.count; ++i)
    if (shards.count(i) == 0) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  if (!missing.empty()) {
    const std::string folder =
        cmd.inputs.size() == 1 && fs::is_directory(cmd.inputs[0]) ? cmd.inputs[0] : "PARTS";
    throw UsageError("merge: shard(s) " + missing + " of " + std::to_string(first.count) +
                     " are missing (`xsq-experiment status " + shell_word(folder) +
                     "` prints the commands that run them)");
  }

  const PartExperiment x = experiment_of(first, "merge: ");
  const RunSpec& spec = x.spec;
  const xsq::ExperimentPlan& plan = x.plan;
  const std::vector<xsq::Job>& jobs = x.jobs;
  const auto& bounds = x.bounds;
  std::vector<std::vector<xsq::EvalPoint>> curves(jobs.size());
  std::vector<bool> filled(jobs.size(), false);
  for (const auto& p : parts) {
    try {
      check_part_runs(plan, jobs, bounds, p, filled);
    } catch (const UsageError& e) {
      throw UsageError(std::string("merge: ") + e.what());
    }
    for (const auto& r : p.runs) curves[r.first] = r.second;
  }
  for (size_t i = 0; i < jobs.size(); ++i)
    if (!filled[i])
      throw UsageError("merge: run " + std::to_string(i) + " (" + describe_job(plan, jobs[i]) +
                       ") is missing from shard " + std::to_string(i % first.count + 1));

  const xsq::PaperFigures paper = as_usage_error(load_paper_figures);
  const std::string out = normalized_out(cmd.out);
  const std::string staging = make_staging(out);
  return finish(cmd, spec, plan, jobs, curves, paper, staging, out);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Command cmd = parse_command_line(argc, argv);
    switch (cmd.mode) {
      case Command::Mode::Help:
        std::cout << usage_text();
        return 0;
      case Command::Mode::Version:
        std::cout << "xsq-experiment " << XSQ_TOOL_VERSION << " (libxsq " << XSQ_TOOL_VERSION
                  << ", the core linked in)\n";
        return 0;
      case Command::Mode::ListAlgorithms:
        for (const auto& a : xsq::agent_algorithms()) std::cout << a << "\n";
        return 0;
      case Command::Mode::ListKeys:
        for (const auto& k : xsq::config_schema())
          std::cout << k.key << " = " << xsq::value_to_string(k.default_value) << "  ("
                    << xsq::value_type_name(k.type) << ") " << k.doc << "\n";
        return 0;
      case Command::Mode::ListEnvs:
        for (const auto& t : xsq::environment_types()) {
          std::cout << t.name << "  " << t.doc << "\n";
          for (const auto& k : t.keys)
            std::cout << "    " << k.key.substr(t.key_prefix.size()) << " = "
                      << xsq::value_to_string(k.default_value) << "  (" << k.key << ", "
                      << xsq::value_type_name(k.type) << ") " << k.doc << "\n";
        }
        return 0;
      case Command::Mode::Merge:
        return merge(cmd);
      case Command::Mode::Status:
        return status(cmd);
      case Command::Mode::Run:
        return run(cmd);
    }
  } catch (const UsageError& e) {
    std::cerr << "xsq-experiment: " << e.what() << "\n(xsq-experiment --help lists the options)\n";
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "xsq-experiment: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "xsq-experiment: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
