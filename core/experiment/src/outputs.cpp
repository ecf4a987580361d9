#include "xsq/experiment/outputs.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/value_iteration.hpp"

namespace xsq {

namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// Formatting

std::string fixed(double v, int digits) {
  const int n = std::snprintf(nullptr, 0, "%.*f", digits, v);
  std::string s(static_cast<size_t>(n) + 1, '\0');
  std::snprintf(&s[0], s.size(), "%.*f", digits, v);
  s.resize(static_cast<size_t>(n));
  if (!s.empty() && s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

// JSON numbers of results: six decimals.
std::string num(double v) {
  return fixed(v, 6);
}

// The shortest text that reads back as the same double.
std::string shortest(double v) {
  char buf[40];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

// Keys added to the schema after summary/1 was fixed appear in a configuration's "config" only
// when it sets them to another value than their default, so that the summary of a setting that
// summary/1 could already express stays byte-identical.
bool listed_in_summary(const KeySpec& key, const Config& c) {
  static const char* const kLater[] = {"xsq.threshold.n_conf"};
  for (const char* later : kLater)
    if (key.key == later) return !(c.get(key.key) == key.default_value);
  return true;
}

std::string json_value(const Value& v) {
  switch (v.index()) {
    case 0:
      return std::to_string(std::get<int64_t>(v));
    case 1:
      return shortest(std::get<double>(v));
    case 2:
      return json_string(std::get<std::string>(v));
    default:
      return std::get<bool>(v) ? "true" : "false";
  }
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string md(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

std::string reward_cell(double mean, double se) {
  return fixed(mean, 2) + " ± " + fixed(se, 2);
}
std::string steps_cell(double mean, double se) {
  return fixed(mean, 0) + " ± " + fixed(se, 0);
}
std::string percent(const std::optional<double>& v) {
  return v ? fixed(*v, 2) + " %" : std::string("n/a");
}

std::string seeds_text(const std::vector<uint64_t>& seeds) {
  bool contiguous = true;
  for (size_t i = 1; i < seeds.size(); ++i) contiguous = contiguous && seeds[i] == seeds[0] + i;
  if (contiguous && seeds.size() > 2)
    return std::to_string(seeds.front()) + "-" + std::to_string(seeds.back());
  std::string s;
  for (auto x : seeds) s += (s.empty() ? "" : ", ") + std::to_string(x);
  return s;
}

// ---------------------------------------------------------------------------------------------
// The analysis every output is written from

struct WorldInfo {
  int32_t states = 0, actions = 0;
  bool grid = false;  // a grid world: rows and cols are its fine grid's
  int32_t rows = 0, cols = 0;
  // Environment::layout() of another environment than the grid world (whose picture is the base
  // map at the scenario's cell size)
  std::vector<std::string> layout;
  // finite_horizon_value() within max_steps (solve() at gamma without truncation); none when
  // value iteration failed (e.g. no model)
  std::optional<double> optimum;
  std::optional<double> lowest;  // lowest_return(); none: no run counts as failed
  bool paper = false;
  // The threshold of a failed run.
  double min_return() const { return lowest ? *lowest : -std::numeric_limits<double>::infinity(); }
};

struct Group {
  size_t config = 0, scenario = 0, algorithm = 0;
  std::vector<size_t> runs;  // job indices, seed order
  GroupSummary to_end;
  std::optional<GroupSummary> windowed;
  CurveBand band;
  std::optional<double> relative;  // Table 5 against the reference, on the tables' metric
  const GroupSummary& metric() const { return windowed ? *windowed : to_end; }
};

struct Analysis {
  const PaperFigures& figures;
  const RunSpec& spec;
  const ExperimentPlan& plan;
  const std::vector<Job>& jobs;
  const std::vector<std::vector<EvalPoint>>& curves;
  std::vector<StableMaximum> to_end, windowed;  // per job
  std::vector<WorldInfo> worlds;                // per (config, scenario)
  std::vector<Group> groups;                    // (config, scenario, algorithm) order
  size_t reference = static_cast<size_t>(-1);   // algorithm index

  Analysis(const PaperFigures& f, const RunSpec& s, const ExperimentPlan& p,
           const std::vector<Job>& j, const std::vector<std::vector<EvalPoint>>& c)
      : figures(f), spec(s), plan(p), jobs(j), curves(c) {
    const size_t S = plan.scenarios.size(), A = plan.algorithms.size();
    for (size_t a = 0; a < A; ++a)
      if (plan.algorithms[a] == spec.reference) reference = a;
    for (size_t c = 0; c < plan.configs.size(); ++c) {
      for (size_t s = 0; s < S; ++s) {
        const std::unique_ptr<Environment> world = make_world(plan, c, s);
        WorldInfo w;
        w.states = world->num_states();
        w.actions = world->num_actions();
        if (const auto* grid = dynamic_cast<const GridWorld*>(world.get())) {
          w.grid = true;
          w.rows = grid->rows();
          w.cols = grid->cols();
        } else {
          w.layout = world->layout();
        }
        w.lowest = lowest_return(*world);
        try {
          // The protocol's returns are undiscounted over episodes truncated at max_steps: the
          // optimum is the finite-horizon one (solve()'s stationary greedy policy can fall short
          // of it, e.g. frozenlake 8x8: 0.86 for 0.9132). Without truncation, solve() at gamma.
          w.optimum =
              world->max_steps() > 0
                  ? finite_horizon_value(*world, world->max_steps())
                  : solve(*world, plan.configs[c].config.get_double("gamma")).optimal_return;
        } catch (const Error&) {
          w.optimum.reset();
        }
        w.paper = is_paper_setting(plan, c, s);
        worlds.push_back(w);
      }
    }
    for (size_t i = 0; i < jobs.size(); ++i) {
      const double min_return = world(jobs[i].config, jobs[i].scenario).min_return();
      const auto metric = [&](size_t window) {
        return xsq::apply_failed_step(xsq::first_stable_maximum(curves[i], window), curves[i],
                                      min_return, plan.failed_step);
      };
      to_end.push_back(metric(0));
      if (plan.stable_window > 0) windowed.push_back(metric(plan.stable_window));
    }
    groups.resize(plan.configs.size() * S * A);
    for (size_t g = 0; g < groups.size(); ++g) {
      groups[g].config = g / (S * A);
      groups[g].scenario = g / A % S;
      groups[g].algorithm = g % A;
    }
    for (const auto& j : jobs)
      groups[(j.config * S + j.scenario) * A + j.algorithm].runs.push_back(j.index);
    for (auto& g : groups) {
      const double min_return = world(g.config, g.scenario).min_return();
      std::vector<StableMaximum> te, wi;
      std::vector<std::vector<EvalPoint>> cs;
      for (size_t i : g.runs) {
        te.push_back(to_end[i]);
        if (plan.stable_window > 0) wi.push_back(windowed[i]);
        cs.push_back(curves[i]);
      }
      g.to_end = xsq::summarize_runs(te, min_return);
      if (plan.stable_window > 0) g.windowed = xsq::summarize_runs(wi, min_return);
      g.band = xsq::curve_band(cs);
    }
    if (reference < A) {
      for (auto& g : groups) {
        const Group& ref = group(g.config, g.scenario, reference);
        g.relative = xsq::relative_step_difference(g.metric(), ref.metric());
      }
    }
  }

  const WorldInfo& world(size_t c, size_t s) const { return worlds[c * plan.scenarios.size() + s]; }
  const Group& group(size_t c, size_t s, size_t a) const {
    return groups[(c * plan.scenarios.size() + s) * plan.algorithms.size() + a];
  }
  const StableMaximum& metric(size_t job) const {
    return plan.stable_window > 0 ? windowed[job] : to_end[job];
  }
  // The paper's cell for (configuration, scenario, algorithm), when it applies.
  const PaperCell* paper(size_t c, size_t s, size_t a) const {
    if (!world(c, s).paper) return nullptr;
    const PaperRow* row = figures.row(plan.algorithms[a]);
    return row != nullptr ? &row->scenario[plan.scenarios[s] - 1] : nullptr;
  }
  std::optional<double> paper_relative(size_t c, size_t s, size_t a) const {
    if (reference >= plan.algorithms.size()) return std::nullopt;
    const PaperCell* mine = paper(c, s, a);
    const PaperCell* ref = paper(c, s, reference);
    if (mine == nullptr || ref == nullptr) return std::nullopt;
    return relative_step_difference(paper_summary(*mine), paper_summary(*ref));
  }
};

// ---------------------------------------------------------------------------------------------
// runs.csv

std::string runs_csv(const Analysis& an) {
  std::string out = "config,scenario,algorithm,seed,step,mean_return\n";
  for (const auto& j : an.jobs) {
    const std::string prefix = csv_field(an.plan.configs[j.config].label) + "," +
                               std::to_string(an.plan.scenarios[j.scenario]) + "," +
                               csv_field(an.plan.algorithms[j.algorithm]) + "," +
                               std::to_string(an.plan.seeds[j.seed]) + ",";
    for (const auto& p : an.curves[j.index])
      out += prefix + std::to_string(p.step) + "," + num(p.mean_return) + "\n";
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// summary.json (SUMMARY_SCHEMA.md)

std::string mean_sd_se(const MeanSe& m) {
  return "{\"mean\": " + num(m.mean) + ", \"sd\": " + num(m.sd) + ", \"se\": " + num(m.se) + "}";
}

std::string stable_json(const StableMaximum& m) {
  return "{\"reward\": " + num(m.reward) + ", \"step\": " + std::to_string(m.step) +
         ", \"index\": " + std::to_string(m.index) + "}";
}

std::string group_stats_json(const GroupSummary& g) {
  return "{\"failed_runs\": " + std::to_string(g.failed) + ", \"reward\": " + mean_sd_se(g.reward) +
         ", \"step\": " + mean_sd_se(g.step) + "}";
}

std::string optional_num(const std::optional<double>& v) {
  return v ? num(*v) : "null";
}

template <typename T, typename F>
std::string json_list(const std::vector<T>& v, F f) {
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + f(v[i]);
  return out + "]";
}

std::string summary_json(const Analysis& an) {
  const ExperimentPlan& plan = an.plan;
  const RunSpec& spec = an.spec;
  const auto str = [](const std::string& s) { return json_string(s); };
  const auto int_text = [](auto x) { return std::to_string(x); };
  std::string o = "{\n";
  o += "  \"schema\": \"xsq-experiment/summary/1\",\n";
  o += "  \"protocol\": {\n";
  if (!spec.environment.empty())
    o += "    \"environment\": " + json_string(spec.environment) + ",\n";
  o += "    \"map\": " + json_string(plan.map_name) + ",\n";
  o += "    \"scenarios\": " + json_list(plan.scenarios, int_text) + ",\n";
  o += "    \"algorithms\": " + json_list(plan.algorithms, str) + ",\n";
  o += "    \"seeds\": " + json_list(plan.seeds, int_text) + ",\n";
  o += "    \"steps\": " + std::to_string(spec.steps) + ",\n";
  o += "    \"eval_every\": " + std::to_string(spec.eval_every) + ",\n";
  o += "    \"eval_episodes\": " + std::to_string(spec.eval_episodes) + ",\n";
  o += "    \"stable_window\": " + std::to_string(plan.stable_window) + ",\n";
  o += "    \"failed_step\": " + json_string(spec.failed_step) + ",\n";
  o += "    \"reference\": " + (spec.reference.empty() ? "null" : json_string(spec.reference)) +
       ",\n";
  o += "    \"set\": " + json_list(spec.sets, str) + ",\n";
  o += "    \"grid\": " + json_list(spec.grids, str) + ",\n";
  o += "    \"runs\": " + std::to_string(an.jobs.size()) + "\n";
  o += "  },\n";
  std::vector<std::string> rows;
  {
    std::istringstream in(plan.map.to_string());
    for (std::string line; std::getline(in, line);) rows.push_back(line);
  }
  o += "  \"base_map\": " + json_list(rows, str) + ",\n";

  o += "  \"configurations\": [\n";
  for (size_t c = 0; c < plan.configs.size(); ++c) {
    const auto& lc = plan.configs[c];
    o += "    {\"label\": " + json_string(lc.label) + ", \"values\": {";
    for (size_t v = 0; v < lc.values.size(); ++v)
      o += (v ? ", " : "") + json_string(lc.values[v].first) + ": " +
           json_string(lc.values[v].second);
    o += "}, \"config\": {";
    bool first = true;
    for (const auto& key : config_schema()) {
      // The keys of other environments than the plan's play no part.
      const EnvironmentType* owner = environment_of_key(key.key);
      if (owner != nullptr && owner->name != plan.environment) continue;
      if (!listed_in_summary(key, lc.config)) continue;
      o += (first ? "" : ", ") + json_string(key.key) + ": " + json_value(lc.config.get(key.key));
      first = false;
    }
    o += "}}";
    o += c + 1 < plan.configs.size() ? ",\n" : "\n";
  }
  o += "  ],\n";

  o += "  \"worlds\": [\n";
  for (size_t c = 0; c < plan.configs.size(); ++c) {
    for (size_t s = 0; s < plan.scenarios.size(); ++s) {
      const WorldInfo& w = an.world(c, s);
      o += "    {\"config\": " + json_string(plan.configs[c].label) +
           ", \"scenario\": " + std::to_string(plan.scenarios[s]) +
           (w.grid
                ? ", \"rows\": " + std::to_string(w.rows) + ", \"cols\": " + std::to_string(w.cols)
                : std::string()) +
           ", \"states\": " + std::to_string(w.states) +
           ", \"actions\": " + std::to_string(w.actions) +
           (w.layout.empty() ? std::string() : ", \"layout\": " + json_list(w.layout, str)) +
           ", \"optimal_return\": " + optional_num(w.optimum) +
           ", \"min_return\": " + optional_num(w.lowest) +
           ", \"paper_setting\": " + (w.paper ? "true" : "false") + "}";
      o += (c + 1 < plan.configs.size() || s + 1 < plan.scenarios.size()) ? ",\n" : "\n";
    }
  }
  o += "  ],\n";

  o += "  \"runs\": [\n";
  for (size_t i = 0; i < an.jobs.size(); ++i) {
    const Job& j = an.jobs[i];
    o += "    {\"config\": " + json_string(plan.configs[j.config].label) +
         ", \"scenario\": " + std::to_string(plan.scenarios[j.scenario]) +
         ", \"algorithm\": " + json_string(plan.algorithms[j.algorithm]) +
         ", \"seed\": " + std::to_string(plan.seeds[j.seed]) +
         ", \"stable\": " + stable_json(an.to_end[i]);
    if (plan.stable_window > 0) o += ", \"stable_window\": " + stable_json(an.windowed[i]);
    o += ", \"failed\": ";
    o += an.metric(i).reward <= an.world(j.config, j.scenario).min_return() ? "true" : "false";
    o += ", \"curve\": " +
         json_list(an.curves[i], [](const EvalPoint& p) { return num(p.mean_return); }) + "}";
    o += i + 1 < an.jobs.size() ? ",\n" : "\n";
  }
  o += "  ],\n";

  o += "  \"groups\": [\n";
  for (size_t g = 0; g < an.groups.size(); ++g) {
    const Group& gr = an.groups[g];
    o += "    {\"config\": " + json_string(plan.configs[gr.config].label) +
         ", \"scenario\": " + std::to_string(plan.scenarios[gr.scenario]) +
         ", \"algorithm\": " + json_string(plan.algorithms[gr.algorithm]) +
         ", \"name\": " + json_string(xsq::algorithm_display_name(plan.algorithms[gr.algorithm])) +
         ", \"runs\": " + std::to_string(gr.runs.size()) + ",\n";
    o += "     \"stable\": " + group_stats_json(gr.to_end) + ",\n";
    if (gr.windowed) o += "     \"stable_window\": " + group_stats_json(*gr.windowed) + ",\n";
    o += "     \"relative_steps\": " + optional_num(gr.relative) + ",\n";
    const PaperCell* p = an.paper(gr.config, gr.scenario, gr.algorithm);
    if (p != nullptr) {
      o += "     \"paper\": {\"reward\": {\"mean\": " + num(p->reward) +
           ", \"se\": " + num(p->reward_se) + "}, \"step\": {\"mean\": " + num(p->steps) +
           ", \"se\": " + num(p->steps_se) + "}, \"relative_steps\": " +
           optional_num(an.paper_relative(gr.config, gr.scenario, gr.algorithm)) + "},\n";
    } else {
      o += "     \"paper\": null,\n";
    }
    o += "     \"curve\": {\"steps\": " + json_list(gr.band.steps, int_text) + ",\n";
    o += "               \"mean\": " + json_list(gr.band.mean, num) + ",\n";
    o += "               \"sd\": " + json_list(gr.band.sd, num) + "}}";
    o += g + 1 < an.groups.size() ? ",\n" : "\n";
  }
  o += "  ]\n}\n";
  return o;
}

// ---------------------------------------------------------------------------------------------
// tables.md

std::string table_header(const Analysis& an, size_t c, bool paper_columns) {
  std::string h = "| Algorithm |", rule = "|---|";
  for (size_t s = 0; s < an.plan.scenarios.size(); ++s) {
    const std::string k = "S" + std::to_string(an.plan.scenarios[s]);
    h += " " + k + " |";
    rule += "---:|";
    if (paper_columns && an.world(c, s).paper) {
      h += " " + k + " paper |";
      rule += "---:|";
    }
  }
  return h + "\n" + rule + "\n";
}

std::string tables_md(const Analysis& an) {
  const ExperimentPlan& plan = an.plan;
  const RunSpec& spec = an.spec;
  const size_t S = plan.scenarios.size(), A = plan.algorithms.size();
  const size_t points = an.curves.empty() ? 0 : an.curves[0].size();
  std::string o = "# xsq-experiment results\n\n";
  o += std::to_string(an.jobs.size()) + " runs: " + std::to_string(plan.configs.size()) +
       " configuration(s) x " + std::to_string(S) + " scenario(s) x " + std::to_string(A) +
       " algorithm(s) x " + std::to_string(plan.seeds.size()) + " seeds (" +
       seeds_text(plan.seeds) + "). " + std::to_string(spec.steps) +
       " learning steps per run, greedy evaluation every " + std::to_string(spec.eval_every) +
       " steps on " + std::to_string(spec.eval_episodes) + " test episodes (" +
       std::to_string(points) + " points per curve).\n\n";
  if (plan.environment != "grid") {
    o += "Environment: `" + md(spec.environment) + "` (" +
         md(find_environment(plan.environment).doc) + "); one scenario, S1.";
  } else {
    o += "Map: " +
         (plan.builtin_map ? std::string("the built-in base map (docs/gridworld.md)")
                           : "`" + md(plan.map_name) + "`") +
         "; scenario Sk is the map at cell size k.";
  }
  if (!spec.sets.empty()) {
    o += " Settings (`--set`):";
    for (const auto& s : spec.sets) o += " `" + md(s) + "`";
    o += ".";
  }
  o += "\n\n";
  const std::string lowest = an.worlds.empty() ? std::string("-200")
                             : an.worlds[0].lowest
                                 ? fixed(*an.worlds[0].lowest, 0)
                                 : std::string("none: the environment has no model");
  o += "Metric: the first stable maximum of each run's curve (docs/protocol.md): the value the "
       "curve holds ";
  o += plan.stable_window > 0
           ? "over a window of " + std::to_string(plan.stable_window) + " evaluation points"
           : std::string("from a point to the end");
  o += ", maximised over the points, and the first step where it is reached (a curve flat from "
       "the start gives step 0, one still rising at its last point that point's step). A run "
       "whose first stable maximum is " +
       (plan.environment == "grid" ? std::string("the minimum return")
                                   : std::string("at most the return of an episode that never "
                                                 "succeeds")) +
       " (" + lowest + ") failed; its step is ";
  o += plan.failed_step == FailedStep::Budget
           ? "the last point's (`--failed-step budget`)"
           : "where the curve came down to the minimum for good, 0 for a run that never left "
             "it, so a mean step over cells with failed runs says little (`--failed-step "
             "budget` gives failed runs the last point's step instead)";
  o += ". Cells are the mean ± standard error over the runs.\n";

  bool any_paper = false;
  for (const auto& w : an.worlds) any_paper = any_paper || w.paper;
  if (any_paper)
    o += "\nColumns marked *paper* hold the paper's figures (docs/protocol.md) for the cells "
         "run in the paper's setting (default configuration, 80,000 steps, evaluation every 500 "
         "steps on 21 episodes, 20 runs). The maps are not the paper's (its Figure 1 is not "
         "published; docs/gridworld.md): compare orderings and shapes, not exact values.\n";

  for (size_t c = 0; c < plan.configs.size(); ++c) {
    o += "\n## Configuration: " + md(plan.configs[c].label) + "\n\n";
    // Table 3.
    o += "### Table 3. First stable maximum reward\n\n" + table_header(an, c, true);
    for (size_t a = 0; a < A; ++a) {
      o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
      for (size_t s = 0; s < S; ++s) {
        const GroupSummary& g = an.group(c, s, a).metric();
        o += " " + reward_cell(g.reward.mean, g.reward.se) + " |";
        if (an.world(c, s).paper) {
          const PaperCell* p = an.paper(c, s, a);
          o += " " + (p ? reward_cell(p->reward, p->reward_se) : std::string("—")) + " |";
        }
      }
      o += "\n";
    }
    o += "| *optimum* |";
    for (size_t s = 0; s < S; ++s) {
      const auto& opt = an.world(c, s).optimum;
      o += " " + (opt ? fixed(*opt, 2) : std::string("n/a")) + " |";
      if (an.world(c, s).paper) o += " — |";
    }
    o += plan.environment == "grid"
             ? "\n\n*optimum*: the return of an optimal policy (value iteration, "
               "docs/gridworld.md).\n"
             : "\n\n*optimum*: the optimal expected undiscounted return within the episode "
               "step limit (finite-horizon value iteration on the exact model of `" +
                   md(plan.environment) + "`).\n";
    // Failed runs.
    o += "\n### Failed runs\n\n";
    o += plan.environment == "grid"
             ? "Runs whose first stable maximum is the minimum return.\n\n"
             : "Runs whose first stable maximum is at most the return of an episode that never "
               "succeeds (Environment::failure_return()).\n\n";
    o += table_header(an, c, false);
    for (size_t a = 0; a < A; ++a) {
      o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
      for (size_t s = 0; s < S; ++s) {
        const GroupSummary& g = an.group(c, s, a).metric();
        o += " " + std::to_string(g.failed) + "/" + std::to_string(g.runs) + " |";
      }
      o += "\n";
    }
    // Table 4.
    o += "\n### Table 4. Steps to the first stable maximum\n\n" + table_header(an, c, true);
    for (size_t a = 0; a < A; ++a) {
      o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
      for (size_t s = 0; s < S; ++s) {
        const GroupSummary& g = an.group(c, s, a).metric();
        o += " " + steps_cell(g.step.mean, g.step.se) + " |";
        if (an.world(c, s).paper) {
          const PaperCell* p = an.paper(c, s, a);
          o += " " + (p ? steps_cell(p->steps, p->steps_se) : std::string("—")) + " |";
        }
      }
      o += "\n";
    }
    // Table 5.
    o += "\n### Table 5. Relative steps to the first stable maximum\n\n";
    if (an.reference < A && A == 1) {
      o += "Only the reference algorithm was run: nothing to compare.\n";
      continue;
    }
    if (an.reference >= A) {
      o += "Table 5 compares every algorithm with a reference (XSQ-Learning, `xsq`); it was not "
           "run. Add it to `--algorithms` or name another with `--reference`.\n";
      continue;
    }
    const std::string ref_name = xsq::algorithm_display_name(plan.algorithms[an.reference]);
    o += "(steps / steps of " + md(ref_name) +
         " - 1) x 100: how many more steps (negative: fewer) each algorithm needs than " +
         md(ref_name) + ". n/a where every run failed.\n\n";
    o += table_header(an, c, true);
    for (size_t a = 0; a < A; ++a) {
      if (a == an.reference) continue;
      o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
      for (size_t s = 0; s < S; ++s) {
        o += " " + percent(an.group(c, s, a).relative) + " |";
        if (an.world(c, s).paper)
          o += " " + (an.paper(c, s, a) ? percent(an.paper_relative(c, s, a)) : "—") + " |";
      }
      o += "\n";
    }
    // Headlines: what the paper states in words.
    o += "\n";
    for (size_t s = 0; s < S; ++s) {
      for (size_t a = 0; a < A; ++a) {
        if (a == an.reference) continue;
        const Group& g = an.group(c, s, a);
        if (!g.relative) continue;
        const std::string name = md(xsq::algorithm_display_name(plan.algorithms[a]));
        const double fewer =
            (1.0 - an.group(c, s, an.reference).metric().step.mean / g.metric().step.mean) * 100.0;
        o += "- S" + std::to_string(plan.scenarios[s]) + ": ";
        if (*g.relative >= 0.0) {
          o += name + " needs " + fixed(*g.relative, 2) + " % more steps than " + md(ref_name) +
               "; " + md(ref_name) + " needs " + fixed(fewer, 2) + " % fewer";
        } else {
          o += name + " needs " + fixed(-*g.relative, 2) + " % fewer steps than " + md(ref_name);
        }
        const auto pr = an.paper_relative(c, s, a);
        if (pr) {
          const PaperCell* p = an.paper(c, s, a);
          const PaperCell* r = an.paper(c, s, an.reference);
          const double pf = (1.0 - r->steps / p->steps) * 100.0;
          o += " (paper: " + fixed(*pr, 2) + " % more, " + fixed(pf, 2) + " % fewer)";
        }
        o += ".\n";
      }
    }
  }
  return o;
}

}  // namespace

const std::vector<std::string>& output_files() {
  static const std::vector<std::string> names = {"runs.csv",   "summary.json", "tables.md",
                                                 "curves.png", "curves.svg",   "maps.png"};
  return names;
}

const std::vector<std::string>& figure_files() {
  static const std::vector<std::string> names = {"curves.png", "curves.svg", "maps.png"};
  return names;
}

void write_text_file(const std::string& path, const std::string& text) {
  errno = 0;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    throw std::runtime_error("cannot write '" + path + "'" +
                             (errno ? std::string(": ") + std::strerror(errno) : ""));
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
}

void write_outputs(const std::string& dir, const RunSpec& spec, const ExperimentPlan& plan,
                   const std::vector<Job>& jobs, const std::vector<std::vector<EvalPoint>>& curves,
                   const PaperFigures& paper) {
  if (jobs.size() != curves.size())
    throw std::runtime_error("write_outputs: one curve per job is needed");
  const Analysis an(paper, spec, plan, jobs, curves);
  const fs::path d(dir);
  write_text_file((d / "runs.csv").string(), runs_csv(an));
  write_text_file((d / "summary.json").string(), summary_json(an));
  write_text_file((d / "tables.md").string(), tables_md(an));
}

// ---------------------------------------------------------------------------------------------
// Parts

std::string part_file_name(size_t shard, size_t count) {
  return "part-" + std::to_string(shard) + "-of-" + std::to_string(count) + ".xsqpart";
}

void write_part(const std::string& path, const Part& part) {
  std::string o = "xsq-experiment-part 1\n";
  o += "shard " + std::to_string(part.shard) + " " + std::to_string(part.count) + "\n";
  o += "total " + std::to_string(part.total_jobs) + "\n";
  for (const auto& l : part.spec_lines) o += "spec " + l + "\n";
  char buf[64];
  for (const auto& run : part.runs) {
    o += "run " + std::to_string(run.first) + " " + std::to_string(run.second.size());
    for (const auto& p : run.second) {
      std::snprintf(buf, sizeof buf, " %lld %a", static_cast<long long>(p.step), p.mean_return);
      o += buf;
    }
    o += "\n";
  }
  o += "end\n";
  const fs::path target(path);
  const fs::path tmp = target.parent_path() /
                       ("." + target.filename().string() + ".tmp-" + std::to_string(getpid()));
  write_text_file(tmp.string(), o);
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot rename a part to '" + path + "'");
  }
}

Part read_part(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ErrorCode::Io, "cannot read part '" + path + "'");
  Part part;
  part.path = path;
  std::string line;
  size_t n = 0;
  bool ended = false;
  const auto bad = [&](const std::string& why) {
    fail(ErrorCode::Parse, "part '" + path + "', line " + std::to_string(n) + ": " + why);
  };
  const auto to_size = [&](const std::string& t) -> size_t {
    if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos)
      bad("'" + t + "' is not a count");
    return static_cast<size_t>(std::strtoull(t.c_str(), nullptr, 10));
  };
  while (std::getline(in, line)) {
    ++n;
    if (ended) bad("text after 'end'");
    if (n == 1) {
      if (line != "xsq-experiment-part 1") bad("not an xsq-experiment part (version 1)");
      continue;
    }
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind == "shard") {
      std::string i, c;
      ls >> i >> c;
      part.shard = to_size(i);
      part.count = to_size(c);
    } else if (kind == "total") {
      std::string t;
      ls >> t;
      part.total_jobs = to_size(t);
    } else if (kind == "spec") {
      part.spec_lines.push_back(line.substr(5));
    } else if (kind == "run") {
      std::string idx, cnt;
      ls >> idx >> cnt;
      std::vector<EvalPoint> curve(to_size(cnt));
      for (auto& p : curve) {
        std::string st, val;
        if (!(ls >> st >> val)) bad("the curve is shorter than announced");
        char* end = nullptr;
        p.step = std::strtoll(st.c_str(), &end, 10);
        if (*end != '\0') bad("bad step '" + st + "'");
        p.mean_return = std::strtod(val.c_str(), &end);
        if (*end != '\0' || !std::isfinite(p.mean_return)) bad("bad value '" + val + "'");
      }
      std::string extra;
      if (ls >> extra) bad("the curve is longer than announced");
      part.runs.emplace_back(to_size(idx), std::move(curve));
    } else if (kind == "end") {
      ended = true;
    } else {
      bad("unknown line kind '" + kind + "'");
    }
  }
  if (!ended) fail(ErrorCode::Parse, "part '" + path + "' is incomplete (no 'end' line)");
  if (part.count == 0 || part.shard == 0 || part.shard > part.count)
    fail(ErrorCode::Parse, "part '" + path + "' has no valid 'shard I N' line");
  return part;
}

}  // namespace xsq
