#include "xsq/experiment/sweep.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <stdexcept>

#include "xsq/core/error.hpp"
#include "xsq/core/text_file.hpp"
#include "xsq/experiment/pool.hpp"

namespace xsq {

namespace fs = std::filesystem;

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
static fs::path parent_of(const std::string& out) {
  const fs::path parent = fs::path(out).parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

// True when process `pid` is a running xsq-experiment (its /proc/PID/comm), so that a staging
// folder of that pid may still be in use.
static bool live_runner(long pid) {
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
void remove_stale(const std::string& dir, const std::string& prefix, const NoteFn& note,
                  const std::string& out) {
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
      note("restored '" + out + "' from '" + path.string() + "', left by an interrupted run" + why);
      continue;
    }
    fs::remove_all(path, rm);
    if (rm)
      note("warning: cannot remove the stale '" + path.string() + "' of an interrupted run" + why +
           ": " + rm.message());
    else
      note("removed '" + path.string() + "', left by an interrupted run" + why);
  }
}

// The first bytes of summary.json in `dir` name this tool's schema.
static bool written_by_us(const fs::path& dir) {
  struct stat st {};
  const std::string summary = (dir / "summary.json").string();
  if (::stat(summary.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  std::ifstream in(summary, std::ios::binary);
  char buf[128] = {};
  in.read(buf, sizeof buf - 1);
  const std::string head(buf, static_cast<size_t>(in.gcount()));
  for (const char* schema :
       {"xsq-experiment/summary/1", "xsq-experiment/summary/2", kSummarySchema})
    if (head.rfind(std::string("{\n  \"schema\": \"") + schema + "\",", 0) == 0) return true;
  return false;
}

// --out must be a folder this tool may replace as a whole: absent, empty, or holding a
// summary.json of schema xsq-experiment/summary/1, /2 or /3 (then its other regular files are
// carried over into the new folder); never a filesystem root, a mount point or a symbolic link.
void check_out(const std::string& out) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(fs::absolute(out, ec), ec);
  if (!ec && canonical == canonical.root_path())
    fail(ErrorCode::InvalidArgument,
         "--out " + out + ": refusing to write into a filesystem root; give a folder");
  struct stat st {};
  if (::lstat(out.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    fail(ErrorCode::InvalidArgument, "--out " + out + ": " + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode))
    fail(ErrorCode::InvalidArgument,
         "--out " + out +
             ": is a symbolic link; give the folder it points to (the folder is replaced "
             "as a whole)");
  if (!S_ISDIR(st.st_mode))
    fail(ErrorCode::InvalidArgument, "--out " + out + ": exists and is not a folder");
  struct stat up {};
  if (::stat(parent_of(out).c_str(), &up) == 0 && up.st_dev != st.st_dev)
    fail(ErrorCode::InvalidArgument,
         "--out " + out +
             ": is a mount point, which cannot be replaced as a whole; give a folder "
             "inside it");
  if (fs::is_empty(out, ec)) return;
  if (!written_by_us(out))
    fail(ErrorCode::InvalidArgument,
         "--out " + out +
             ": refusing to replace a folder that xsq-experiment did not write (it is not "
             "empty and has no summary.json of schema xsq-experiment/summary/1, /2 or /3)");
  for (const auto& e : fs::directory_iterator(out, ec)) {
    std::error_code tec;
    if (!e.is_regular_file(tec) || e.is_symlink(tec))
      fail(ErrorCode::InvalidArgument,
           "--out " + out + ": holds '" + e.path().filename().string() +
               "', which is not a regular file; the folder is replaced as a whole, so "
               "move it away first");
  }
}

// A folder to write the outputs into before they are complete: "<out>.partial-<pid>" beside it.
// First removes the staging folders of earlier runs that were interrupted.
std::string make_staging(const std::string& out, const NoteFn& note) {
  check_out(out);
  std::error_code ec;
  const fs::path staging = fs::path(out + ".partial-" + std::to_string(getpid()));
  if (staging.has_parent_path()) fs::create_directories(staging.parent_path(), ec);
  remove_stale(parent_of(out).string(), fs::path(out).filename().string() + ".partial-", note, out);
  if (ec || !fs::create_directory(staging, ec) || ec)
    fail(ErrorCode::InvalidArgument, "--out " + out + ": cannot create '" + staging.string() + "'" +
                                         (ec ? ": " + ec.message() : std::string()));
  return staging.string();
}

// renameat2(RENAME_EXCHANGE): swaps two paths atomically. False with errno set when it fails.
void prepare_shard_folder(const std::string& out) {
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    fail(ErrorCode::InvalidArgument, "--out " + out + ": exists and is not a folder");
  const fs::path canonical = fs::weakly_canonical(fs::absolute(out, ec), ec);
  if (!ec && canonical == canonical.root_path())
    fail(ErrorCode::InvalidArgument,
         "--out " + out + ": refusing to write into a filesystem root; give a folder");
  fs::create_directories(out, ec);
  if (ec) fail(ErrorCode::InvalidArgument, "--out " + out + ": cannot create it: " + ec.message());
}

static bool exchange_paths(const std::string& a, const std::string& b) {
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
void commit(const std::string& staging, const std::string& out, const NoteFn& note) {
  std::error_code ec;
  struct stat st {};
  using testing_only::io_fault;  // the I/O torture tests' fault points (text_file.hpp)
  if (::lstat(out.c_str(), &st) != 0 && errno == ENOENT) {
    if (!io_fault() && ::rename(staging.c_str(), out.c_str()) == 0) return;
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
    if (io_fault() || ::link(e.path().c_str(), to.c_str()) != 0) {
      std::error_code cec;
      if (io_fault()) cec = std::make_error_code(std::errc::io_error);
      if (!cec) fs::copy_file(e.path(), to, cec);
      if (cec)
        throw std::runtime_error("cannot carry '" + e.path().string() + "' over into '" + staging +
                                 "': " + cec.message());
    }
  }
  if (ec) throw std::runtime_error("cannot list '" + out + "': " + ec.message());
  if (!io_fault() && exchange_paths(staging, out)) {
    fs::remove_all(staging, ec);  // the old outputs, now at the staging name
  } else if (errno == ENOSYS || errno == EINVAL) {
    // No RENAME_EXCHANGE on this filesystem (e.g. NFS): two renames. `out` is missing for an
    // instant but never mixed.
    const std::string old = staging + "-old";
    if (io_fault() || ::rename(out.c_str(), old.c_str()) != 0)
      throw std::runtime_error("cannot rename '" + out + "' to '" + old +
                               "': " + std::strerror(errno));
    if (io_fault() || ::rename(staging.c_str(), out.c_str()) != 0) {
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
  if (ec) note("warning: cannot remove the replaced outputs: " + ec.message());
}

// The return bounds of every world of `plan` (configuration-major), for check_part_curve. An error
// names `where`, the part whose description made the plan.
std::vector<std::optional<ReturnBounds>> world_bounds(const ExperimentPlan& plan,
                                                      const std::string& where) {
  std::vector<std::optional<ReturnBounds>> bounds;
  for (size_t c = 0; c < plan.configs.size(); ++c)
    for (size_t s = 0; s < plan.environments.size(); ++s) try {
        bounds.push_back(return_bounds(*make_world(plan, c, s)));
      } catch (const Error& e) {
        fail(e.code(), where + ", field 'spec': " + e.what());
      }
  return bounds;
}

PartExperiment experiment_of(const Part& part, const std::string& prefix) {
  const std::string where = prefix + "part '" + part.path + "'";
  PartExperiment x;
  try {
    x.spec = deserialize_spec(part.spec_lines);
  } catch (const Error& e) {
    fail(e.code(), where + ", field 'spec': " + e.what());
  }
  // The description must read back as it was written (serialize_spec is canonical).
  if (serialize_spec(x.spec) != part.spec_lines)
    fail(ErrorCode::InvalidArgument,
         where +
             ", field 'spec': the experiment description does not read back as "
             "xsq-experiment writes it (edited?)");
  try {
    x.plan = build_plan(x.spec);
  } catch (const Error& e) {
    fail(e.code(), where + ", field 'spec': " + e.what());
  }
  x.jobs = make_jobs(x.plan);
  if (x.jobs.size() != part.total_jobs)
    fail(ErrorCode::InvalidArgument,
         prefix + "the parts announce " + std::to_string(part.total_jobs) +
             " runs but their specification makes " + std::to_string(x.jobs.size()));
  x.bounds = world_bounds(x.plan, where);
  return x;
}

// Checks every run of part `p` against the plan its description makes (`jobs` its full job list):
// each run is one of its shard's, not already in `filled` (which it then marks), and its curve is
// one a run could give. Throws UsageError naming the file, the line and the field.
void check_part_runs(const ExperimentPlan& plan, const std::vector<Job>& jobs,
                     const std::vector<std::optional<ReturnBounds>>& bounds, const Part& p,
                     std::vector<bool>& filled) {
  for (size_t k = 0; k < p.runs.size(); ++k) {
    const auto& r = p.runs[k];
    const std::string where = "part '" + p.path + "', line " + std::to_string(p.run_lines.at(k));
    if (r.first >= jobs.size() || r.first % p.count != p.shard - 1 || filled[r.first])
      fail(ErrorCode::InvalidArgument, where + ", field 'run': run " + std::to_string(r.first) +
                                           " is not one of its shard's or is repeated");
    const Job& job = jobs[r.first];
    check_part_curve(plan, job, r.second,
                     bounds[job.config * plan.environments.size() + job.environment],
                     where + " (" + describe_job(plan, job) + ")");
    filled[r.first] = true;
  }
}

// --resume: true when `path` already holds shard `cmd.shard` of this experiment, intact (its
// checksums, description, counts and curves hold), so that the shard need not run. False when
// there is no such file, or when it is damaged (said on stderr: the shard runs again and replaces
// it). A part of another experiment at that name is refused (UsageError), not replaced.
bool intact_part_exists(const RunSpec& spec, size_t shard, size_t count, const ExperimentPlan& plan,
                        const std::vector<Job>& all, const std::string& path, const NoteFn& note) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 && errno == ENOENT) return false;
  const auto damaged = [&](const std::string& why) {
    note("--resume: " + why + "; running shard " + std::to_string(shard) + "/" +
         std::to_string(count) + " again");
    return false;
  };
  Part p;
  try {
    p = read_part(path);
  } catch (const Error& e) {
    return damaged(e.what());
  } catch (const std::bad_alloc&) {
    return damaged("part '" + path + "': out of memory reading it");
  }
  if (p.shard != shard || p.count != count)
    return damaged("part '" + path + "' holds shard " + std::to_string(p.shard) + "/" +
                   std::to_string(p.count) + " (renamed?)");
  if (p.spec_lines != serialize_spec(spec) || p.total_jobs != all.size())
    fail(ErrorCode::InvalidArgument,
         "--resume: '" + path + "' is shard " + std::to_string(p.shard) + "/" +
             std::to_string(p.count) +
             " of another experiment (its description differs from these options); "
             "give another --out, or remove the file to run this one");
  try {
    std::vector<bool> filled(all.size(), false);
    check_part_runs(plan, all, world_bounds(plan, "part '" + path + "'"), p, filled);
  } catch (const Error& e) {
    return damaged(e.what());
  }
  return true;
}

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
  if (i < 1 || n < 1 || i > n || n > kMaxShards) return false;
  shard = static_cast<size_t>(i);
  count = static_cast<size_t>(n);
  return part_file_name(shard, count) == name;
}

// STATUS
ShardStatus shard_status(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    fail(ErrorCode::InvalidArgument,
         "status: '" + dir + "' is not a folder (give the --out of the shards)");
  std::map<size_t, std::map<size_t, std::string>> by_count;  // N -> I -> file
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    size_t i = 0, n = 0;
    if (parse_part_name(it->path().filename().string(), i, n)) by_count[n][i] = it->path().string();
  }
  if (ec) fail(ErrorCode::InvalidArgument, "status: cannot list '" + dir + "': " + ec.message());
  if (by_count.empty())
    fail(ErrorCode::InvalidArgument,
         "status: '" + dir + "' holds no part file (part-I-of-N.xsqpart)");
  if (by_count.size() > 1) {
    std::string counts;
    for (const auto& [n, files] : by_count)
      counts += (counts.empty() ? "" : ", ") + std::to_string(files.size()) + " of " +
                std::to_string(n) + " shards";
    fail(ErrorCode::InvalidArgument, "status: '" + dir +
                                         "' holds the parts of sweeps split differently (" +
                                         counts + "); give a folder with the parts of one sweep");
  }
  const size_t count = by_count.begin()->first;
  const auto& files = by_count.begin()->second;

  // Read every part; a part that cannot be read, or holds another shard than its name, is corrupt.
  std::map<size_t, Part> parts;
  std::map<size_t, std::string> corrupt;  // shard -> why
  for (const auto& [i, path] : files) {
    try {
      Part p = read_part(path);
      if (p.shard != i || p.count != count)
        corrupt[i] = "part '" + path + "' holds shard " + std::to_string(p.shard) + "/" +
                     std::to_string(p.count) + " (renamed?)";
      else
        parts.emplace(i, std::move(p));
    } catch (const Error& e) {
      corrupt[i] = e.what();
    } catch (const std::bad_alloc&) {
      corrupt[i] = "part '" + path + "': out of memory reading it";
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
    } catch (const Error& e) {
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
    } catch (const Error& e) {
      corrupt[i] = e.what();
      bad.push_back(i);
    }
  }
  ShardStatus st;
  st.count = count;
  st.done = std::move(done);
  st.missing = std::move(missing);
  st.corrupt = std::move(bad);
  st.why = std::move(corrupt);
  st.experiment = std::move(x);
  if (reference != nullptr) st.spec_lines = reference->spec_lines;
  if (st.experiment) {
    try {
      check_file_digests(st.experiment->spec);
    } catch (const Error& e) {
      st.changed_files = e.what();
    }
  }
  return st;
}

MergedParts merge_parts(const std::vector<std::string>& inputs) {
  // The part files, in argument order (a folder's parts in name order).
  std::vector<std::string> files;
  for (const auto& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(in, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("part-", 0) == 0 && e.path().extension() == ".xsqpart")
          found.push_back(e.path().string());
      }
      std::sort(found.begin(), found.end());
      if (found.empty())
        fail(ErrorCode::InvalidArgument, "merge: no part-*.xsqpart file in '" + in + "'");
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(in, ec)) {
      files.push_back(in);
    } else {
      fail(ErrorCode::InvalidArgument, "merge: '" + in + "' is neither a folder nor a part file");
    }
  }
  std::vector<Part> parts;
  for (const auto& f : files) {
    try {
      parts.push_back(read_part(f));
    } catch (const std::bad_alloc&) {
      fail(ErrorCode::InvalidArgument, "merge: part '" + f + "': out of memory reading it");
    }
  }
  const Part& first = parts.front();
  std::map<size_t, std::string> shards;
  for (const auto& p : parts) {
    if (p.spec_lines != first.spec_lines || p.count != first.count ||
        p.total_jobs != first.total_jobs)
      fail(ErrorCode::InvalidArgument,
           "merge: '" + p.path + "' is a part of another experiment than '" + first.path + "'");
    if (!shards.emplace(p.shard, p.path).second)
      fail(ErrorCode::InvalidArgument, "merge: shard " + std::to_string(p.shard) + "/" +
                                           std::to_string(p.count) + " is given twice ('" +
                                           shards[p.shard] + "' and '" + p.path + "')");
  }
  // As ranges, as `status` prints them: "2-100000", not 99,999 numbers.
  std::vector<size_t> missing;
  for (size_t i = 1; i <= first.count; ++i)
    if (shards.count(i) == 0) missing.push_back(i);
  if (!missing.empty()) {
    const std::string folder =
        inputs.size() == 1 && fs::is_directory(inputs[0]) ? inputs[0] : "PARTS";
    fail(ErrorCode::InvalidArgument,
         "merge: " + std::to_string(missing.size()) + " missing shard(s) " + ranges_text(missing) +
             " of " + std::to_string(first.count) + " (`xsq-experiment status " +
             shell_word(folder) + "` prints the commands that run them)");
  }

  MergedParts merged;
  merged.experiment = experiment_of(first, "merge: ");
  try {
    check_file_digests(merged.experiment.spec);
  } catch (const Error& e) {
    fail(e.code(), "merge: " + std::string(e.what()));
  }
  const ExperimentPlan& plan = merged.experiment.plan;
  const std::vector<Job>& jobs = merged.experiment.jobs;
  const auto& bounds = merged.experiment.bounds;
  std::vector<std::vector<EvalPoint>>& curves = merged.curves;
  curves.resize(jobs.size());
  std::vector<bool> filled(jobs.size(), false);
  for (const auto& p : parts) {
    try {
      check_part_runs(plan, jobs, bounds, p, filled);
    } catch (const Error& e) {
      fail(e.code(), std::string("merge: ") + e.what());
    }
    for (const auto& r : p.runs) curves[r.first] = r.second;
  }
  for (size_t i = 0; i < jobs.size(); ++i)
    if (!filled[i])
      fail(ErrorCode::InvalidArgument,
           "merge: run " + std::to_string(i) + " (" + describe_job(plan, jobs[i]) +
               ") is missing from shard " + std::to_string(i % first.count + 1));
  return merged;
}

}  // namespace xsq
