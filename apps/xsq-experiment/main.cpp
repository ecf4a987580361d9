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
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/similarity_structure.hpp"
#include "xsq/core/text_file.hpp"
#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/outputs.hpp"
#include "xsq/experiment/paper.hpp"
#include "xsq/experiment/pool.hpp"
#include "xsq/experiment/reference.hpp"
#include "xsq/experiment/spec.hpp"
#include "xsq/experiment/sweep.hpp"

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

// The sweep functions' notes, on stderr.
void say(const std::string& line) {
  std::cerr << "xsq-experiment: " << line << "\n";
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
    xsq::commit(staging, out, say);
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

// --characterise: per configuration and environment, the similarity structure under the
// configuration's similarity at its xsq.delta (the threshold a step starts from) and gamma, as a
// Markdown table on stdout.
int characterise(const Command& cmd) {
  const xsq::ExperimentPlan plan =
      reading_inputs([&] { return as_usage_error([&] { return xsq::build_plan(cmd.spec); }); });
  const xsq::SimilarityFactory factory = similarity_factory();
  const auto opt = [](const std::optional<double>& v) {
    char buf[32];
    if (!v) return std::string("n/a");
    std::snprintf(buf, sizeof buf, "%.4f", *v);
    return std::string(buf);
  };
  std::cout << "| configuration | environment | similarity | delta | pairs | similar pairs | "
               "mean neighbours | isolated pairs | value gap | action agreement |\n"
            << "|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (size_t c = 0; c < plan.configs.size(); ++c)
    for (size_t e = 0; e < plan.environments.size(); ++e) {
      const std::string where = "environment '" + plan.environments[e].label + "'";
      const xsq::SimilarityStructure r = as_usage_error([&] {
        const xsq::Config cfg = xsq::world_config(plan, c, e);
        const std::unique_ptr<xsq::Environment> world = xsq::make_world(plan, c, e);
        if (world->model() == nullptr)
          xsq::fail(xsq::ErrorCode::InvalidArgument,
                    where + ": no exact model, so no similarity structure (Q* is needed)");
        const auto f = factory(cfg.get_string("similarity"), cfg.get_string("similarity.params"));
        return xsq::similarity_structure(*world, *f, cfg.get_double("xsq.delta"),
                                         cfg.get_double("gamma"));
      });
      const xsq::Config cfg = xsq::world_config(plan, c, e);
      char mean[32];
      std::snprintf(mean, sizeof mean, "%.2f", r.mean_neighbours);
      std::cout << "| " << plan.configs[c].label << " | `" << plan.environments[e].label << "` | "
                << cfg.get_string("similarity") << " | " << opt(r.threshold) << " | " << r.pairs
                << " | " << r.similar_pairs << " | " << mean << " | " << r.isolated_pairs << " | "
                << opt(r.value_gap) << " | " << opt(r.action_agreement) << " |\n";
    }
  return 0;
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

  const std::string out = xsq::normalized_out(cmd.out);
  std::string staging;
  std::string part_path;
  if (cmd.shard_count > 0) {
    as_usage_error([&] { xsq::prepare_shard_folder(out); });
    const std::string name = part_file_name(cmd.shard, cmd.shard_count);
    xsq::remove_stale(out, "." + name + ".tmp-", say);
    part_path = (fs::path(out) / name).string();
    // Before any run: a FIFO, device, folder or symbolic link there is not replaced.
    as_usage_error([&] { xsq::check_replaceable(part_path, ""); });
    if (cmd.resume && as_usage_error([&] {
          return xsq::intact_part_exists(cmd.spec, cmd.shard, cmd.shard_count, plan, all, part_path,
                                         say);
        })) {
      std::cerr << "xsq-experiment: shard " << cmd.shard << "/" << cmd.shard_count
                << " is already done: " << part_path << " is intact (" << jobs.size()
                << " runs); nothing to run (--resume)\n";
      std::cout << "xsq-experiment: kept " << part_path
                << "; when every shard is done: xsq-experiment merge --out RESULTS " << out << "\n";
      return 0;
    }
  } else {
    staging = as_usage_error([&] { return xsq::make_staging(out, say); });
  }

  std::cerr << "xsq-experiment: " << jobs.size() << " runs";
  if (cmd.shard_count > 0)
    std::cerr << " (shard " << cmd.shard << "/" << cmd.shard_count << " of " << all.size() << ")";
  std::cerr << ": " << plan.configs.size() << " configuration(s) x " << plan.environments.size()
            << " environment(s) x " << plan.algorithms.size() << " algorithm(s) x "
            << plan.seeds.size() << " seed(s), " << cmd.spec.steps << " steps each, on "
            << std::min(threads, std::max<size_t>(1, jobs.size())) << " thread(s)\n";

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<xsq::EvalPoint>> curves;
  try {
    curves = xsq::run_jobs(plan, jobs, threads, factory);
  } catch (const xsq::RunError& e) {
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
  // A run whose curve merge would refuse (a value that is not finite or outside the returns its
  // environment can give) is a failed run, with or without --shard: no part, no outputs.
  try {
    const auto bounds = xsq::world_bounds(plan, "the plan");
    for (size_t i = 0; i < jobs.size(); ++i)
      xsq::check_part_curve(plan, jobs[i], curves[i],
                            bounds[jobs[i].config * plan.environments.size() + jobs[i].environment],
                            "run failed (" + xsq::describe_job(plan, jobs[i]) + "): its curve");
  } catch (const xsq::Error& e) {
    std::error_code ec;
    if (!staging.empty()) fs::remove_all(staging, ec);
    std::cerr << "xsq-experiment: " << e.what() << "\n";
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
    } catch (const std::bad_alloc&) {
      std::cerr << "xsq-experiment: cannot write part '" << part_path
                << "': out of memory; the file is unchanged\n";
      return 1;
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

// `xsq-experiment status DIR`: the shards of the parts in DIR, done, missing and corrupt, and the
// commands that run the missing ones (with the options the parts' description gives back) and
// merge them. Exit 0 when every shard is done, 1 when some are missing or corrupt.
int status(const Command& cmd) {
  const std::string dir = cmd.inputs.at(0);
  const xsq::ShardStatus st =
      reading_inputs([&] { return as_usage_error([&] { return xsq::shard_status(dir); }); });
  const size_t count = st.count;
  const std::optional<xsq::PartExperiment>& x = st.experiment;
  const auto& done = st.done;
  const auto& missing = st.missing;
  const auto& bad = st.corrupt;
  const auto& corrupt = st.why;
  std::cout << dir << ": " << count << " shard(s)";
  if (x)
    std::cout << " of " << x->jobs.size() << " runs (" << x->plan.configs.size()
              << " configuration(s) x " << x->plan.environments.size() << " environment(s) x "
              << x->plan.algorithms.size() << " algorithm(s) x " << x->plan.seeds.size()
              << " seed(s), " << x->spec.steps << " steps each)";
  std::cout << "\n";
  const auto line = [](const char* what, const std::vector<size_t>& v) {
    std::cout << "  " << what << v.size() << (v.empty() ? "" : ": " + xsq::ranges_text(v)) << "\n";
  };
  line("done:    ", done);
  line("missing: ", missing);
  line("corrupt: ", bad);
  for (const auto& [i, why] : corrupt) std::cout << "    shard " << i << ": " << why << "\n";
  const std::string merge_line =
      "  xsq-experiment merge --out RESULTS " + xsq::shell_word(dir) + "\n";
  if (!st.changed_files.empty())
    std::cout << "note: " << st.changed_files
              << ": merge refuses these parts; run the sweep again with the file as it was, or "
                 "every shard anew into another folder\n";
  if (missing.empty() && bad.empty()) {
    if (!st.changed_files.empty()) return 1;
    std::cout << "every shard is done; merge them:\n" << merge_line;
    return 0;
  }
  std::vector<size_t> todo = missing;
  todo.insert(todo.end(), bad.begin(), bad.end());
  std::sort(todo.begin(), todo.end());
  std::string options = "OPTIONS";
  if (x) {
    const std::vector<std::string> args = command_line_of(x->spec);
    options = xsq::shell_words(args);
    // The options must give the parts' description back (a --map or MDP file is read again).
    std::vector<std::string> argv_text = {"xsq-experiment"};
    argv_text.insert(argv_text.end(), args.begin(), args.end());
    for (const char* a : {"--shard", "1/1", "--out", "x"}) argv_text.emplace_back(a);
    std::vector<char*> argv;
    argv.reserve(argv_text.size());
    for (auto& a : argv_text) argv.push_back(a.data());
    bool same = false;
    try {
      same =
          xsq::serialize_spec(
              parse_command_line(static_cast<int>(argv.size()), argv.data()).spec) == st.spec_lines;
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
              << xsq::shell_word(dir) << " --resume\n";
  } else {
    // The shards as shell words: "1 $(seq 3 40)" for "1,3-40".
    std::cout << "  for i in";
    std::stringstream items(xsq::ranges_text(todo));
    for (std::string item; std::getline(items, item, ',');) {
      const auto dash = item.find('-');
      std::cout << " "
                << (dash == std::string::npos
                        ? item
                        : "$(seq " + item.substr(0, dash) + " " + item.substr(dash + 1) + ")");
    }
    std::cout << "; do xsq-experiment " << options << " --shard \"$i/" << n << "\" --out "
              << xsq::shell_word(dir) << " --resume; done\n";
  }
  std::cout << "or as a Slurm job array (slurm_array.sh, installed beside this program's "
               "README):\n"
            << "  TASKS=" << xsq::ranges_text(todo) << " PARTS=" << xsq::shell_word(dir)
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
  const xsq::MergedParts merged = as_usage_error([&] { return xsq::merge_parts(cmd.inputs); });
  const RunSpec& spec = merged.experiment.spec;
  const xsq::ExperimentPlan& plan = merged.experiment.plan;
  const std::vector<xsq::Job>& jobs = merged.experiment.jobs;
  const auto& curves = merged.curves;
  const xsq::PaperFigures paper = as_usage_error(load_paper_figures);
  const std::string out = xsq::normalized_out(cmd.out);
  const std::string staging = as_usage_error([&] { return xsq::make_staging(out, say); });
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
      case Command::Mode::KeysReference:
        std::cout << xsq::keys_reference_markdown();
        return 0;
      case Command::Mode::Merge:
        return merge(cmd);
      case Command::Mode::Status:
        return status(cmd);
      case Command::Mode::Run:
        return run(cmd);
      case Command::Mode::Characterise:
        return characterise(cmd);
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
