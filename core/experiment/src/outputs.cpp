#include "xsq/experiment/outputs.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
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
#include "xsq/core/text_file.hpp"
#include "xsq/core/value_iteration.hpp"
#include "xsq/experiment/statistics.hpp"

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
  static const char* const kLater[] = {"xsq.threshold.n_conf", "env.grid.scenario", "env.grid.map",
                                       "xsq.propagation.safe", "xsq.propagation.safe_reach"};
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
  std::vector<std::string> layout;       // Environment::layout(); empty: none
  std::vector<std::string> base_layout;  // Environment::base_layout(); empty: none
  // finite_horizon_value() within max_steps (solve() at gamma without truncation); none when
  // value iteration failed (e.g. no model)
  std::optional<double> optimum;
  // Environment::reference_return(): a documented "solved" return, the tables' reference row
  // where there is no optimum (no exact model)
  std::optional<double> reference;
  std::optional<double> lowest;  // lowest_return(); none: no run counts as failed
  int paper = 0;                 // paper_setting(): the paper's scenario, or 0
  std::optional<double> level;   // resolve_level() of --level; none: no level statistic
  // The threshold of a failed run.
  double min_return() const { return lowest ? *lowest : -std::numeric_limits<double>::infinity(); }
};

struct Group {
  size_t config = 0, environment = 0, algorithm = 0;
  std::vector<size_t> runs;  // job indices, seed order
  GroupSummary to_end;
  std::optional<GroupSummary> windowed;
  CurveBand band;
  std::optional<double> relative;  // Table 5 against the reference, on the tables' metric
  const GroupSummary& metric() const { return windowed ? *windowed : to_end; }
  // On the tables' metric: robust summaries of the reward and the step, the Wilson interval of
  // the failure rate.
  RobustSummary reward_r, step_r;
  Interval failed_ci;
  // Steps to the world's level (none without one): runs that reached it, its summary over every
  // run (a censored run counted at the budget) and the Wilson interval of the not-reached rate.
  size_t level_reached = 0;
  std::optional<RobustSummary> level_steps;
  Interval not_reached_ci;
  // Table 5L: (median steps to L / the reference's - 1) x 100; none where every run of either
  // was censored or the reference's median is 0.
  std::optional<double> level_relative;
  // Catastrophes during learning (run_catastrophes) over the runs, and their cumulative curve's
  // mean per evaluation point; none when a run's counts are unknown (merged from a part of
  // version 3).
  std::optional<RobustSummary> catastrophes;
  std::vector<double> catastrophe_curve;
};

// The catastrophes of a run's learning steps up to its curve's last point (its cumulative count
// there); none when the curve does not carry them (a version 3 part's: counts of -1).
std::optional<int64_t> run_catastrophes(const std::vector<EvalPoint>& curve) {
  if (curve.empty()) return std::nullopt;
  for (const EvalPoint& p : curve)
    if (p.catastrophes < 0) return std::nullopt;
  return curve.back().catastrophes;
}

// One algorithm against the reference, in one (configuration, environment): paired by seed.
struct Comparison {
  std::optional<PairedDifference> level_steps;   // steps to level (none without a level)
  std::optional<PairedDifference> stable_steps;  // steps to the first stable maximum (none: n/a)
  PairedDifference stable_reward;                // first stable maximum reward
  bool lower() const { return settles_lower(stable_reward); }
  // The verdict word of a step comparison, "faster but lower" for a faster one that settles
  // significantly lower (the plateau check).
  std::string word(const PairedDifference& steps) const {
    const Verdict v = step_verdict(steps);
    return std::string(verdict_text(v)) + (v == Verdict::Faster && lower() ? " but lower" : "");
  }
};

struct Analysis {
  const PaperFigures& figures;
  const RunSpec& spec;
  const ExperimentPlan& plan;
  const std::vector<Job>& jobs;
  const std::vector<std::vector<EvalPoint>>& curves;
  std::vector<StableMaximum> to_end, windowed;   // per job
  std::vector<std::optional<LevelReach>> level;  // per job; none where the world has no level
  // Per group (groups' order), none for the reference's own and without a reference.
  std::vector<std::optional<Comparison>> comparisons;
  std::vector<WorldInfo> worlds;               // per (config, environment)
  std::vector<Group> groups;                   // (config, environment, algorithm) order
  size_t reference = static_cast<size_t>(-1);  // algorithm index
  // The base layout every world is drawn from at its scale (Environment::base_layout()), when
  // they all have the same one; empty otherwise (each world then has its own layout).
  std::vector<std::string> common_base;

  Analysis(const PaperFigures& f, const RunSpec& s, const ExperimentPlan& p,
           const std::vector<Job>& j, const std::vector<std::vector<EvalPoint>>& c)
      : figures(f), spec(s), plan(p), jobs(j), curves(c) {
    const size_t S = plan.environments.size(), A = plan.algorithms.size();
    for (size_t a = 0; a < A; ++a)
      if (plan.algorithms[a] == spec.reference) reference = a;
    for (size_t c = 0; c < plan.configs.size(); ++c) {
      for (size_t s = 0; s < S; ++s) {
        const std::unique_ptr<Environment> world = make_world(plan, c, s);
        WorldInfo w;
        w.states = world->num_states();
        w.actions = world->num_actions();
        w.layout = world->layout();
        w.base_layout = world->base_layout();
        w.lowest = lowest_return(*world);
        w.reference = world->reference_return();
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
        w.paper = paper_setting(plan, c, s);
        w.level = resolve_level(plan.level, w.optimum, w.reference, w.lowest);
        worlds.push_back(w);
      }
    }
    common_base = worlds.empty() ? std::vector<std::string>() : worlds[0].base_layout;
    for (const auto& w : worlds)
      if (w.layout.empty() || w.base_layout != common_base) common_base.clear();
    for (size_t i = 0; i < jobs.size(); ++i) {
      const double min_return = world(jobs[i].config, jobs[i].environment).min_return();
      const auto metric = [&](size_t window) {
        return xsq::apply_failed_step(xsq::first_stable_maximum(curves[i], window), curves[i],
                                      min_return, plan.failed_step);
      };
      to_end.push_back(metric(0));
      if (plan.stable_window > 0) windowed.push_back(metric(plan.stable_window));
      const std::optional<double>& l = world(jobs[i].config, jobs[i].environment).level;
      level.push_back(l ? std::optional<LevelReach>(xsq::steps_to_level(curves[i], *l))
                        : std::nullopt);
    }
    groups.resize(plan.configs.size() * S * A);
    for (size_t g = 0; g < groups.size(); ++g) {
      groups[g].config = g / (S * A);
      groups[g].environment = g / A % S;
      groups[g].algorithm = g % A;
    }
    for (const auto& j : jobs)
      groups[(j.config * S + j.environment) * A + j.algorithm].runs.push_back(j.index);
    for (auto& g : groups) {
      const double min_return = world(g.config, g.environment).min_return();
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
      g.reward_r = xsq::robust_summary(rewards_of(g));
      g.step_r = xsq::robust_summary(steps_of(g));
      g.failed_ci = xsq::wilson_interval(g.metric().failed, g.runs.size());
      if (world(g.config, g.environment).level) {
        std::vector<double> steps;
        for (size_t i : g.runs) {
          steps.push_back(static_cast<double>(level[i]->step));
          if (level[i]->reached) ++g.level_reached;
        }
        g.level_steps = xsq::robust_summary(steps);
        g.not_reached_ci = xsq::wilson_interval(g.runs.size() - g.level_reached, g.runs.size());
      }
      std::vector<double> counts;
      for (size_t i : g.runs)
        if (const auto n = run_catastrophes(curves[i])) counts.push_back(static_cast<double>(*n));
      if (!g.runs.empty() && counts.size() == g.runs.size()) {
        g.catastrophes = xsq::robust_summary(counts);
        const size_t points = curves[g.runs[0]].size();
        g.catastrophe_curve.assign(points, 0.0);
        for (size_t k = 0; k < points; ++k) {
          double sum = 0.0;
          for (size_t i : g.runs) sum += static_cast<double>(curves[i][k].catastrophes);
          g.catastrophe_curve[k] = sum / static_cast<double>(g.runs.size());
        }
      }
    }
    if (reference < A) {
      for (auto& g : groups) {
        const Group& ref = group(g.config, g.environment, reference);
        g.relative = xsq::relative_step_difference(g.metric(), ref.metric());
        if (g.level_steps && ref.level_steps && g.level_reached > 0 && ref.level_reached > 0)
          g.level_relative = xsq::relative_step_difference(g.level_steps->quartiles.median,
                                                           ref.level_steps->quartiles.median);
      }
      compare();
    } else {
      comparisons.resize(groups.size());
    }
  }

  // The tables' metric of a group's runs, in seed order.
  std::vector<double> rewards_of(const Group& g) const {
    std::vector<double> v;
    for (size_t i : g.runs) v.push_back(metric(i).reward);
    return v;
  }
  std::vector<double> steps_of(const Group& g) const {
    std::vector<double> v;
    for (size_t i : g.runs) v.push_back(static_cast<double>(metric(i).step));
    return v;
  }
  std::vector<double> level_steps_of(const Group& g) const {
    std::vector<double> v;
    for (size_t i : g.runs) v.push_back(static_cast<double>(level[i]->step));
    return v;
  }

  // The paired comparisons against the reference, and Holm's correction over each table's family:
  // per configuration, every (environment, algorithm) of one statistic.
  void compare() {
    const size_t S = plan.environments.size(), A = plan.algorithms.size();
    comparisons.assign(groups.size(), std::nullopt);
    for (size_t g = 0; g < groups.size(); ++g) {
      const Group& gr = groups[g];
      if (gr.algorithm == reference) continue;
      const Group& ref = group(gr.config, gr.environment, reference);
      Comparison cmp;
      cmp.stable_reward = xsq::paired_difference(rewards_of(gr), rewards_of(ref));
      // As Table 5: no step comparison where every run of either failed.
      if (!gr.metric().all_failed() && !ref.metric().all_failed())
        cmp.stable_steps = xsq::paired_difference(steps_of(gr), steps_of(ref));
      if (gr.level_steps)
        cmp.level_steps = xsq::paired_difference(level_steps_of(gr), level_steps_of(ref));
      comparisons[g] = cmp;
    }
    using Member = std::optional<PairedDifference> Comparison::*;
    const auto holm = [&](size_t c, auto get) {
      std::vector<PairedDifference*> family;
      for (size_t g = c * S * A; g < (c + 1) * S * A; ++g)
        if (comparisons[g]) {
          PairedDifference* d = get(*comparisons[g]);
          if (d != nullptr) family.push_back(d);
        }
      std::vector<double> p;
      p.reserve(family.size());
      for (const auto* d : family) p.push_back(d->test.p);
      const std::vector<double> adjusted = xsq::holm_adjust(p);
      for (size_t k = 0; k < family.size(); ++k) family[k]->p_holm = adjusted[k];
    };
    for (size_t c = 0; c < plan.configs.size(); ++c) {
      for (Member m : {&Comparison::level_steps, &Comparison::stable_steps})
        holm(c, [m](Comparison& x) -> PairedDifference* { return (x.*m) ? &*(x.*m) : nullptr; });
      holm(c, [](Comparison& x) -> PairedDifference* { return &x.stable_reward; });
    }
  }
  const std::optional<Comparison>& comparison(size_t c, size_t s, size_t a) const {
    return comparisons[(c * plan.environments.size() + s) * plan.algorithms.size() + a];
  }

  const WorldInfo& world(size_t c, size_t s) const {
    return worlds[c * plan.environments.size() + s];
  }
  const Group& group(size_t c, size_t s, size_t a) const {
    return groups[(c * plan.environments.size() + s) * plan.algorithms.size() + a];
  }
  const StableMaximum& metric(size_t job) const {
    return plan.stable_window > 0 ? windowed[job] : to_end[job];
  }
  // The paper's cell for (configuration, environment, algorithm), when it applies.
  const PaperCell* paper(size_t c, size_t s, size_t a) const {
    const int k = world(c, s).paper;
    if (k == 0) return nullptr;
    const PaperRow* row = figures.row(plan.algorithms[a]);
    return row != nullptr ? &row->scenario[k - 1] : nullptr;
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
  std::string out = "config,env,algorithm,seed,step,mean_return\n";
  for (const auto& j : an.jobs) {
    const std::string prefix = csv_field(an.plan.configs[j.config].label) + "," +
                               csv_field(an.plan.environments[j.environment].label) + "," +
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

// p-values: six significant digits ("0.0123457", "1.90735e-06").
std::string p_num(double p) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", p);
  return buf;
}

std::string interval_json(const Interval& i) {
  return "[" + num(i.lo) + ", " + num(i.hi) + "]";
}

std::string robust_json(const RobustSummary& r) {
  return "{\"mean\": " + num(r.mean) + ", \"sd\": " + num(r.sd) + ", \"se\": " + num(r.se) +
         ", \"median\": " + num(r.quartiles.median) + ", \"q1\": " + num(r.quartiles.q1) +
         ", \"q3\": " + num(r.quartiles.q3) + ", \"mean_ci\": " + interval_json(r.mean_ci) + "}";
}

std::string difference_json(const PairedDifference& d) {
  return "{\"pairs\": " + std::to_string(d.pairs) + ", \"median\": " + num(d.median) +
         ", \"median_ci\": " + interval_json(d.median_ci) +
         ", \"nonzero\": " + std::to_string(d.test.n) + ", \"w_plus\": " + num(d.test.w_plus) +
         ", \"w_minus\": " + num(d.test.w_minus) + ", \"p\": " + p_num(d.test.p) +
         ", \"p_holm\": " + p_num(d.p_holm) + ", \"exact\": " + (d.test.exact ? "true" : "false") +
         "}";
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
  o += "  \"schema\": \"" + std::string(kSummarySchema) + "\",\n";
  o += "  \"protocol\": {\n";
  std::vector<std::string> labels;
  for (const auto& e : plan.environments) labels.push_back(e.label);
  o += "    \"envs\": " + json_list(labels, str) + ",\n";
  o += "    \"algorithms\": " + json_list(plan.algorithms, str) + ",\n";
  o += "    \"seeds\": " + json_list(plan.seeds, int_text) + ",\n";
  o += "    \"steps\": " + std::to_string(spec.steps) + ",\n";
  o += "    \"eval_every\": " + std::to_string(spec.eval_every) + ",\n";
  o += "    \"eval_episodes\": " + std::to_string(spec.eval_episodes) + ",\n";
  o += "    \"stable_window\": " + std::to_string(plan.stable_window) + ",\n";
  o += "    \"failed_step\": " + json_string(spec.failed_step) + ",\n";
  o += "    \"reference\": " + (spec.reference.empty() ? "null" : json_string(spec.reference)) +
       ",\n";
  o += "    \"level\": " + json_string(level_spec_text(plan.level)) + ",\n";
  o += "    \"statistics\": {\"bootstrap_seed\": " + std::to_string(kBootstrapSeed) +
       ", \"bootstrap_resamples\": " + std::to_string(kBootstrapResamples) +
       ", \"confidence\": 0.95, \"alpha\": " + shortest(kAlpha) +
       ", \"level_fraction\": " + shortest(kLevelFraction) +
       ", \"wilcoxon_exact_max\": " + std::to_string(kWilcoxonExactMax) + "},\n";
  o += "    \"set\": " + json_list(spec.sets, str) + ",\n";
  o += "    \"grid\": " + json_list(spec.grids, str) + ",\n";
  o += "    \"runs\": " + std::to_string(an.jobs.size()) + "\n";
  o += "  },\n";
  if (!an.common_base.empty()) o += "  \"base_map\": " + json_list(an.common_base, str) + ",\n";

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
      // The keys of environments the plan does not run play no part.
      const EnvironmentType* owner = environment_of_key(key.key);
      if (owner != nullptr &&
          std::none_of(plan.environments.begin(), plan.environments.end(),
                       [&](const PlanEnvironment& e) { return e.spec.name == owner->name; }))
        continue;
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
    for (size_t s = 0; s < plan.environments.size(); ++s) {
      const WorldInfo& w = an.world(c, s);
      // Drawn from the common base map at its scale (rows and columns of its layout), or from
      // its own layout.
      const bool scaled = !an.common_base.empty();
      o += "    {\"config\": " + json_string(plan.configs[c].label) +
           ", \"env\": " + json_string(plan.environments[s].label) +
           (scaled ? ", \"rows\": " + std::to_string(w.layout.size()) +
                         ", \"cols\": " + std::to_string(w.layout[0].size())
                   : std::string()) +
           ", \"states\": " + std::to_string(w.states) +
           ", \"actions\": " + std::to_string(w.actions) +
           (scaled || w.layout.empty() ? std::string()
                                       : ", \"layout\": " + json_list(w.layout, str)) +
           ", \"optimal_return\": " + optional_num(w.optimum) +
           ", \"reference_return\": " + optional_num(w.reference) +
           ", \"min_return\": " + optional_num(w.lowest) + ", \"level\": " + optional_num(w.level) +
           ", \"paper_setting\": " + (w.paper ? "true" : "false") + "}";
      o += (c + 1 < plan.configs.size() || s + 1 < plan.environments.size()) ? ",\n" : "\n";
    }
  }
  o += "  ],\n";

  o += "  \"runs\": [\n";
  for (size_t i = 0; i < an.jobs.size(); ++i) {
    const Job& j = an.jobs[i];
    o += "    {\"config\": " + json_string(plan.configs[j.config].label) +
         ", \"env\": " + json_string(plan.environments[j.environment].label) +
         ", \"algorithm\": " + json_string(plan.algorithms[j.algorithm]) +
         ", \"seed\": " + std::to_string(plan.seeds[j.seed]) +
         ", \"stable\": " + stable_json(an.to_end[i]);
    if (plan.stable_window > 0) o += ", \"stable_window\": " + stable_json(an.windowed[i]);
    o += ", \"failed\": ";
    o += an.metric(i).reward <= an.world(j.config, j.environment).min_return() ? "true" : "false";
    o += ", \"level\": ";
    if (an.level[i]) {
      const LevelReach& l = *an.level[i];
      o += std::string("{\"reached\": ") + (l.reached ? "true" : "false") +
           ", \"step\": " + std::to_string(l.step) + ", \"index\": " + std::to_string(l.index) +
           "}";
    } else {
      o += "null";
    }
    o += ", \"curve\": " +
         json_list(an.curves[i], [](const EvalPoint& p) { return num(p.mean_return); });
    const std::optional<int64_t> cat = run_catastrophes(an.curves[i]);
    o += ", \"catastrophes\": " + (cat ? std::to_string(*cat) : std::string("null")) + "}";
    o += i + 1 < an.jobs.size() ? ",\n" : "\n";
  }
  o += "  ],\n";

  o += "  \"groups\": [\n";
  for (size_t g = 0; g < an.groups.size(); ++g) {
    const Group& gr = an.groups[g];
    o += "    {\"config\": " + json_string(plan.configs[gr.config].label) +
         ", \"env\": " + json_string(plan.environments[gr.environment].label) +
         ", \"algorithm\": " + json_string(plan.algorithms[gr.algorithm]) +
         ", \"name\": " + json_string(xsq::algorithm_display_name(plan.algorithms[gr.algorithm])) +
         ", \"runs\": " + std::to_string(gr.runs.size()) + ",\n";
    o += "     \"stable\": " + group_stats_json(gr.to_end) + ",\n";
    if (gr.windowed) o += "     \"stable_window\": " + group_stats_json(*gr.windowed) + ",\n";
    o += "     \"relative_steps\": " + optional_num(gr.relative) + ",\n";
    o += "     \"robust\": {\"reward\": " + robust_json(gr.reward_r) +
         ",\n                \"step\": " + robust_json(gr.step_r) +
         ",\n                \"failed_ci\": " + interval_json(gr.failed_ci) + "},\n";
    const WorldInfo& wi = an.world(gr.config, gr.environment);
    if (gr.level_steps) {
      o += "     \"level\": {\"value\": " + num(*wi.level) +
           ", \"reached\": " + std::to_string(gr.level_reached) +
           ", \"censored\": " + std::to_string(gr.runs.size() - gr.level_reached) +
           ", \"not_reached_ci\": " + interval_json(gr.not_reached_ci) +
           ", \"relative_steps\": " + optional_num(gr.level_relative) +
           ",\n               \"step\": " + robust_json(*gr.level_steps) + "},\n";
    } else {
      o += "     \"level\": null,\n";
    }
    const std::optional<Comparison>& cmp = an.comparisons[g];
    if (cmp) {
      const auto diff = [](const std::optional<PairedDifference>& d) {
        return d ? difference_json(*d) : std::string("null");
      };
      const auto word = [&](const std::optional<PairedDifference>& d) {
        return d ? json_string(cmp->word(*d)) : std::string("null");
      };
      o += "     \"comparison\": {\"reference\": " + json_string(spec.reference) +
           ",\n                    \"level_steps\": " + diff(cmp->level_steps) +
           ",\n                    \"stable_steps\": " + diff(cmp->stable_steps) +
           ",\n                    \"stable_reward\": " + difference_json(cmp->stable_reward) +
           ",\n                    \"settles_lower\": " + (cmp->lower() ? "true" : "false") +
           ", \"level_verdict\": " + word(cmp->level_steps) +
           ", \"stable_verdict\": " + word(cmp->stable_steps) + "},\n";
    } else {
      o += "     \"comparison\": null,\n";
    }
    const PaperCell* p = an.paper(gr.config, gr.environment, gr.algorithm);
    if (p != nullptr) {
      o += "     \"paper\": {\"reward\": {\"mean\": " + num(p->reward) +
           ", \"se\": " + num(p->reward_se) + "}, \"step\": {\"mean\": " + num(p->steps) +
           ", \"se\": " + num(p->steps_se) + "}, \"relative_steps\": " +
           optional_num(an.paper_relative(gr.config, gr.environment, gr.algorithm)) + "},\n";
    } else {
      o += "     \"paper\": null,\n";
    }
    o += "     \"curve\": {\"steps\": " + json_list(gr.band.steps, int_text) + ",\n";
    o += "               \"mean\": " + json_list(gr.band.mean, num) + ",\n";
    o += "               \"sd\": " + json_list(gr.band.sd, num) + "},\n";
    if (gr.catastrophes) {
      o += "     \"catastrophes\": " + robust_json(*gr.catastrophes) + ",\n";
      o += "     \"catastrophe_curve\": {\"mean\": " + json_list(gr.catastrophe_curve, num) + "}}";
    } else {
      o += "     \"catastrophes\": null, \"catastrophe_curve\": null}";
    }
    o += g + 1 < an.groups.size() ? ",\n" : "\n";
  }
  o += "  ]\n}\n";
  return o;
}

// ---------------------------------------------------------------------------------------------
// tables.md

std::string table_header(const Analysis& an, size_t c, bool paper_columns) {
  std::string h = "| Algorithm |", rule = "|---|";
  for (size_t s = 0; s < an.plan.environments.size(); ++s) {
    const std::string k = "`" + md(an.plan.environments[s].label) + "`";
    h += " " + k + " |";
    rule += "---:|";
    if (paper_columns && an.world(c, s).paper) {
      h += " " + k + " paper |";
      rule += "---:|";
    }
  }
  return h + "\n" + rule + "\n";
}

// ---------------------------------------------------------------------------------------------
// tables.md: the level, robust and paired statistics (statistics.hpp, docs/protocol.md)

std::string p_cell(double p) {
  return p < 0.0001 ? std::string("< 0.0001") : fixed(p, 4);
}
std::string range_text(const Interval& i, int digits) {
  return fixed(i.lo, digits) + " to " + fixed(i.hi, digits);
}
// "median [Q1, Q3]; CI lo to hi" of a robust summary.
std::string robust_cell(const RobustSummary& r, int digits) {
  return fixed(r.quartiles.median, digits) + " [" + fixed(r.quartiles.q1, digits) + ", " +
         fixed(r.quartiles.q3, digits) + "]; CI " + range_text(r.mean_ci, digits);
}
// A paired difference in a cell: "median (CI lo to hi), p p_holm".
std::string difference_cell(const PairedDifference& d, int digits) {
  return fixed(d.median, digits) + " (" + range_text(d.median_ci, digits) + "), p " +
         p_cell(d.p_holm);
}
// A paired difference in a sentence.
std::string difference_text(const PairedDifference& d, int digits, const std::string& unit) {
  const auto p_is = [](double p) { return p < 0.0001 ? "p " + p_cell(p) : "p = " + p_cell(p); };
  return "median paired difference " + fixed(d.median, digits) + unit + ", 95 % CI " +
         range_text(d.median_ci, digits) + "; Wilcoxon " + p_is(d.test.p) +
         (d.test.exact ? " (exact)" : "") + ", Holm " + p_is(d.p_holm) + ", " +
         std::to_string(d.pairs) + " pairs";
}

std::string algorithm_header(const Analysis& an) {
  std::string h = "| Algorithm |", rule = "|---|";
  for (size_t s = 0; s < an.plan.environments.size(); ++s) {
    h += " `" + md(an.plan.environments[s].label) + "` |";
    rule += "---:|";
  }
  return h + "\n" + rule + "\n";
}

std::string statistics_tables(const Analysis& an, size_t c, bool compared) {
  const ExperimentPlan& plan = an.plan;
  const size_t S = plan.environments.size(), A = plan.algorithms.size();
  const auto name = [&](size_t a) { return md(xsq::algorithm_display_name(plan.algorithms[a])); };
  std::string o;
  bool any_level = false;
  for (size_t s = 0; s < S; ++s) any_level = any_level || an.world(c, s).level.has_value();

  // Steps to level L: the headline statistic where a level exists.
  o += "\n### Table 4L. Steps to level L\n\n";
  o += "The first evaluation step after which the run's greedy return never drops below L (a run "
       "whose last point is below L did not reach it and is counted at the budget, its last "
       "point's step" +
       (an.curves.empty() || an.curves[0].empty()
            ? std::string()
            : ", " + std::to_string(an.curves[0].back().step)) +
       "). L (`--level " + level_spec_text(plan.level) + "`):";
  for (size_t s = 0; s < S; ++s) {
    const WorldInfo& w = an.world(c, s);
    o += std::string(s ? ";" : "") + " `" + md(plan.environments[s].label) +
         "`: " + (w.level ? fixed(*w.level, 2) : std::string("none"));
  }
  o += ". Cells: median [interquartile range]; 95 % bootstrap CI of the mean; runs that reached "
       "L.\n\n";
  if (!any_level) {
    o += "No environment has a level (no optimum, no reference return, or `--level none`).\n";
  } else {
    o += algorithm_header(an);
    for (size_t a = 0; a < A; ++a) {
      o += "| " + name(a) + " |";
      for (size_t s = 0; s < S; ++s) {
        const Group& g = an.group(c, s, a);
        o += g.level_steps
                 ? " " + robust_cell(*g.level_steps, 0) + "; " + std::to_string(g.level_reached) +
                       "/" + std::to_string(g.runs.size()) + " |"
                 : std::string(" n/a |");
      }
      o += "\n";
    }
  }
  if (any_level && compared) {
    const std::string ref = name(an.reference);
    o += "\n### Table 5L. Relative steps to level L\n\n(median steps to L / median of " + ref +
         " - 1) x 100, from the medians of Table 4L: how many more steps (negative: fewer) each "
         "algorithm needs than " +
         ref +
         ". n/a where every run of either was censored. The comparisons in words come from the "
         "paired tests of Table 6L.\n\n" +
         algorithm_header(an);
    for (size_t a = 0; a < A; ++a) {
      if (a == an.reference) continue;
      o += "| " + name(a) + " |";
      for (size_t s = 0; s < S; ++s)
        o += " " +
             (an.group(c, s, a).level_steps ? percent(an.group(c, s, a).level_relative)
                                            : std::string("n/a")) +
             " |";
      o += "\n";
    }
  }
  // The robust summaries of the paper's metric.
  o += "\n### Table 3R. First stable maximum reward: median and bootstrap interval\n\n";
  o += "Median [interquartile range]; 95 % bootstrap CI of the mean (Table 3's means).\n\n";
  o += algorithm_header(an);
  for (size_t a = 0; a < A; ++a) {
    o += "| " + name(a) + " |";
    for (size_t s = 0; s < S; ++s) o += " " + robust_cell(an.group(c, s, a).reward_r, 2) + " |";
    o += "\n";
  }
  o += "\n### Table 4R. Steps to the first stable maximum: median and bootstrap interval\n\n";
  o += "Median [interquartile range]; 95 % bootstrap CI of the mean (Table 4's means).\n\n";
  o += algorithm_header(an);
  for (size_t a = 0; a < A; ++a) {
    o += "| " + name(a) + " |";
    for (size_t s = 0; s < S; ++s) o += " " + robust_cell(an.group(c, s, a).step_r, 0) + " |";
    o += "\n";
  }
  if (!compared) return o;

  const std::string ref = name(an.reference);
  const auto verdict_cell = [&](const Comparison& cmp, const std::optional<PairedDifference>& d) {
    if (!d) return std::string(" n/a |");
    return " **" + cmp.word(*d) + "**: " + difference_cell(*d, 0) + " |";
  };
  const std::string rule_text =
      "Runs of one seed form a pair; each cell is the verdict, the median of the paired "
      "differences (algorithm minus " +
      ref +
      ") with its 95 % bootstrap CI, and the Holm-adjusted p of the Wilcoxon signed-rank test "
      "(over this table's comparisons). Verdict: *faster* / *slower* when the adjusted p < 0.05, "
      "by the sign of the median difference (of W+ - W- when the median is 0), else *no "
      "detectable difference*; *faster but lower* when the algorithm also settles significantly "
      "lower (Table 6R).";
  if (any_level) {
    o += "\n### Table 6L. Steps to level L against " + ref + ", paired by seed\n\n" + rule_text +
         "\n\n" + algorithm_header(an);
    for (size_t a = 0; a < A; ++a) {
      if (a == an.reference) continue;
      o += "| " + name(a) + " |";
      for (size_t s = 0; s < S; ++s) {
        const Comparison& cmp = *an.comparison(c, s, a);
        o += verdict_cell(cmp, cmp.level_steps);
      }
      o += "\n";
    }
  }
  o += "\n### Table 6P. Steps to the first stable maximum against " + ref + ", paired by seed\n\n" +
       rule_text + " n/a where every run of either failed.\n\n" + algorithm_header(an);
  for (size_t a = 0; a < A; ++a) {
    if (a == an.reference) continue;
    o += "| " + name(a) + " |";
    for (size_t s = 0; s < S; ++s) {
      const Comparison& cmp = *an.comparison(c, s, a);
      o += verdict_cell(cmp, cmp.stable_steps);
    }
    o += "\n";
  }
  o += "\n### Table 6R. First stable maximum reward against " + ref + ", paired by seed\n\n";
  o += "The level each algorithm settles at: median of the paired reward differences (algorithm "
       "minus " +
       ref +
       ") with its 95 % bootstrap CI and the Holm-adjusted Wilcoxon p; *lower* where it is "
       "significantly lower (adjusted p < 0.05, negative direction).\n\n" +
       algorithm_header(an);
  for (size_t a = 0; a < A; ++a) {
    if (a == an.reference) continue;
    o += "| " + name(a) + " |";
    for (size_t s = 0; s < S; ++s) {
      const Comparison& cmp = *an.comparison(c, s, a);
      o += std::string(" ") + (cmp.lower() ? "**lower**: " : "") +
           difference_cell(cmp.stable_reward, 2) + " |";
    }
    o += "\n";
  }
  // The comparisons in words: from the verdict rule only.
  o += "\n";
  for (size_t s = 0; s < S; ++s) {
    for (size_t a = 0; a < A; ++a) {
      if (a == an.reference) continue;
      const Comparison& cmp = *an.comparison(c, s, a);
      const WorldInfo& w = an.world(c, s);
      o += "- `" + md(plan.environments[s].label) + "`: " + name(a) + " against " + ref + ": ";
      bool faster = false;
      if (cmp.level_steps) {
        o += "steps to level " + fixed(*w.level, 2) + ": **" + cmp.word(*cmp.level_steps) + "** (" +
             difference_text(*cmp.level_steps, 0, " steps") + "); ";
        faster = faster || step_verdict(*cmp.level_steps) == Verdict::Faster;
      }
      o += "steps to the first stable maximum: ";
      if (cmp.stable_steps) {
        o += "**" + cmp.word(*cmp.stable_steps) + "** (" +
             difference_text(*cmp.stable_steps, 0, " steps") + ")";
        faster = faster || step_verdict(*cmp.stable_steps) == Verdict::Faster;
      } else {
        o += "n/a (every run of one of them failed)";
      }
      o += ". First stable maximum reward: " + difference_text(cmp.stable_reward, 2, "");
      if (faster)
        o += cmp.lower() ? ": faster but settles significantly lower"
                         : ": faster without settling significantly lower";
      o += ".\n";
    }
  }
  return o;
}

// How the statistics are computed, once after the configurations.
std::string statistics_note(const Analysis& an) {
  if (an.worlds.empty()) return std::string();
  return "\nStatistics (docs/protocol.md, \"Statistics\"): medians and quartiles by linear "
         "interpolation (type 7); bootstrap intervals are percentile intervals of " +
         std::to_string(kBootstrapResamples) + " resamples drawn with libxsq's Rng seeded " +
         std::to_string(kBootstrapSeed) +
         " (the same on every machine); the failure rate's interval (Failed runs) is Wilson's at "
         "95 %; the Wilcoxon signed-rank test drops zero differences and is exact for up to " +
         std::to_string(kWilcoxonExactMax) +
         " nonzero differences without ties, else the normal approximation with tie and "
         "continuity corrections; Holm's correction runs over each table's comparisons.\n";
}

// Table C: catastrophes during learning (docs/algorithms.md, "Catastrophes"), where some run of
// the configuration had one; empty otherwise.
std::string catastrophe_table(const Analysis& an, size_t c) {
  const ExperimentPlan& plan = an.plan;
  const size_t S = plan.environments.size(), A = plan.algorithms.size();
  bool any = false;
  for (size_t s = 0; s < S; ++s)
    for (size_t a = 0; a < A; ++a) {
      const auto& g = an.group(c, s, a).catastrophes;
      any = any || (g && g->mean > 0.0);  // the counts are >= 0
    }
  if (!any) return "";
  std::string o =
      "\n### Table C. Catastrophes during learning\n\nThe catastrophic steps (a cliff, a hole, a "
      "fallen pole: docs/algorithms.md, \"Catastrophes\") among a run's learning steps up to its "
      "last evaluation: median [Q1, Q3]; CI of the mean. summary.json holds their cumulative curve "
      "(`groups[].catastrophe_curve`).\n\n" +
      algorithm_header(an);
  for (size_t a = 0; a < A; ++a) {
    o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
    for (size_t s = 0; s < S; ++s) {
      const auto& g = an.group(c, s, a).catastrophes;
      o += " " + (g ? robust_cell(*g, 1) : std::string("n/a")) + " |";
    }
    o += "\n";
  }
  return o;
}

std::string tables_md(const Analysis& an) {
  const ExperimentPlan& plan = an.plan;
  const RunSpec& spec = an.spec;
  const size_t S = plan.environments.size(), A = plan.algorithms.size();
  const size_t points = an.curves.empty() ? 0 : an.curves[0].size();
  std::string o = "# xsq-experiment results\n\n";
  o += std::to_string(an.jobs.size()) + " runs: " + std::to_string(plan.configs.size()) +
       " configuration(s) x " + std::to_string(S) + " environment(s) x " + std::to_string(A) +
       " algorithm(s) x " + std::to_string(plan.seeds.size()) + " seeds (" +
       seeds_text(plan.seeds) + "). " + std::to_string(spec.steps) +
       " learning steps per run, greedy evaluation every " + std::to_string(spec.eval_every) +
       " steps on " + std::to_string(spec.eval_episodes) + " test episodes (" +
       std::to_string(points) + " points per curve).\n\n";
  // Each environment by its label; those of one registered environment that follow each other
  // share its one-line doc.
  o += "Environments:";
  for (size_t e = 0; e < S; ++e) {
    const std::string& name = plan.environments[e].spec.name;
    const bool same_as_before = e > 0 && plan.environments[e - 1].spec.name == name;
    o += std::string(e == 0           ? " "
                     : same_as_before ? ", "
                                      : "; ") +
         "`" + md(plan.environments[e].label) + "`";
    if (e + 1 == S || plan.environments[e + 1].spec.name != name)
      o += " (" + md(find_environment(name).doc) + ")";
  }
  o += ".";
  if (!spec.sets.empty()) {
    o += " Settings (`--set`):";
    for (const auto& s : spec.sets) o += " `" + md(s) + "`";
    o += ".";
  }
  o += "\n\n";
  // The threshold of a failed run in each environment (of the first configuration).
  std::string lowest;
  for (size_t e = 0; e < S && !an.worlds.empty(); ++e) {
    const auto& w = an.world(0, e);
    lowest += std::string(e ? "; " : "") +
              (S > 1 ? "`" + md(plan.environments[e].label) + "`: " : "") +
              (w.lowest ? fixed(*w.lowest, 0) : std::string("none: the environment has no model"));
  }
  o += "Metric: the first stable maximum of each run's curve (docs/protocol.md): the value the "
       "curve holds ";
  o += plan.stable_window > 0
           ? "over a window of " + std::to_string(plan.stable_window) + " evaluation points"
           : std::string("from a point to the end");
  o += ", maximised over the points, and the first step where it is reached (a curve flat from "
       "the start gives step 0, one still rising at its last point that point's step). A run "
       "whose first stable maximum is at most the return of an episode that never succeeds (" +
       lowest + ") failed; its step is ";
  o += plan.failed_step == FailedStep::Budget
           ? "the last point's (`--failed-step budget`)"
           : "where the curve came down to the minimum for good, 0 for a run that never left "
             "it, so a mean step over cells with failed runs says little (`--failed-step "
             "budget` gives failed runs the last point's step instead)";
  o += ". Cells are the mean ± standard error over the runs.\n\nTables 3, 4 and 5 are the paper's "
       "(from means); the headline statistic is the steps to level L (Table 4L), and every "
       "comparison in words comes from the paired tests of Tables 6L, 6P and 6R (the verdict "
       "rule of docs/protocol.md, \"Statistics\").\n";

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
    // The reference row: the optimum where value iteration gives one, else the environment's
    // documented "solved" return (Environment::reference_return), marked as such.
    bool optima = false, references = false;
    for (size_t s = 0; s < S; ++s) {
      const WorldInfo& w = an.world(c, s);
      optima = optima || w.optimum.has_value();
      references = references || (!w.optimum && w.reference);
    }
    o +=
        references ? (optima ? "| *optimum* / *reference* |" : "| *reference* |") : "| *optimum* |";
    for (size_t s = 0; s < S; ++s) {
      const WorldInfo& w = an.world(c, s);
      const std::string cell = w.optimum     ? fixed(*w.optimum, 2)
                               : w.reference ? fixed(*w.reference, 2) + (optima ? " (ref.)" : "")
                                             : std::string("n/a");
      o += " " + cell + " |";
      if (w.paper) o += " — |";
    }
    o += "\n\n";
    if (optima)
      o += "*optimum*: the optimal expected undiscounted return within the episode step limit "
           "(finite-horizon value iteration on the environment's exact model).\n";
    if (references)
      o += std::string(optima ? "*reference* (ref.)" : "*reference*") +
           ": the task's documented \"solved\" return (Environment::reference_return(), e.g. "
           "Gymnasium's reward threshold), for an environment without an exact model to "
           "solve.\n";
    // Failed runs.
    o += "\n### Failed runs\n\n";
    o += "Runs whose first stable maximum is at most the return of an episode that never "
         "succeeds (Environment::failure_return()), with the Wilson 95 % interval of the failure "
         "rate.\n\n";
    o += table_header(an, c, false);
    for (size_t a = 0; a < A; ++a) {
      o += "| " + md(xsq::algorithm_display_name(plan.algorithms[a])) + " |";
      for (size_t s = 0; s < S; ++s) {
        const Group& gr = an.group(c, s, a);
        const GroupSummary& g = gr.metric();
        o += " " + std::to_string(g.failed) + "/" + std::to_string(g.runs) + " [" +
             fixed(gr.failed_ci.lo, 2) + ", " + fixed(gr.failed_ci.hi, 2) + "] |";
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
    const bool compared = an.reference < A && A > 1;
    if (an.reference < A && A == 1) {
      o += "Only the reference algorithm was run: nothing to compare.\n";
    } else if (an.reference >= A) {
      o += "Table 5 compares every algorithm with a reference (XSQ-Learning, `xsq`); it was not "
           "run. Add it to `--algorithms` or name another with `--reference`.\n";
    } else {
      const std::string ref_name = xsq::algorithm_display_name(plan.algorithms[an.reference]);
      o += "(steps / steps of " + md(ref_name) +
           " - 1) x 100: how many more steps (negative: fewer) each algorithm needs than " +
           md(ref_name) +
           ", from the means of Table 4. n/a where every run failed. The "
           "comparisons in words come from the paired tests below, not from these means.\n\n";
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
    }
    o += statistics_tables(an, c, compared);
    o += catastrophe_table(an, c);
  }
  o += statistics_note(an);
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
  const auto failed = [&](int err, bool created) {
    if (created) ::unlink(path.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + std::strerror(err));
  };
  using testing_only::io_fault;  // the I/O torture tests' fault points (text_file.hpp)
  const int fd =
      io_fault() ? -1 : ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) failed(errno, false);
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = io_fault() ? -1 : ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      failed(err, true);
    }
    done += static_cast<size_t>(n);
  }
  if (io_fault()) {
    ::close(fd);
    failed(EIO, true);
  }
  if (::close(fd) != 0) failed(errno, true);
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

namespace {

std::string hex64(uint64_t v) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string spec_text(const std::vector<std::string>& lines) {
  std::string t;
  for (const auto& l : lines) t += l + "\n";
  return t;
}

// The number of runs of shard `shard` of `count` in a plan of `total` runs (shard_jobs()).
size_t runs_of_shard(size_t shard, size_t count, size_t total) {
  return total / count + (shard - 1 < total % count ? 1 : 0);
}

// A number in a message: %.15g ("-200", "1e+308"), %.17g when that does not read back.
std::string message_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Text of a part quoted in a message: bytes outside printable ASCII as \\xHH, at most 40.
std::string printable(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  return text.size() > 40 ? out + "..." : out;
}

}  // namespace

void write_part(const std::string& path, const Part& part) {
  const auto refuse = [&](const std::string& why) {
    throw std::runtime_error("cannot write part '" + path + "': " + why);
  };
  if (part.count < 1 || part.count > kMaxShards || part.shard < 1 || part.shard > part.count)
    refuse("shard " + std::to_string(part.shard) + "/" + std::to_string(part.count) +
           " is outside 1 <= I <= N <= " + std::to_string(kMaxShards));
  if (part.total_jobs > kMaxRuns) refuse("more than " + std::to_string(kMaxRuns) + " runs");
  std::string o = "xsq-experiment-part " + std::to_string(kPartVersion) + "\n";
  o += "shard " + std::to_string(part.shard) + " " + std::to_string(part.count) + "\n";
  o += "total " + std::to_string(part.total_jobs) + "\n";
  for (const auto& l : part.spec_lines) o += "spec " + l + "\n";
  o += "spec-fnv1a64 " + hex64(fnv1a64(spec_text(part.spec_lines))) + "\n";
  char buf[64];
  for (const auto& run : part.runs) {
    if (run.second.size() > kMaxCurvePoints)
      refuse("a curve of more than " + std::to_string(kMaxCurvePoints) + " points");
    // What merge refuses (check_part_curve) is not written.
    for (size_t k = 0; k < run.second.size(); ++k)
      if (!std::isfinite(run.second[k].mean_return))
        refuse("run " + std::to_string(run.first) + ", point " + std::to_string(k) +
               ": the mean return is not finite (" + message_number(run.second[k].mean_return) +
               "), which merge refuses");
    std::string line = "run " + std::to_string(run.first) + " " + std::to_string(run.second.size());
    for (const auto& p : run.second) {
      // Version 4: each point's cumulative catastrophes after its step and value.
      std::snprintf(buf, sizeof buf, " %lld %a %lld", static_cast<long long>(p.step), p.mean_return,
                    static_cast<long long>(p.catastrophes));
      line += buf;
    }
    if (line.size() >= kMaxPartLineBytes)
      refuse("a line of more than " + byte_size_text(kMaxPartLineBytes));
    o += line + "\n";
  }
  o += "end fnv1a64 " + hex64(fnv1a64(o)) + "\n";
  if (o.size() > kMaxPartBytes)
    refuse("more than " + byte_size_text(kMaxPartBytes) + " (use more shards)");
  // ".<name>.tmp-<pid>" beside it, fsync'ed and renamed over it (removed on failure).
  try {
    write_file_atomic(path, o, "");
  } catch (const Error& e) {
    throw std::runtime_error(e.what());
  }
}

Part read_part(const std::string& path) {
  const std::string text = read_text_file(path, kMaxPartBytes, "part");
  Part part;
  part.path = path;
  size_t n = 0;  // the line being read
  const auto bad = [&](const std::string& field, const std::string& why) {
    fail(ErrorCode::Parse,
         "part '" + path + "', line " + std::to_string(n) + ", field '" + field + "': " + why);
  };
  // The version first, so that an old part is named as such rather than as corrupted.
  const std::string magic = "xsq-experiment-part ";
  const size_t first_end = text.find('\n');
  const std::string first = text.substr(0, std::min(first_end, size_t{64}));
  n = 1;
  if (first.compare(0, magic.size(), magic) != 0)
    bad("header", "not an xsq-experiment part (no 'xsq-experiment-part " +
                      std::to_string(kPartVersion) + "' line)");
  // Version 3 (1.0.0) is read too: its points carry no catastrophe counts (-1: unknown).
  const bool v3 = first == magic + "3";
  if (first != magic + std::to_string(kPartVersion) && !v3)
    bad("header", "part format version '" + printable(first.substr(magic.size())) +
                      "' is not read by this xsq-experiment (it reads versions 3 and " +
                      std::to_string(kPartVersion) +
                      "; version 1 parts carry no checksum): "
                      "run the shard again with this version");
  // The checksum of everything before the last line, "end fnv1a64 HEX".
  n = static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
  if (text.back() != '\n')
    bad("end fnv1a64", "the part is incomplete (it does not end with a line break)");
  const size_t last_start = text.rfind('\n', text.size() - 2) + 1;
  const std::string last = text.substr(last_start, text.size() - 1 - last_start);
  const std::string end_tag = "end fnv1a64 ";
  if (last.compare(0, end_tag.size(), end_tag) != 0 || last.size() != end_tag.size() + 16)
    bad("end fnv1a64",
        "the part is incomplete or damaged: its last line is not 'end fnv1a64 <checksum>'");
  const std::string stored = last.substr(end_tag.size());
  const std::string actual = hex64(fnv1a64(text.substr(0, last_start)));
  if (stored != actual)
    bad("end fnv1a64", "checksum " + stored + " does not match the content (" + actual +
                           "): the part is corrupted or was edited");
  const size_t end_line = n;

  // The lines, in their order: header, shard, total, spec..., spec-fnv1a64, run..., end.
  const auto to_size = [&](const std::string& field, const std::string& t, size_t max) {
    if (t.empty() || t.size() > 20 || t.find_first_not_of("0123456789") != std::string::npos)
      bad(field, "'" + printable(t) + "' is not a count");
    errno = 0;
    const unsigned long long v = std::strtoull(t.c_str(), nullptr, 10);
    if (errno == ERANGE || v > max)
      bad(field, t + " is more than the limit of " + std::to_string(max));
    return static_cast<size_t>(v);
  };
  enum class Stage { Shard, Total, Spec, Runs } stage = Stage::Shard;
  bool have_spec_sum = false;
  size_t pos = first_end + 1;
  n = 1;
  while (pos < last_start) {
    ++n;
    const size_t eol = text.find('\n', pos);
    if (eol - pos >= kMaxPartLineBytes)
      bad("line", "longer than the limit of " + byte_size_text(kMaxPartLineBytes));
    const std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    const size_t sp = line.find(' ');
    const std::string kind = line.substr(0, sp);
    const std::string rest = sp == std::string::npos ? std::string() : line.substr(sp + 1);
    std::istringstream ls(rest);
    if (kind == "shard" && stage == Stage::Shard) {
      std::string i, c, extra;
      ls >> i >> c;
      if (ls >> extra) bad("shard", "text after 'shard I N'");
      part.count = to_size("shard", c, kMaxShards);
      part.shard = to_size("shard", i, part.count);
      if (part.count < 1 || part.shard < 1) bad("shard", "needs 1 <= I <= N");
      stage = Stage::Total;
    } else if (kind == "total" && stage == Stage::Total) {
      std::string t, extra;
      ls >> t;
      if (ls >> extra) bad("total", "text after 'total T'");
      part.total_jobs = to_size("total", t, kMaxRuns);
      stage = Stage::Spec;
    } else if (kind == "spec" && stage == Stage::Spec && !have_spec_sum) {
      part.spec_lines.push_back(rest);
    } else if (kind == "spec-fnv1a64" && stage == Stage::Spec && !have_spec_sum) {
      if (rest != hex64(fnv1a64(spec_text(part.spec_lines))))
        bad("spec-fnv1a64",
            "the checksum of the experiment description does not match it: the "
            "description was edited");
      have_spec_sum = true;
      stage = Stage::Runs;
    } else if (kind == "run" && stage == Stage::Runs) {
      std::string idx, cnt;
      ls >> idx >> cnt;
      const size_t index = to_size("run", idx, part.total_jobs == 0 ? 0 : part.total_jobs - 1);
      if (index % part.count != part.shard - 1)
        bad("run", "run " + idx + " is not one of shard " + std::to_string(part.shard) + "/" +
                       std::to_string(part.count) + "'s");
      if (!part.runs.empty() && index <= part.runs.back().first)
        bad("run", "run " + idx + " is out of order or repeated");
      if (part.runs.size() == runs_of_shard(part.shard, part.count, part.total_jobs))
        bad("run", "more runs than the shard's " +
                       std::to_string(runs_of_shard(part.shard, part.count, part.total_jobs)));
      // Every point takes at least 4 characters (" S V"): a count the line cannot hold is
      // refused before anything is allocated.
      const size_t points = to_size("run", cnt, kMaxCurvePoints);
      if (points > line.size() / 4)
        bad("run", "run " + idx + " announces " + cnt + " points; its line cannot hold them");
      std::vector<EvalPoint> curve(points);
      for (size_t k = 0; k < points; ++k) {
        EvalPoint& p = curve[k];
        std::string st, val, cat;
        const std::string at = "run " + idx + ", point " + std::to_string(k);
        if (!(ls >> st >> val) || (!v3 && !(ls >> cat)))
          bad("run", at + ": the curve is shorter than announced");
        char* end = nullptr;
        errno = 0;
        p.step = std::strtoll(st.c_str(), &end, 10);
        if (st.empty() || *end != '\0' || errno == ERANGE)
          bad("run", at + ": bad step '" + printable(st) + "'");
        // (An overflow reads as infinity; a subnormal value, which sets ERANGE too, is valid.)
        p.mean_return = std::strtod(val.c_str(), &end);
        if (val.empty() || *end != '\0' || !std::isfinite(p.mean_return))
          bad("run", at + ": bad value '" + printable(val) + "'");
        if (v3) {
          p.catastrophes = -1;
        } else {
          errno = 0;
          p.catastrophes = std::strtoll(cat.c_str(), &end, 10);
          if (cat.empty() || *end != '\0' || errno == ERANGE || p.catastrophes < 0 ||
              cat.find_first_not_of("0123456789") != std::string::npos)
            bad("run", at + ": bad catastrophe count '" + printable(cat) + "'");
          if (k > 0 && p.catastrophes < curve[k - 1].catastrophes)
            bad("run", at + ": the catastrophe count " + cat +
                           " is less than the previous point's (it is cumulative)");
        }
      }
      std::string extra;
      if (ls >> extra) bad("run", "run " + idx + ": the curve is longer than announced");
      part.runs.emplace_back(index, std::move(curve));
      part.run_lines.push_back(n);
    } else {
      bad(kind.empty() ? std::string("line") : printable(kind),
          "unexpected line '" + printable(line) + "'" +
              " (the order is: header, shard, total, spec..., spec-fnv1a64, run..., end)");
    }
  }
  n = end_line;
  if (stage != Stage::Runs)
    bad("end", "the part ends before its runs (no shard, total or spec-fnv1a64 line)");
  const size_t expected = runs_of_shard(part.shard, part.count, part.total_jobs);
  if (part.runs.size() != expected)
    bad("run", "the part holds " + std::to_string(part.runs.size()) + " runs; shard " +
                   std::to_string(part.shard) + "/" + std::to_string(part.count) + " of " +
                   std::to_string(part.total_jobs) + " runs has " + std::to_string(expected));
  return part;
}

void check_part_curve(const ExperimentPlan& plan, const Job& job,
                      const std::vector<EvalPoint>& curve,
                      const std::optional<ReturnBounds>& bounds, const std::string& where) {
  const std::vector<int64_t> steps = evaluation_steps(plan.configs.at(job.config).config);
  const auto bad = [&](const std::string& why) {
    fail(ErrorCode::Parse, where + ", field 'run' (run " + std::to_string(job.index) + "): " + why);
  };
  if (curve.size() != steps.size())
    bad(std::to_string(curve.size()) + " points; the experiment evaluates every run at " +
        std::to_string(steps.size()));
  // A mean of sums of rewards: rounding may leave it a hair outside the exact bounds.
  const auto slack = [](double b) { return 1e-9 * std::max(1.0, std::fabs(b)); };
  for (size_t k = 0; k < curve.size(); ++k) {
    const EvalPoint& p = curve[k];
    const std::string at = "point " + std::to_string(k) + ": ";
    if (p.step != steps[k])
      bad(at + "step " + std::to_string(p.step) + ", but the experiment evaluates at step " +
          std::to_string(steps[k]));
    if (!std::isfinite(p.mean_return)) bad(at + "the mean return is not finite");
    if (bounds && (p.mean_return < bounds->lowest - slack(bounds->lowest) ||
                   p.mean_return > bounds->highest + slack(bounds->highest)))
      bad(at + "mean return " + message_number(p.mean_return) + " is outside [" +
          message_number(bounds->lowest) + ", " + message_number(bounds->highest) +
          "], the returns an episode of this environment can have (max_steps x its lowest and "
          "highest reward)");
  }
}

}  // namespace xsq
