#include "xsq/experiment/experiment.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <tuple>

#include "xsq/core/agent.hpp"
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/experiment/paper.hpp"

namespace xsq {

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return std::string();
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Configurations and sweeps

SweepAxis parse_sweep_axis(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    fail(ErrorCode::InvalidArgument, "expected KEY=V1,V2,..., got '" + text + "'");
  SweepAxis axis;
  axis.key = trim(text.substr(0, eq));
  if (find_key(axis.key) == nullptr)
    fail(ErrorCode::UnknownKey, "unknown configuration key '" + axis.key + "'");
  const std::string list = text.substr(eq + 1);
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    const std::string value =
        trim(list.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (value.empty())
      fail(ErrorCode::InvalidArgument,
           "configuration key '" + axis.key + "': empty value in the list '" + list + "'");
    if (std::find(axis.values.begin(), axis.values.end(), value) != axis.values.end())
      fail(ErrorCode::InvalidArgument,
           "configuration key '" + axis.key + "': value '" + value + "' is given twice");
    Config probe;
    probe.set_from_string(axis.key, value);  // throws naming the key
    axis.values.push_back(value);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return axis;
}

std::vector<LabelledConfig> expand_sweep(const Config& base, const std::vector<SweepAxis>& axes) {
  std::set<std::string> keys;
  size_t total = 1;
  for (const auto& a : axes) {
    if (!keys.insert(a.key).second)
      fail(ErrorCode::InvalidArgument,
           "configuration key '" + a.key + "' is swept twice (give all its values in one list)");
    if (a.values.empty())
      fail(ErrorCode::InvalidArgument, "configuration key '" + a.key + "' has no values");
    total *= a.values.size();
  }
  std::vector<LabelledConfig> out;
  out.reserve(total);
  for (size_t i = 0; i < total; ++i) {
    LabelledConfig lc;
    lc.config = base;
    // Mixed-radix digits of i, the first axis most significant.
    std::vector<size_t> digit(axes.size());
    size_t rest = i;
    for (size_t a = axes.size(); a-- > 0;) {
      digit[a] = rest % axes[a].values.size();
      rest /= axes[a].values.size();
    }
    for (size_t a = 0; a < axes.size(); ++a) {
      const std::string& v = axes[a].values[digit[a]];
      lc.config.set_from_string(axes[a].key, v);
      lc.values.emplace_back(axes[a].key, v);
      if (!lc.label.empty()) lc.label += ", ";
      lc.label += axes[a].key + "=" + v;
    }
    if (lc.label.empty()) lc.label = "default";
    out.push_back(std::move(lc));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The plan and its jobs

std::vector<Job> make_jobs(const ExperimentPlan& plan) {
  std::vector<Job> jobs;
  jobs.reserve(plan.configs.size() * plan.environments.size() * plan.algorithms.size() *
               plan.seeds.size());
  for (size_t c = 0; c < plan.configs.size(); ++c)
    for (size_t s = 0; s < plan.environments.size(); ++s)
      for (size_t a = 0; a < plan.algorithms.size(); ++a)
        for (size_t k = 0; k < plan.seeds.size(); ++k) jobs.push_back({jobs.size(), c, s, a, k});
  return jobs;
}

std::vector<Job> shard_jobs(const std::vector<Job>& jobs, size_t shard, size_t count) {
  if (count < 1 || shard < 1 || shard > count)
    fail(ErrorCode::OutOfRange,
         "shard " + std::to_string(shard) + "/" + std::to_string(count) + ": need 1 <= I <= N");
  std::vector<Job> out;
  for (const auto& j : jobs)
    if (j.index % count == shard - 1) out.push_back(j);
  return out;
}

PlanEnvironment plan_environment(const std::string& text) {
  PlanEnvironment env;
  env.spec = parse_environment_spec(text);
  env.label = environment_spec_text(env.spec);
  return env;
}

Config world_config(const ExperimentPlan& plan, size_t config, size_t environment) {
  Config cfg = plan.configs.at(config).config;
  for (const auto& [key, value] : plan.environments.at(environment).spec.values)
    cfg.set_from_string(key, value);
  return cfg;
}

std::unique_ptr<Environment> make_world(const ExperimentPlan& plan, size_t config,
                                        size_t environment) {
  return make_environment(plan.environments.at(environment).spec.name,
                          world_config(plan, config, environment));
}

std::optional<double> lowest_return(const Environment& env) {
  return env.failure_return();
}

TrainOptions experiment_train_options(const Config& cfg, uint64_t seed) {
  TrainOptions o = train_options_from_config(cfg);
  o.seed = seed;
  if (o.steps < 0) fail(ErrorCode::OutOfRange, "train.steps must be >= 0");
  if (o.eval_every < 1)
    fail(ErrorCode::OutOfRange, "train.eval_every must be >= 1 (the protocol needs a curve)");
  if (!o.eval_at_start && o.steps < o.eval_every)
    fail(ErrorCode::OutOfRange,
         "train.steps < train.eval_every with train.eval_at_start = false leaves no evaluation");
  return o;
}

std::vector<int64_t> evaluation_steps(const Config& cfg) {
  const TrainOptions o = experiment_train_options(cfg, 0);
  std::vector<int64_t> steps;
  const int64_t n = o.steps / o.eval_every;
  if (static_cast<uint64_t>(n) >= kMaxCurvePoints)
    fail(ErrorCode::OutOfRange, "train.steps / train.eval_every: " + std::to_string(n) +
                                    " evaluation points per run is more than the limit of " +
                                    std::to_string(kMaxCurvePoints));
  steps.reserve(static_cast<size_t>(n) + 1);
  if (o.eval_at_start) steps.push_back(0);
  for (int64_t k = 1; k <= n; ++k) steps.push_back(k * o.eval_every);
  return steps;
}

std::optional<ReturnBounds> return_bounds(const Environment& env) {
  const FiniteModel* m = env.model();
  if (m == nullptr || env.max_steps() <= 0) return std::nullopt;
  double lowest = 0.0, highest = 0.0;
  std::vector<Outcome> out;
  for (int32_t s = 0; s < env.num_states(); ++s) {
    if (m->is_terminal(s)) continue;
    for (int32_t a = 0; a < env.num_actions(); ++a) {
      m->outcomes(s, a, out);
      for (const auto& t : out) {
        lowest = std::min(lowest, t.reward);
        highest = std::max(highest, t.reward);
      }
    }
  }
  return ReturnBounds{lowest * env.max_steps(), highest * env.max_steps()};
}

SimilarityFactory shared_similarity_factory(SimilarityFactory inner) {
  struct Instances {
    std::mutex mutex;
    std::map<std::pair<std::string, std::string>, std::shared_ptr<Similarity>> made;
  };
  auto instances = std::make_shared<Instances>();
  return [inner = std::move(inner), instances](const std::string& name, const std::string& params) {
    const std::lock_guard<std::mutex> lock(instances->mutex);
    auto& slot = instances->made[{name, params}];
    if (!slot) slot = inner(name, params);  // an error leaves the slot empty
    return slot;
  };
}

std::string agent_memory_note(const Agent& agent, size_t min_bytes) {
  const double q = static_cast<double>(agent.q().size()) * sizeof(double);
  double nb = 0.0;
  std::string how;
  const auto* p = dynamic_cast<const PropagatingAgent*>(&agent);
  if (p != nullptr && p->propagator() != nullptr) {
    const PairNeighbourhoods& n = p->propagator()->neighbourhoods();
    nb = static_cast<double>(n.memory_bytes());
    if (n.mode() == NeighbourMode::Brute)
      how = " (brute force: features only)";
    else if (n.stencil())
      how = " (" + n.stencil_note() + ")";
    else if (n.lsh())
      how = " (" + n.lsh_note() + "; lists: " + std::to_string(n.cached_pairs()) + " pairs cached)";
    else
      how = " (lists: " + std::to_string(n.cached_pairs()) + " pairs cached, " +
            std::to_string(n.distinct_lists()) + " distinct lists)";
  }
  if (q + nb < static_cast<double>(min_bytes)) return std::string();
  char buf[96];
  std::snprintf(buf, sizeof buf, "Q-table %.1f MiB", q / 1048576.0);
  std::string out = buf;
  if (p != nullptr && p->propagator() != nullptr) {
    std::snprintf(buf, sizeof buf, ", neighbourhoods %.1f MiB", nb / 1048576.0);
    out += buf + how;
  }
  return out;
}

std::vector<EvalPoint> run_job(const ExperimentPlan& plan, const Job& job,
                               const SimilarityFactory& similarities, std::string* memory) {
  const Config cfg = world_config(plan, job.config, job.environment);
  const std::unique_ptr<Environment> world =
      make_environment(plan.environments.at(job.environment).spec.name, cfg);
  // The agent's own stream (`seed`: double_q's role draws) follows the run's seed unless the
  // configuration sets it.
  Config agent_cfg = cfg;
  if (!cfg.is_set("seed")) agent_cfg.set("seed", static_cast<int64_t>(plan.seeds.at(job.seed)));
  auto agent = make_agent(plan.algorithms.at(job.algorithm), *world, agent_cfg, similarities);
  std::vector<EvalPoint> curve =
      train(*agent, *world, experiment_train_options(cfg, plan.seeds.at(job.seed)));
  if (memory != nullptr) *memory = agent_memory_note(*agent, kMemoryNoteBytes);
  return curve;
}

std::vector<std::string> keys_not_read(const std::string& algorithm) {
  const AlgorithmSpec* own = find_algorithm(algorithm);
  if (own == nullptr) fail(ErrorCode::InvalidArgument, "unknown algorithm '" + algorithm + "'");
  std::set<std::string> read(own->shared_keys.begin(), own->shared_keys.end());
  for (const KeySpec& k : own->keys) read.insert(k.key);
  std::set<std::string> others;
  for (const AlgorithmSpec& spec : algorithms()) {
    for (const KeySpec& k : spec.keys)
      if (read.count(k.key) == 0) others.insert(k.key);
    for (const std::string& k : spec.shared_keys)
      if (read.count(k) == 0) others.insert(k);
  }
  return {others.begin(), others.end()};
}

std::vector<size_t> first_equivalent_jobs(const ExperimentPlan& plan,
                                          const std::vector<Job>& jobs) {
  // Per (algorithm, configuration): the first configuration with the same values of the keys the
  // algorithm reads (each key with its value's type and exact text, the shortest that reads back
  // as the same double, its length first; explicit values are in key order).
  const size_t nc = plan.configs.size();
  std::vector<size_t> same(plan.algorithms.size() * nc);
  for (size_t a = 0; a < plan.algorithms.size(); ++a) {
    const std::vector<std::string> keys = keys_not_read(plan.algorithms[a]);
    const std::set<std::string> skip(keys.begin(), keys.end());
    std::map<std::string, size_t> by_values;  // read values -> configuration
    for (size_t c = 0; c < nc; ++c) {
      std::string id;
      for (const auto& kv : plan.configs[c].config.explicit_values()) {
        if (skip.count(kv.first) != 0) continue;
        const std::string text = value_to_string(kv.second);
        id += kv.first + "=" + std::to_string(kv.second.index()) + ":" +
              std::to_string(text.size()) + ":" + text + "\n";
      }
      same[a * nc + c] = by_values.emplace(std::move(id), c).first->second;
    }
  }
  // Classes of more than one configuration (by their first); only their jobs can repeat, found by
  // (class, environment, algorithm, seed).
  std::vector<bool> shared(same.size(), false);
  for (size_t k = 0; k < same.size(); ++k)
    if (same[k] != k % nc) shared[k - k % nc + same[k]] = true;
  std::vector<size_t> out(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) out[i] = i;
  if (std::find(shared.begin(), shared.end(), true) == shared.end()) return out;
  std::map<std::tuple<size_t, size_t, size_t, size_t>, size_t> first;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Job& j = jobs[i];
    const size_t c = same[j.algorithm * nc + j.config];
    if (!shared[j.algorithm * nc + c]) continue;
    out[i] = first.emplace(std::make_tuple(c, j.environment, j.algorithm, j.seed), i).first->second;
  }
  return out;
}

void validate_plan(const ExperimentPlan& plan, const SimilarityFactory& similarities) {
  if (plan.configs.empty() || plan.environments.empty() || plan.algorithms.empty() ||
      plan.seeds.empty())
    fail(ErrorCode::InvalidArgument,
         "an experiment needs at least one configuration, environment, algorithm and seed");
  for (size_t c = 0; c < plan.configs.size(); ++c) {
    const std::string where =
        plan.configs.size() > 1 ? "configuration '" + plan.configs[c].label + "': " : "";
    try {
      experiment_train_options(plan.configs[c].config, 0);
    } catch (const Error& e) {
      fail(e.code(), where + e.what());
    }
    for (size_t s = 0; s < plan.environments.size(); ++s) {
      const std::string at = where + "environment '" + plan.environments[s].label + "': ";
      Config cfg;
      std::unique_ptr<Environment> world;
      try {
        cfg = world_config(plan, c, s);
        world = make_environment(plan.environments[s].spec.name, cfg);
      } catch (const Error& e) {
        fail(e.code(), at + e.what());
      }
      // Before any run: each run's greedy evaluation would fail on it.
      if (world->max_steps() <= 0)
        fail(ErrorCode::InvalidArgument,
             at + "max_steps is 0 (episodes are never truncated), but the runner evaluates "
                  "greedy policies, which may loop forever: give the environment a step limit "
                  "(its max_steps parameter > 0, e.g. cliffwalking:max_steps=200, or an MDP "
                  "file's 'max_steps K' with K > 0, docs/mdp-format.md)");
      for (const auto& algorithm : plan.algorithms) {
        try {
          make_agent(algorithm, *world, cfg, similarities);
        } catch (const Error& e) {
          fail(e.code(), at + "algorithm '" + algorithm + "': " + e.what());
        }
      }
    }
  }
}

int paper_setting(const ExperimentPlan& plan, size_t config, size_t environment) {
  if (plan.seeds.size() != 20 || plan.stable_window != 0) return 0;
  const PlanEnvironment& env = plan.environments.at(environment);
  const int k = paper_scenario(env.label);
  if (k == 0) return 0;
  const Config& cfg = plan.configs.at(config).config;
  for (const auto& spec : config_schema()) {
    if (environment_of_key(spec.key) != nullptr) {
      // The paper's environment as its label says: no key of it set by the configuration.
      if (environment_of_key(spec.key)->name == env.spec.name && cfg.is_set(spec.key)) return 0;
      continue;
    }
    // The index gives the same numbers, except lsh (approximate lists).
    if (spec.key == "seed" || spec.key == "neighbours.mode" ||
        (spec.key == "neighbours.index" && cfg.get_string(spec.key) != "lsh"))
      continue;
    if (!(cfg.get(spec.key) == spec.default_value)) return 0;
  }
  return k;
}

// ---------------------------------------------------------------------------------------------
// The metric and the statistics

StableMaximum first_stable_maximum(const std::vector<double>& returns, int64_t eval_every,
                                   size_t window) {
  const size_t n = returns.size();
  if (n == 0) fail(ErrorCode::InvalidArgument, "first_stable_maximum: the curve is empty");
  for (size_t k = 0; k < n; ++k)
    if (!std::isfinite(returns[k]))
      fail(ErrorCode::InvalidArgument,
           "first_stable_maximum: point " + std::to_string(k) + " is not finite");
  // held[k] = H_k, computed from the end: a suffix minimum, or a sliding-window minimum kept in a
  // deque of indices whose values increase from front to back.
  std::vector<double> held(n);
  if (window == 0 || window >= n) {
    held[n - 1] = returns[n - 1];
    for (size_t k = n - 1; k-- > 0;) held[k] = std::min(returns[k], held[k + 1]);
  } else {
    std::deque<size_t> q;
    for (size_t k = n; k-- > 0;) {
      while (!q.empty() && returns[q.back()] >= returns[k]) q.pop_back();
      q.push_back(k);
      while (q.front() > k + window - 1) q.pop_front();
      held[k] = returns[q.front()];
    }
  }
  StableMaximum m;
  m.reward = held[0];
  m.index = 0;
  for (size_t k = 1; k < n; ++k) {
    if (held[k] > m.reward) {
      m.reward = held[k];
      m.index = k;
    }
  }
  m.step = eval_every * static_cast<int64_t>(m.index);
  return m;
}

std::vector<double> curve_returns(const std::vector<EvalPoint>& curve) {
  std::vector<double> r(curve.size());
  for (size_t k = 0; k < curve.size(); ++k) r[k] = curve[k].mean_return;
  return r;
}

StableMaximum first_stable_maximum(const std::vector<EvalPoint>& curve, size_t window) {
  StableMaximum m = first_stable_maximum(curve_returns(curve), 0, window);
  m.step = curve[m.index].step;
  return m;
}

StableMaximum apply_failed_step(const StableMaximum& m, const std::vector<EvalPoint>& curve,
                                double min_return, FailedStep policy) {
  if (policy == FailedStep::Formula || m.reward > min_return || curve.empty()) return m;
  StableMaximum out = m;
  out.index = curve.size() - 1;
  out.step = curve.back().step;
  return out;
}

MeanSe mean_se(const std::vector<double>& values) {
  if (values.empty()) fail(ErrorCode::InvalidArgument, "mean_se: the sample is empty");
  MeanSe s;
  s.n = values.size();
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  if (*lo == *hi) {  // a constant sample: exactly its value, no spread (no rounding residue)
    s.mean = *lo;
    return s;
  }
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  {
    double ss = 0.0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(ss / static_cast<double>(s.n - 1));
    s.se = s.sd / std::sqrt(static_cast<double>(s.n));
  }
  return s;
}

GroupSummary summarize_runs(const std::vector<StableMaximum>& runs, double min_return) {
  GroupSummary g;
  g.runs = runs.size();
  std::vector<double> rewards, steps;
  rewards.reserve(runs.size());
  steps.reserve(runs.size());
  for (const auto& r : runs) {
    rewards.push_back(r.reward);
    steps.push_back(static_cast<double>(r.step));
    if (r.reward <= min_return) ++g.failed;
  }
  g.reward = mean_se(rewards);
  g.step = mean_se(steps);
  return g;
}

std::optional<double> relative_step_difference(double steps_algo, double steps_ref) {
  if (!(steps_ref > 0.0)) return std::nullopt;
  return (steps_algo / steps_ref - 1.0) * 100.0;
}

std::optional<double> relative_step_difference(const GroupSummary& algo,
                                               const GroupSummary& reference) {
  if (algo.all_failed() || reference.all_failed()) return std::nullopt;
  return relative_step_difference(algo.step.mean, reference.step.mean);
}

CurveBand curve_band(const std::vector<std::vector<EvalPoint>>& curves) {
  if (curves.empty()) fail(ErrorCode::InvalidArgument, "curve_band: no curves");
  CurveBand b;
  const size_t n = curves[0].size();
  for (const auto& c : curves) {
    if (c.size() != n)
      fail(ErrorCode::InvalidArgument, "curve_band: curves have different lengths");
    for (size_t k = 0; k < n; ++k)
      if (c[k].step != curves[0][k].step)
        fail(ErrorCode::InvalidArgument, "curve_band: curves are evaluated at different steps");
  }
  std::vector<double> column(curves.size());
  for (size_t k = 0; k < n; ++k) {
    for (size_t r = 0; r < curves.size(); ++r) column[r] = curves[r][k].mean_return;
    const MeanSe s = mean_se(column);
    b.steps.push_back(curves[0][k].step);
    b.mean.push_back(s.mean);
    b.sd.push_back(s.sd);
  }
  return b;
}

}  // namespace xsq
