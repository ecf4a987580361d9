#include "cli.hpp"

#include <cerrno>
#include <cstdlib>
#include <limits>
#include <set>

#include "xsq/core/agent.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"

namespace xsq_experiment {

namespace {

const char* const kPaperAlgorithms[] = {"q", "qlsmooth_act", "qlsmooth_obs", "qs", "xsq"};

// Keys the runner sets from its own options; --set/--grid may not set them.
const char* owned_option(const std::string& key) {
  if (key == "train.steps") return "--steps";
  if (key == "train.eval_every") return "--eval-every";
  if (key == "train.eval_episodes") return "--eval-episodes";
  if (key == "train.seed") return "--seeds or --seed-list";
  return nullptr;
}

std::vector<std::string> split_list(const std::string& text, const std::string& option) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto first = item.find_first_not_of(" \t");
    const auto last = item.find_last_not_of(" \t");
    item = first == std::string::npos ? std::string() : item.substr(first, last - first + 1);
    if (item.empty()) throw UsageError(option + ": empty item in the list '" + text + "'");
    out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

uint64_t parse_uint(const std::string& text, const std::string& option, uint64_t min,
                    uint64_t max) {
  errno = 0;
  char* end = nullptr;
  const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  const unsigned long long v = digits ? std::strtoull(text.c_str(), &end, 10) : 0;
  if (!digits || errno == ERANGE || v < min || v > max)
    throw UsageError(option + " takes an integer in [" + std::to_string(min) + ", " +
                     std::to_string(max) + "], not '" + text + "'");
  return v;
}

template <typename T>
void reject_duplicates(const std::vector<T>& items, const std::string& option) {
  std::set<T> seen;
  for (const auto& i : items) {
    if (!seen.insert(i).second) {
      if constexpr (std::is_same_v<T, std::string>) {
        throw UsageError(option + ": '" + i + "' is given twice");
      } else {
        throw UsageError(option + ": " + std::to_string(i) + " is given twice");
      }
    }
  }
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

template <typename T>
std::string join_numbers(const std::vector<T>& v) {
  std::string out;
  for (const auto& x : v) out += (out.empty() ? "" : ",") + std::to_string(x);
  return out;
}

void check_algorithms(const std::vector<std::string>& algorithms) {
  const auto& known = xsq::agent_algorithms();
  for (const auto& a : algorithms) {
    bool found = false;
    for (const auto& k : known) found = found || k == a;
    if (!found)
      throw UsageError("--algorithms: unknown algorithm '" + a +
                       "' (this build knows: " + join(known, ", ") + ")");
  }
  reject_duplicates(algorithms, "--algorithms");
}

}  // namespace

const char* usage_text() {
  return R"(Usage: xsq-experiment [OPTIONS]
       xsq-experiment merge [--out DIR] [--no-plot] PART...

Runs the experiment protocol of SPEC.md section 5 (the paper's Tables 3-5 and Figure 2): every
configuration x scenario x algorithm x seed is one run of the training loop, evaluated greedily
along the way; the outputs go to DIR (runs.csv, summary.json, tables.md, curves.png, curves.svg,
maps.png). The same arguments give byte-identical outputs whatever --threads is.

What to run:
  --paper               the paper's set: scenarios 1,2,3, the algorithms q, qlsmooth_act,
                        qlsmooth_obs, qs and xsq, 20 seeds, 80000 steps, evaluation every 500
                        steps on 21 episodes (options given as well override these)
  --scenario LIST       built-in scenarios, e.g. 1,2,3 (default: 1,2,3)
  --algorithms LIST     e.g. q,xsq (default: every algorithm of this build)
  --seeds N             seeds 0..N-1 (default: 20)
  --seed-list LIST      explicit seeds, e.g. 3,7,11
  --steps N             learning steps per run (default: 80000)
  --eval-every N        learning steps between evaluations (default: 500)
  --eval-episodes N     greedy test episodes per evaluation (default: 21)
  --set KEY=VALUE       any agent or environment key (repeatable), e.g. --set env.actions=4
  --grid KEY=V1,V2,...  sweep a key (repeatable): the cross product of all --grid options is run,
                        each configuration labelled "KEY=V, ..." in every output
  --map FILE            a base map file instead of the built-in one (SPEC.md section 4)
  --cell-size LIST      the scenarios as cell sizes of the map, e.g. 1,2 (default with --map: 1)
  --stable-window W     first stable maximum over windows of W evaluation points instead of to
                        the end of the curve (default: 0, to the end)
  --failed-step HOW     the step of a failed run (first stable maximum = the minimum return):
                        formula (default: SPEC.md's metric as it stands, the first point from
                        which the minimum is held, often 0) or budget (the last point's step)
  --reference ALG       the algorithm Table 5 compares with (default: xsq when it is run)

How to run it:
  --threads N           worker threads (default: every core)
  --out DIR             output folder (default: results); written under a temporary name and
                        renamed when complete
  --no-plot             do not draw the figures (needs python3 with matplotlib)
  --shard I/N           run only the I-th of N slices of the job list and write its part
                        DIR/part-I-of-N.xsqpart; combine the parts with `merge`
  --list-algorithms     print the algorithms of this build, one a line
  --list-keys           print the configuration keys (--set, --grid) with defaults and meanings
  -h, --help            this text

merge PART...           combine the parts written by --shard (folders holding part files, or
                        the files) into the outputs a single run would have written

Exit status: 0 done, 1 a run or an output failed, 2 bad arguments (nothing is written).
)";
}

Command parse_command_line(int argc, char** argv) {
  Command cmd;
  std::vector<std::string> args(argv + 1, argv + argc);
  size_t i = 0;
  if (!args.empty() && args[0] == "merge") {
    cmd.mode = Command::Mode::Merge;
    i = 1;
  }
  bool paper = false;
  bool have_scenario = false, have_algorithms = false, have_seeds = false, have_cells = false;
  std::string scenario_text, cells_text, algorithms_text, reference_text;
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
    } else if (arg == "--list-algorithms") {
      cmd.mode = Command::Mode::ListAlgorithms;
      return cmd;
    } else if (arg == "--list-keys") {
      cmd.mode = Command::Mode::ListKeys;
      return cmd;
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
      const uint64_t n = parse_uint(take(), "--seeds", 1, 1000000);
      for (uint64_t s = 0; s < n; ++s) cmd.spec.seeds.push_back(s);
      have_seeds = true;
    } else if (arg == "--seed-list") {
      run_only();
      if (have_seeds) throw UsageError("give the seeds once, with --seeds or --seed-list");
      for (const auto& s : split_list(take(), "--seed-list"))
        cmd.spec.seeds.push_back(
            parse_uint(s, "--seed-list", 0, std::numeric_limits<uint64_t>::max()));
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
      cmd.spec.map_path = take();
      if (cmd.spec.map_path.empty()) throw UsageError("--map needs a file name");
      cmd.spec.builtin_map = false;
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
    } else if (arg == "--shard") {
      run_only();
      const std::string text = take();
      const auto slash = text.find('/');
      if (slash == std::string::npos) throw UsageError("--shard takes I/N, not '" + text + "'");
      cmd.shard_count = parse_uint(text.substr(slash + 1), "--shard N", 1, 100000);
      cmd.shard = parse_uint(text.substr(0, slash), "--shard I", 1, cmd.shard_count);
    } else if (arg.rfind("-", 0) == 0 && arg.size() > 1) {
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
  // Scenarios: cell sizes of the base map.
  if (have_scenario && have_cells)
    throw UsageError("give the scenarios once, with --scenario (built-in map) or --cell-size");
  if (!spec.builtin_map && have_scenario)
    throw UsageError("--scenario names the built-in scenarios; with --map give --cell-size");
  if (have_scenario) {
    for (const auto& s : split_list(scenario_text, "--scenario"))
      spec.scenarios.push_back(static_cast<int32_t>(parse_uint(s, "--scenario", 1, 3)));
  } else if (have_cells) {
    for (const auto& s : split_list(cells_text, "--cell-size"))
      spec.scenarios.push_back(static_cast<int32_t>(parse_uint(s, "--cell-size", 1, 1000)));
  } else if (spec.builtin_map) {
    spec.scenarios = {1, 2, 3};
  } else {
    spec.scenarios = {1};
  }
  reject_duplicates(spec.scenarios, have_cells ? "--cell-size" : "--scenario");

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

  if (!spec.builtin_map) {
    try {
      spec.map_text = xsq::GridMap::load(spec.map_path).to_string();
    } catch (const xsq::Error& e) {
      throw UsageError(std::string("--map: ") + e.what());
    }
  } else {
    spec.map_text = xsq::builtin_base_map();
  }
  if (cmd.shard_count > 0 && cmd.shard == 0) throw UsageError("--shard takes I/N");
  return cmd;
}

xsq::ExperimentPlan build_plan(const RunSpec& spec) {
  xsq::ExperimentPlan plan;
  try {
    plan.map = xsq::GridMap::parse(spec.map_text, spec.builtin_map ? "<builtin>" : spec.map_path);
  } catch (const xsq::Error& e) {
    throw UsageError(std::string("--map: ") + e.what());
  }
  plan.builtin_map = spec.builtin_map;
  plan.map_name = spec.builtin_map ? "builtin" : spec.map_path;
  plan.scenarios = spec.scenarios;
  plan.algorithms = spec.algorithms;
  plan.seeds = spec.seeds;
  plan.stable_window = spec.stable_window;
  if (spec.failed_step == "formula") {
    plan.failed_step = xsq::FailedStep::Formula;
  } else if (spec.failed_step == "budget") {
    plan.failed_step = xsq::FailedStep::Budget;
  } else {
    throw UsageError("--failed-step takes 'formula' or 'budget', not '" + spec.failed_step + "'");
  }

  xsq::Config base;
  base.set("train.steps", spec.steps);
  base.set("train.eval_every", spec.eval_every);
  base.set("train.eval_episodes", spec.eval_episodes);
  std::set<std::string> set_keys;
  for (const auto& a : spec.sets) {
    const auto eq = a.find('=');
    const std::string key = eq == std::string::npos ? a : a.substr(0, eq);
    if (const char* opt = owned_option(key))
      throw UsageError("--set " + a + ": '" + key + "' is set with " + opt);
    try {
      base.set_assignment(a);
    } catch (const xsq::Error& e) {
      throw UsageError("--set " + a + ": " + e.what());
    }
    set_keys.insert(key);
  }
  std::vector<xsq::SweepAxis> axes;
  for (const auto& g : spec.grids) {
    try {
      axes.push_back(xsq::parse_sweep_axis(g));
    } catch (const xsq::Error& e) {
      throw UsageError("--grid " + g + ": " + e.what());
    }
    const std::string& key = axes.back().key;
    if (const char* opt = owned_option(key))
      throw UsageError("--grid " + g + ": '" + key + "' is set with " + opt);
    if (set_keys.count(key) != 0)
      throw UsageError("--grid " + g + ": '" + key + "' is also given with --set");
  }
  try {
    plan.configs = xsq::expand_sweep(base, axes);
  } catch (const xsq::Error& e) {
    throw UsageError(std::string("--grid: ") + e.what());
  }
  return plan;
}

std::string escape(const std::string& text) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : text) {
    if (c <= ' ' || c == '%' || c >= 0x7f) {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

std::string unescape(const std::string& text) {
  std::string out;
  const auto digit = [&](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    throw UsageError("bad escape in '" + text + "'");
  };
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 2 >= text.size()) throw UsageError("bad escape in '" + text + "'");
    out += static_cast<char>(digit(text[i + 1]) * 16 + digit(text[i + 2]));
    i += 2;
  }
  return out;
}

std::vector<std::string> serialize_spec(const RunSpec& spec) {
  std::vector<std::string> lines;
  const auto add = [&](const std::string& key, const std::string& value) {
    lines.push_back(key + " " + escape(value));
  };
  add("scenarios", join_numbers(spec.scenarios));
  add("algorithms", join(spec.algorithms, ","));
  add("seeds", join_numbers(spec.seeds));
  add("steps", std::to_string(spec.steps));
  add("eval_every", std::to_string(spec.eval_every));
  add("eval_episodes", std::to_string(spec.eval_episodes));
  for (const auto& s : spec.sets) add("set", s);
  for (const auto& g : spec.grids) add("grid", g);
  add("map", spec.builtin_map ? "builtin" : "file");
  add("map_path", spec.map_path);
  add("map_text", spec.map_text);
  add("stable_window", std::to_string(spec.stable_window));
  add("failed_step", spec.failed_step);
  add("reference", spec.reference);
  return lines;
}

RunSpec deserialize_spec(const std::vector<std::string>& lines) {
  RunSpec spec;
  std::set<std::string> seen;
  const auto number = [](const std::string& v, const std::string& key) {
    return parse_uint(v, "part field '" + key + "'", 0, std::numeric_limits<uint64_t>::max());
  };
  for (const auto& line : lines) {
    const auto sp = line.find(' ');
    if (sp == std::string::npos) throw UsageError("bad specification line '" + line + "'");
    const std::string key = line.substr(0, sp);
    const std::string value = unescape(line.substr(sp + 1));
    if (key != "set" && key != "grid" && !seen.insert(key).second)
      throw UsageError("specification field '" + key + "' is given twice");
    if (key == "scenarios") {
      for (const auto& s : split_list(value, key))
        spec.scenarios.push_back(static_cast<int32_t>(parse_uint(s, key, 1, 1000)));
    } else if (key == "algorithms") {
      spec.algorithms = split_list(value, key);
    } else if (key == "seeds") {
      for (const auto& s : split_list(value, key)) spec.seeds.push_back(number(s, key));
    } else if (key == "steps") {
      spec.steps = static_cast<int64_t>(number(value, key));
    } else if (key == "eval_every") {
      spec.eval_every = static_cast<int64_t>(number(value, key));
    } else if (key == "eval_episodes") {
      spec.eval_episodes = static_cast<int64_t>(number(value, key));
    } else if (key == "set") {
      spec.sets.push_back(value);
    } else if (key == "grid") {
      spec.grids.push_back(value);
    } else if (key == "map") {
      if (value != "builtin" && value != "file") throw UsageError("bad map kind '" + value + "'");
      spec.builtin_map = value == "builtin";
    } else if (key == "map_path") {
      spec.map_path = value;
    } else if (key == "map_text") {
      spec.map_text = value;
    } else if (key == "stable_window") {
      spec.stable_window = static_cast<size_t>(number(value, key));
    } else if (key == "failed_step") {
      spec.failed_step = value;
    } else if (key == "reference") {
      spec.reference = value;
    } else {
      throw UsageError("unknown specification field '" + key + "'");
    }
  }
  for (const char* required : {"scenarios", "algorithms", "seeds", "map_text"})
    if (seen.count(required) == 0)
      throw UsageError(std::string("specification field '") + required + "' is missing");
  check_algorithms(spec.algorithms);
  return spec;
}

}  // namespace xsq_experiment
