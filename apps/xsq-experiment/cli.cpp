#include "cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <new>
#include <set>

#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/experiment/outputs.hpp"

namespace xsq_experiment {

namespace {

const char* const kPaperAlgorithms[] = {"q", "qlsmooth_act", "qlsmooth_obs", "qs", "xsq"};

using xsq::check_algorithms;
using xsq::join;
using xsq::parse_uint;
using xsq::reject_duplicates;
using xsq::split_list;

}  // namespace

const char* usage_text() {
  return R"(Usage: xsq-experiment [OPTIONS]
       xsq-experiment merge [--out DIR] [--no-plot] PART...
       xsq-experiment status DIR

Runs the experiment protocol of docs/protocol.md (the paper's Tables 3-5 and Figure 2): every
configuration x environment x algorithm x seed is one run of the training loop, evaluated greedily
along the way; the outputs go to DIR (runs.csv, summary.json, tables.md, curves.png, curves.svg,
maps.png). The same arguments give byte-identical outputs whatever --threads is.

What to run:
  --paper               the paper's set: its scenarios (--env grid:scenario=1, 2 and 3), the
                        algorithms q, qlsmooth_act, qlsmooth_obs, qs and xsq, 20 seeds, 80000
                        steps, evaluation every 500 steps on 21 episodes (options given as well
                        override these)
  --env NAME[:P=V,...]  an environment, by name with its parameters (repeatable: every one is a
                        row group of the tables, labelled by this text), e.g. --env cliffwalking,
                        --env grid:scenario=2 or --env grid:map=my.map,cell_size=2,slip=0.1
                        (default: the paper's three scenarios); --list-envs lists them
  --env-file FILE       any finite MDP from a file (docs/mdp-format.md): --env mdp:file=FILE
  --algorithms LIST     e.g. q,xsq (default: every algorithm of this build)
  --seeds N             seeds 0..N-1 (default: 20)
  --seed-list LIST      explicit seeds and ranges, e.g. 3,7,11 or 100-199
  --steps N             learning steps per run (default: 80000)
  --eval-every N        learning steps between evaluations (default: 500)
  --eval-episodes N     greedy test episodes per evaluation (default: 21)
  --set KEY=VALUE       any agent or environment key (repeatable), e.g. --set env.grid.actions=4
  --grid KEY=V1,V2,...  sweep a key (repeatable): the cross product of all --grid options is run,
                        each configuration labelled "KEY=V, ..." in every output
  --scenario LIST       deprecated: --env grid:scenario=K for each K of LIST (1, 2 or 3)
  --map FILE            deprecated: --env grid:map=FILE
  --cell-size LIST      deprecated: --env grid:[map=FILE,]cell_size=K for each K of LIST
  --stable-window W     first stable maximum over windows of W evaluation points instead of to
                        the end of the curve (default: 0, to the end)
  --failed-step HOW     the step of a failed run (first stable maximum = the minimum return):
                        formula (default: the protocol's metric as it stands, the first point from
                        which the minimum is held, often 0) or budget (the last point's step)
  --reference ALG       the algorithm Table 5 and the paired comparisons compare with
                        (default: xsq when it is run)
  --level SPEC          the level L of "steps to level L" (the first step after which a run's
                        curve never drops below L): default (optimum - 1 % of (optimum - failure
                        return) where the environment has an exact optimum, else its reference
                        return, else none), none, a number (every environment), or optimum-D

How to run it:
  --threads N           worker threads (default: every core)
  --out DIR             output folder (default: results); written beside it as
                        DIR.partial-<pid> and swapped in atomically when complete. An existing
                        DIR must be empty or hold this tool's summary.json (else refused, as
                        are / and mount points)
  --no-plot             do not draw the figures (needs python3 with matplotlib)
  --shard I/N           run only the I-th of N slices of the job list and write its part
                        DIR/part-I-of-N.xsqpart; combine the parts with `merge`
  --resume              with --shard: when DIR already holds the shard's intact part (its
                        checksums, description and curves hold), keep it and run nothing; a
                        damaged one is run again, a part of another experiment refused (exit 2)
  --characterise        run nothing: print each environment's similarity structure (every
                        configuration's similarity, at its xsq.delta and gamma; docs/similarity.md)
  --list-algorithms     print the algorithms of this build, one a line
  --list-keys           print the configuration keys (--set, --grid) with defaults and meanings
  --list-envs           print the environments of this build with their parameters
  --keys-reference      print the reference of every key (Markdown: keys.md of the build)
  -h, --help            this text
  --version             print the version and exit

merge PART...           combine the parts written by --shard (folders holding part files, or
                        the files) into the outputs a single run would have written; a part
                        whose checksum, description, counts, steps or returns do not hold is
                        refused (exit 2, naming the file, line and field); an incomplete set
                        is refused naming the missing shards
status DIR              list the shards of the parts in DIR: done, missing and corrupt (with
                        the reason), and the commands that run the missing ones and merge; exit
                        0 when every shard is done, 1 when some are missing or corrupt

Exit status: 0 done, 1 a run or an output failed, 2 bad arguments (nothing is written).
)";
}

namespace {

// The most seeds one experiment takes, by --seeds or --seed-list.
constexpr uint64_t kMaxSeeds = 1000000;

Command parse(int argc, char** argv) {
  Command cmd;
  std::vector<std::string> args(argv + 1, argv + argc);
  size_t i = 0;
  if (!args.empty() && args[0] == "merge") {
    cmd.mode = Command::Mode::Merge;
    i = 1;
  } else if (!args.empty() && args[0] == "status") {
    for (size_t k = 1; k < args.size(); ++k)
      if (args[k] == "-h" || args[k] == "--help") {
        cmd.mode = Command::Mode::Help;
        return cmd;
      }
    if (args.size() != 2 || args[1].empty() || args[1].rfind('-', 0) == 0)
      throw UsageError("status takes one folder of parts: xsq-experiment status DIR");
    cmd.mode = Command::Mode::Status;
    cmd.inputs.push_back(args[1]);
    return cmd;
  }
  bool paper = false;
  bool have_scenario = false, have_algorithms = false, have_seeds = false, have_cells = false;
  std::string scenario_text, cells_text, algorithms_text, reference_text, map_path;
  bool have_reference = false;

  while (i < args.size()) {
    std::string arg = args[i++];
    std::string value;
    bool inline_value = false;
    if (arg.rfind("--", 0) == 0) {
      const auto eq = arg.find('=');
      if (eq != std::string::npos) {
        value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
        inline_value = true;
      }
    }
    const auto take = [&]() -> std::string {
      if (inline_value) return value;
      if (i >= args.size()) throw UsageError(arg + " needs a value");
      return args[i++];
    };
    const auto flag = [&]() {
      if (inline_value) throw UsageError(arg + " takes no value");
    };
    const auto run_only = [&]() {
      if (cmd.mode == Command::Mode::Merge)
        throw UsageError(arg + " is not an option of merge (the parts fix the experiment)");
    };

    if (arg == "-h" || arg == "--help") {
      cmd.mode = Command::Mode::Help;
      return cmd;
    } else if (arg == "--version") {
      cmd.mode = Command::Mode::Version;
      return cmd;
    } else if (arg == "--list-algorithms") {
      cmd.mode = Command::Mode::ListAlgorithms;
      return cmd;
    } else if (arg == "--list-keys") {
      cmd.mode = Command::Mode::ListKeys;
      return cmd;
    } else if (arg == "--list-envs") {
      cmd.mode = Command::Mode::ListEnvs;
      return cmd;
    } else if (arg == "--keys-reference") {
      cmd.mode = Command::Mode::KeysReference;
      return cmd;
    } else if (arg == "--characterise") {
      run_only();
      flag();
      cmd.mode = Command::Mode::Characterise;
    } else if (arg == "--env" || arg == "--env-file") {
      run_only();
      std::string text = take();
      if (text.empty()) throw UsageError(arg + " needs a value");
      if (arg == "--env-file") text = "mdp:file=" + text;
      cmd.spec.environments.push_back(text);
    } else if (arg == "--out") {
      cmd.out = take();
      if (cmd.out.empty()) throw UsageError("--out needs a folder name");
    } else if (arg == "--no-plot") {
      flag();
      cmd.plot = false;
    } else if (arg == "--threads") {
      run_only();
      cmd.threads = parse_uint(take(), "--threads", 1, 4096);
    } else if (arg == "--paper") {
      run_only();
      flag();
      paper = true;
    } else if (arg == "--scenario" || arg == "--scenarios") {
      run_only();
      scenario_text = take();
      have_scenario = true;
    } else if (arg == "--cell-size") {
      run_only();
      cells_text = take();
      have_cells = true;
    } else if (arg == "--algorithms" || arg == "--algorithm") {
      run_only();
      algorithms_text = take();
      have_algorithms = true;
    } else if (arg == "--seeds") {
      run_only();
      if (have_seeds) throw UsageError("give the seeds once, with --seeds or --seed-list");
      const uint64_t n = parse_uint(take(), "--seeds", 1, kMaxSeeds);
      for (uint64_t s = 0; s < n; ++s) cmd.spec.seeds.push_back(s);
      have_seeds = true;
    } else if (arg == "--seed-list") {
      run_only();
      if (have_seeds) throw UsageError("give the seeds once, with --seeds or --seed-list");
      for (const auto& s : split_list(take(), "--seed-list")) {
        const size_t dash = s.find('-', 1);  // an element "A-B" is the seeds A..B
        const uint64_t max = std::numeric_limits<uint64_t>::max();
        const uint64_t lo = parse_uint(s.substr(0, dash), "--seed-list", 0, max);
        const uint64_t hi =
            dash == std::string::npos ? lo : parse_uint(s.substr(dash + 1), "--seed-list", 0, max);
        if (hi < lo) throw UsageError("--seed-list: the range '" + s + "' ends before it starts");
        if (hi - lo >= kMaxSeeds - cmd.spec.seeds.size())
          throw UsageError("--seed-list: more than " + std::to_string(kMaxSeeds) + " seeds");
        for (uint64_t v = lo;; ++v) {
          cmd.spec.seeds.push_back(v);
          if (v == hi) break;
        }
      }
      reject_duplicates(cmd.spec.seeds, "--seed-list");
      have_seeds = true;
    } else if (arg == "--steps") {
      run_only();
      cmd.spec.steps = static_cast<int64_t>(parse_uint(take(), "--steps", 0, 1000000000000ULL));
    } else if (arg == "--eval-every") {
      run_only();
      cmd.spec.eval_every =
          static_cast<int64_t>(parse_uint(take(), "--eval-every", 1, 1000000000000ULL));
    } else if (arg == "--eval-episodes") {
      run_only();
      cmd.spec.eval_episodes =
          static_cast<int64_t>(parse_uint(take(), "--eval-episodes", 1, 1000000));
    } else if (arg == "--set") {
      run_only();
      cmd.spec.sets.push_back(take());
    } else if (arg == "--grid") {
      run_only();
      cmd.spec.grids.push_back(take());
    } else if (arg == "--map") {
      run_only();
      map_path = take();
      if (map_path.empty()) throw UsageError("--map needs a file name");
    } else if (arg == "--stable-window") {
      run_only();
      cmd.spec.stable_window = parse_uint(take(), "--stable-window", 0, 1000000000);
    } else if (arg == "--failed-step") {
      run_only();
      cmd.spec.failed_step = take();
      if (cmd.spec.failed_step != "formula" && cmd.spec.failed_step != "budget")
        throw UsageError("--failed-step takes 'formula' or 'budget', not '" + cmd.spec.failed_step +
                         "'");
    } else if (arg == "--reference") {
      run_only();
      reference_text = take();
      have_reference = true;
    } else if (arg == "--level") {
      run_only();
      cmd.spec.level = xsq::level_spec_text(xsq::parse_level_spec(take()));
    } else if (arg == "--resume") {
      run_only();
      flag();
      cmd.resume = true;
    } else if (arg == "--shard") {
      run_only();
      const std::string text = take();
      const auto slash = text.find('/');
      if (slash == std::string::npos) throw UsageError("--shard takes I/N, not '" + text + "'");
      cmd.shard_count = parse_uint(text.substr(slash + 1), "--shard N", 1, xsq::kMaxShards);
      cmd.shard = parse_uint(text.substr(0, slash), "--shard I", 1, cmd.shard_count);
    } else if (arg.rfind('-', 0) == 0 && arg.size() > 1) {
      throw UsageError("unknown option '" + arg + "'");
    } else if (cmd.mode == Command::Mode::Merge) {
      cmd.inputs.push_back(arg);
    } else {
      throw UsageError("unexpected argument '" + arg + "'");
    }
  }

  if (cmd.mode == Command::Mode::Merge) {
    if (cmd.inputs.empty()) throw UsageError("merge needs the part folders or files to combine");
    return cmd;
  }

  RunSpec& spec = cmd.spec;
  // The grid world's old options, spelled as environments ("grid:scenario=K", "grid:map=FILE,
  // cell_size=K") after the --env ones.
  if (have_scenario && have_cells)
    throw UsageError("give the scenarios once, with --scenario (built-in map) or --cell-size");
  if (!map_path.empty() && have_scenario)
    throw UsageError("--scenario names the built-in scenarios; with --map give --cell-size");
  const auto deprecated = [](const std::string& option, const std::string& instead) {
    std::cerr << "xsq-experiment: note: " << option << " is deprecated: use " << instead << "\n";
  };
  if (have_scenario) {
    deprecated("--scenario", "--env grid:scenario=K");
    const auto list = split_list(scenario_text, "--scenario");
    std::vector<uint64_t> ks;
    ks.reserve(list.size());
    for (const auto& k : list) ks.push_back(parse_uint(k, "--scenario", 1, 3));
    reject_duplicates(ks, "--scenario");
    for (const auto k : ks) spec.environments.push_back("grid:scenario=" + std::to_string(k));
  } else if (have_cells || !map_path.empty()) {
    if (!map_path.empty()) deprecated("--map", "--env grid:map=FILE");
    if (have_cells)
      deprecated("--cell-size",
                 map_path.empty() ? "--env grid:cell_size=K" : "--env grid:map=FILE,cell_size=K");
    const std::string map = map_path.empty() ? "" : "map=" + map_path;
    if (!have_cells) {
      spec.environments.push_back("grid:" + map);
    } else {
      std::vector<uint64_t> ks;
      for (const auto& k : split_list(cells_text, "--cell-size"))
        ks.push_back(parse_uint(k, "--cell-size", 1, 1000));
      reject_duplicates(ks, "--cell-size");
      for (const auto k : ks)
        spec.environments.push_back("grid:" + map + (map.empty() ? "" : ",") +
                                    "cell_size=" + std::to_string(k));
    }
  }
  if (spec.environments.empty()) spec.environments = xsq::paper_environments();
  reject_duplicates(spec.environments, "--env");
  // The files they read, by content (a part of a sweep whose map changed is another experiment's).
  spec.files = as_usage_error([&] { return xsq::file_digests(spec); });

  if (have_algorithms) {
    spec.algorithms = split_list(algorithms_text, "--algorithms");
  } else if (paper) {
    spec.algorithms.assign(std::begin(kPaperAlgorithms), std::end(kPaperAlgorithms));
  } else {
    spec.algorithms = xsq::agent_algorithms();
  }
  check_algorithms(spec.algorithms);

  if (!have_seeds)
    for (uint64_t s = 0; s < 20; ++s) spec.seeds.push_back(s);

  if (have_reference) {
    bool run = false;
    for (const auto& a : spec.algorithms) run = run || a == reference_text;
    if (!run)
      throw UsageError("--reference: '" + reference_text + "' is not one of --algorithms (" +
                       join(spec.algorithms, ", ") + ")");
    spec.reference = reference_text;
  } else {
    for (const auto& a : spec.algorithms)
      if (a == "xsq") spec.reference = "xsq";
  }

  if (cmd.shard_count > 0 && cmd.shard == 0) throw UsageError("--shard takes I/N");
  if (cmd.resume && cmd.shard_count == 0)
    throw UsageError(
        "--resume keeps a shard's part that is already written: give it with "
        "--shard I/N");
  return cmd;
}

template <typename T>
std::string join_numbers(const std::vector<T>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + std::to_string(x);
  return s;
}

}  // namespace

std::vector<std::string> command_line_of(const RunSpec& spec) {
  std::vector<std::string> a;
  const auto add = [&](const char* option, const std::string& value) {
    a.emplace_back(option);
    a.push_back(value);
  };
  for (const auto& e : spec.environments) add("--env", e);
  add("--algorithms", join(spec.algorithms, ","));
  bool consecutive = true;
  for (size_t k = 0; k < spec.seeds.size(); ++k) consecutive = consecutive && spec.seeds[k] == k;
  if (consecutive)
    add("--seeds", std::to_string(spec.seeds.size()));
  else
    add("--seed-list", join_numbers(spec.seeds));
  const RunSpec defaults;
  if (spec.steps != defaults.steps) add("--steps", std::to_string(spec.steps));
  if (spec.eval_every != defaults.eval_every) add("--eval-every", std::to_string(spec.eval_every));
  if (spec.eval_episodes != defaults.eval_episodes)
    add("--eval-episodes", std::to_string(spec.eval_episodes));
  for (const auto& s : spec.sets) add("--set", s);
  for (const auto& g : spec.grids) add("--grid", g);
  if (spec.stable_window != defaults.stable_window)
    add("--stable-window", std::to_string(spec.stable_window));
  if (spec.failed_step != defaults.failed_step) add("--failed-step", spec.failed_step);
  if (spec.level != defaults.level) add("--level", spec.level);
  // The default reference is xsq when it is run.
  const bool runs_xsq =
      std::find(spec.algorithms.begin(), spec.algorithms.end(), "xsq") != spec.algorithms.end();
  if (!spec.reference.empty() && spec.reference != (runs_xsq ? "xsq" : ""))
    add("--reference", spec.reference);
  return a;
}

Command parse_command_line(int argc, char** argv) {
  return as_usage_error([&] { return parse(argc, argv); });
}

}  // namespace xsq_experiment
