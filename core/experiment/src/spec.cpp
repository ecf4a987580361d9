#include "xsq/experiment/spec.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>

#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/hash.hpp"
#include "xsq/core/text_file.hpp"

namespace xsq {

namespace {

[[noreturn]] void bad(const std::string& message) {
  fail(ErrorCode::InvalidArgument, message);
}

// Keys the runner sets from its own options; --set/--grid may not set them.
const char* owned_option(const std::string& key) {
  if (key == "train.steps") return "--steps";
  if (key == "train.eval_every") return "--eval-every";
  if (key == "train.eval_episodes") return "--eval-episodes";
  if (key == "train.seed") return "--seeds or --seed-list";
  return nullptr;
}

// The runner's lists (--algorithms, --seed-list, --grid values) are separated by ',': a refused
// text holding ';' (the separator of plugin parameters) says so.
std::string comma_hint(const std::string& text) {
  return text.find(';') == std::string::npos
             ? std::string()
             : std::string(" (the items of a list are separated by ',', not ';')");
}

template <typename T>
std::string join_numbers(const std::vector<T>& v) {
  std::string out;
  for (const auto& x : v) out += (out.empty() ? "" : ",") + std::to_string(x);
  return out;
}

}  // namespace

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
    if (item.empty()) bad(option + ": empty item in the list '" + text + "'");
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
    bad(option + " takes an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
        "], not '" + text + "'" + comma_hint(text));
  return v;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

void check_algorithms(const std::vector<std::string>& algorithms) {
  const auto& known = agent_algorithms();
  for (const auto& a : algorithms) {
    bool found = false;
    for (const auto& k : known) found = found || k == a;
    if (!found)
      bad("--algorithms: unknown algorithm '" + a + "' (this build knows: " + join(known, ", ") +
          ")" + comma_hint(a));
  }
  reject_duplicates(algorithms, "--algorithms");
}

std::vector<std::string> paper_environments() {
  return {"grid:scenario=1", "grid:scenario=2", "grid:scenario=3"};
}

ExperimentPlan build_plan(const RunSpec& spec) {
  ExperimentPlan plan;
  if (spec.environments.empty()) bad("--env: no environment");
  for (const auto& text : spec.environments) {
    PlanEnvironment env;
    try {
      env = plan_environment(text);
    } catch (const Error& e) {
      bad("--env " + text + ": " + e.what());
    }
    for (const auto& other : plan.environments)
      if (other.label == env.label)
        bad("--env " + text + ": environment '" + env.label + "' is given twice");
    plan.environments.push_back(std::move(env));
  }
  plan.algorithms = spec.algorithms;
  plan.seeds = spec.seeds;
  plan.stable_window = spec.stable_window;
  if (spec.failed_step == "formula") {
    plan.failed_step = FailedStep::Formula;
  } else if (spec.failed_step == "budget") {
    plan.failed_step = FailedStep::Budget;
  } else {
    bad("--failed-step takes 'formula' or 'budget', not '" + spec.failed_step + "'");
  }
  try {
    plan.level = parse_level_spec(spec.level);
  } catch (const Error& e) {
    bad(e.what());
  }

  Config base;
  base.set("train.steps", spec.steps);
  base.set("train.eval_every", spec.eval_every);
  base.set("train.eval_episodes", spec.eval_episodes);
  // A key of an environment the plan does not run would be silently ignored, and one that an
  // environment's specification gives would be overridden by it.
  const auto check_environment = [&](const std::string& option, const std::string& key) {
    const EnvironmentType* owner = environment_of_key(key);
    if (owner == nullptr) return;
    bool run = false;
    for (const auto& env : plan.environments) {
      if (env.spec.name != owner->name) continue;
      run = true;
      for (const auto& kv : env.spec.values)
        if (find_key(kv.first) == find_key(key))
          bad(option + ": '" + key + "' is also given with --env " + env.label);
    }
    if (!run)
      bad(option + ": '" + key + "' is a key of environment '" + owner->name +
          "', which no --env runs");
  };
  std::set<std::string> set_keys;
  for (const auto& a : spec.sets) {
    const auto eq = a.find('=');
    const std::string key = eq == std::string::npos ? a : a.substr(0, eq);
    if (const char* opt = owned_option(key))
      bad("--set " + a + ": '" + key + "' is set with " + opt);
    try {
      base.set_assignment(a);
    } catch (const Error& e) {
      bad("--set " + a + ": " + e.what());
    }
    check_environment("--set " + a, key);
    set_keys.insert(key);
  }
  std::vector<SweepAxis> axes;
  for (const auto& g : spec.grids) {
    try {
      axes.push_back(parse_sweep_axis(g));
    } catch (const Error& e) {
      bad("--grid " + g + ": " + e.what() + comma_hint(g));
    }
    const std::string& key = axes.back().key;
    if (const char* opt = owned_option(key))
      bad("--grid " + g + ": '" + key + "' is set with " + opt);
    if (set_keys.count(key) != 0) bad("--grid " + g + ": '" + key + "' is also given with --set");
    check_environment("--grid " + g, key);
  }
  try {
    plan.configs = expand_sweep(base, axes);
  } catch (const Error& e) {
    bad(std::string("--grid: ") + e.what());
  }
  // The limits of a plan (experiment.hpp), which read_part applies to the parts too.
  uint64_t runs = 1;
  for (const size_t n :
       {plan.configs.size(), plan.environments.size(), plan.algorithms.size(), plan.seeds.size()}) {
    runs *= std::max<uint64_t>(n, 1);
    if (runs > kMaxRuns)
      bad("configurations x environments x algorithms x seeds: more than the limit of " +
          std::to_string(kMaxRuns) + " runs");
  }
  for (const auto& lc : plan.configs) {
    const int64_t every = lc.config.get_int("train.eval_every");
    const int64_t steps = lc.config.get_int("train.steps");
    if (every >= 1 && steps >= 0 && static_cast<uint64_t>(steps / every) >= kMaxCurvePoints)
      bad("--steps / --eval-every: " + std::to_string(steps / every) +
          " evaluation points per run is more than the limit of " +
          std::to_string(kMaxCurvePoints) + " (configuration '" + lc.label + "')");
  }
  return plan;
}

namespace {

std::string digest_of(const std::string& path) {
  char buf[20];
  std::snprintf(
      buf, sizeof buf, "%016llx",
      static_cast<unsigned long long>(fnv1a64(read_text_file(path, size_t{256} << 20, "file"))));
  return buf;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> file_digests(const RunSpec& spec) {
  std::vector<std::pair<std::string, std::string>> out;
  const auto add = [&](const std::string& option, const EnvironmentType& type,
                       const std::string& key, const std::string& path) {
    const KeySpec* k = find_key(key);
    if (k == nullptr || path.empty()) return;
    if (std::find(type.file_keys.begin(), type.file_keys.end(), k->key) == type.file_keys.end())
      return;
    for (const auto& f : out)
      if (f.first == path) return;
    try {
      out.emplace_back(path, digest_of(path));
    } catch (const Error& e) {
      fail(e.code(), option + ": " + e.what());
    }
  };
  for (const auto& text : spec.environments) {
    EnvironmentSpec env;
    try {
      env = parse_environment_spec(text);
    } catch (const Error& e) {
      bad("--env " + text + ": " + e.what());
    }
    for (const auto& [key, value] : env.values)
      add("--env " + text, find_environment(env.name), key, value);
  }
  for (const auto& a : spec.sets) {
    const auto eq = a.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = a.substr(0, eq);
    if (const EnvironmentType* owner = environment_of_key(key))
      add("--set " + a, *owner, key, a.substr(eq + 1));
  }
  return out;
}

void check_file_digests(const RunSpec& spec) {
  for (const auto& [path, digest] : spec.files) {
    std::string now;
    try {
      now = digest_of(path);
    } catch (const Error& e) {
      bad("file '" + path + "' of the experiment cannot be read again: " + e.what());
    }
    if (now != digest)
      bad("file '" + path +
          "' changed since the experiment was described (FNV-1a 64 of its "
          "content " +
          digest + ", now " + now + ")");
  }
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
    bad("bad escape in '" + text + "'");
  };
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 2 >= text.size()) bad("bad escape in '" + text + "'");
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
  for (const auto& e : spec.environments) add("env", e);
  add("algorithms", join(spec.algorithms, ","));
  add("seeds", join_numbers(spec.seeds));
  add("steps", std::to_string(spec.steps));
  add("eval_every", std::to_string(spec.eval_every));
  add("eval_episodes", std::to_string(spec.eval_episodes));
  for (const auto& s : spec.sets) add("set", s);
  for (const auto& g : spec.grids) add("sweep", g);
  add("stable_window", std::to_string(spec.stable_window));
  add("failed_step", spec.failed_step);
  add("reference", spec.reference);
  // Only when not the default, so that the parts of an experiment without --level keep their
  // description (and its checksum) byte for byte.
  if (spec.level != "default") add("level", spec.level);
  for (const auto& [path, digest] : spec.files) add("file", digest + ":" + path);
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
    if (sp == std::string::npos) bad("bad specification line '" + line + "'");
    const std::string key = line.substr(0, sp);
    const std::string value = unescape(line.substr(sp + 1));
    if (key != "set" && key != "sweep" && key != "env" && key != "file" && !seen.insert(key).second)
      bad("specification field '" + key + "' is given twice");
    if (key == "env") {
      seen.insert(key);
      spec.environments.push_back(value);
    } else if (key == "file") {
      if (value.size() < 18 || value[16] != ':' ||
          value.substr(0, 16).find_first_not_of("0123456789abcdef") != std::string::npos)
        bad("specification field 'file' is not DIGEST:PATH: '" + value + "'");
      spec.files.emplace_back(value.substr(17), value.substr(0, 16));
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
    } else if (key == "sweep") {
      spec.grids.push_back(value);
    } else if (key == "stable_window") {
      spec.stable_window = static_cast<size_t>(number(value, key));
    } else if (key == "failed_step") {
      spec.failed_step = value;
    } else if (key == "reference") {
      spec.reference = value;
    } else if (key == "level") {
      spec.level = level_spec_text(parse_level_spec(value));
    } else {
      bad("unknown specification field '" + key + "'");
    }
  }
  for (const char* required : {"env", "algorithms", "seeds"})
    if (seen.count(required) == 0)
      bad(std::string("specification field '") + required + "' is missing");
  check_algorithms(spec.algorithms);
  return spec;
}

}  // namespace xsq
