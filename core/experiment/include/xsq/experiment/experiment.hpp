// The experiment protocol of docs/protocol.md as a library (xsq::experiment; libxsq.so takes from
// it only what its experimental tier exports, xsq/experimental.h): the plan and its job list
// (configuration x environment x algorithm x seed), one run of a job on any registered
// environment, the first-stable-maximum metric and the statistics of the paper's Tables 3 to 5 and
// of its Figure 2. spec.hpp builds a plan from a run specification, paper.hpp reads the paper's
// figures, outputs.hpp writes the results and the shard parts, pool.hpp runs the jobs on threads,
// sweep.hpp holds the output folder, resume, status and merge, reference.hpp renders the keys
// reference. The xsq-experiment runner (apps/xsq-experiment) parses its options and prints what
// this library returns.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/similarity.hpp"
#include "xsq/core/training.hpp"
#include "xsq/experiment/statistics.hpp"

namespace xsq {

// ---------------------------------------------------------------------------------------------
// Configurations and sweeps

// One axis of a sweep, parsed from "KEY=V1,V2,...".
struct SweepAxis {
  std::string key;
  std::vector<std::string> values;  // as written, in order
};

// Parses "KEY=V1,V2,..." (spaces around the values are trimmed). Throws Error(UnknownKey) for an
// unknown key, Error(WrongType) for a value the key cannot take (each value is parsed as
// Config::set_from_string would), Error(InvalidArgument) for a missing '=', an empty value or a
// value given twice. The error names the key.
SweepAxis parse_sweep_axis(const std::string& text);

// One configuration of an experiment: the base configuration with one value of every axis.
struct LabelledConfig {
  std::string label;  // "default" without axes, else "k1=v1, k2=v2" in axis order
  std::vector<std::pair<std::string, std::string>> values;  // the axis values, in axis order
  Config config;
};

// The cross product of the axes over `base`, the first axis varying slowest. Without axes, one
// configuration labelled "default". Throws Error(InvalidArgument) naming a key given as two axes.
std::vector<LabelledConfig> expand_sweep(const Config& base, const std::vector<SweepAxis>& axes);

// ---------------------------------------------------------------------------------------------
// The plan and its jobs

// The step reported for a failed run (first stable maximum = the minimum return), where the
// protocol (docs/protocol.md) is silent. Formula: the metric's own step, the first point from which
// the minimum is held (0 for a run that never left it). Budget: the step of the curve's last point
// (the run found no stable return above the minimum within its budget), the reading the paper's
// QL-SmoothObservations row (-200 at 80,000 ± 0 steps) suggests.
enum class FailedStep { Formula, Budget };

// One environment of a plan: a registered environment with the values its specification gives
// ("name:param=value,...", parse_environment_spec), labelled by that specification in canonical
// form (environment_spec_text: "grid:scenario=1", "cliffwalking"). The paper's scenario k is
// "grid:scenario=k".
struct PlanEnvironment {
  std::string label;
  EnvironmentSpec spec;
};
// The plan's environment of a specification text: parse_environment_spec and its canonical label
// (errors as parse_environment_spec's).
PlanEnvironment plan_environment(const std::string& text);

struct ExperimentPlan {
  // The environments the runs are on, each a row group of every table; their keys come from the
  // specification over each configuration.
  std::vector<PlanEnvironment> environments;
  std::vector<std::string> algorithms;
  std::vector<uint64_t> seeds;
  std::vector<LabelledConfig> configs;
  size_t stable_window = 0;  // window of the metric in points; 0: to the end of the curve
  FailedStep failed_step = FailedStep::Formula;
  LevelSpec level;  // --level: the level L of "steps to level L" (statistics.hpp)
};

// Limits of a plan, checked by build_plan (spec.hpp) and, for the same numbers, by read_part
// (outputs.hpp): what is refused when written is refused when read.
inline constexpr size_t kMaxRuns = 10000000;  // configurations x environments x algorithms x seeds
inline constexpr size_t kMaxCurvePoints = 1000000;  // evaluation points of one run's curve

// The evaluation steps of every run of a configuration (train.* keys: 0 when
// train.eval_at_start, then every train.eval_every steps up to train.steps): what run_job's curve
// holds. Throws as experiment_train_options.
std::vector<int64_t> evaluation_steps(const Config& cfg);

// The range [lowest, highest] every greedy evaluation's mean return lies in: an episode takes at
// most max_steps() steps, each paying a reward of the model's (from a non-terminal state), so
// [max_steps x min(0, lowest reward), max_steps x max(0, highest reward)] (0 for an episode that
// ends before its first step). None without a model or without truncation.
struct ReturnBounds {
  double lowest = 0.0, highest = 0.0;
};
std::optional<ReturnBounds> return_bounds(const Environment& env);

// One run: indices into the plan's lists.
struct Job {
  size_t index = 0;  // position in make_jobs()
  size_t config = 0;
  size_t environment = 0;
  size_t algorithm = 0;
  size_t seed = 0;
};

// Every job of the plan: configuration slowest, then environment, algorithm, seed fastest.
std::vector<Job> make_jobs(const ExperimentPlan& plan);

// The jobs of shard `shard` (1-based) of `count`: those whose index is shard-1 modulo count, so
// every shard holds a mix of environments and algorithms. Throws Error(OutOfRange) unless
// 1 <= shard <= count.
std::vector<Job> shard_jobs(const std::vector<Job>& jobs, size_t shard, size_t count);

// The configuration of the worlds of (configuration, environment): the configuration with the
// environment's specification values set over it.
Config world_config(const ExperimentPlan& plan, size_t config, size_t environment);
// The world of (configuration, environment): make_environment(name, world_config(...)).
std::unique_ptr<Environment> make_world(const ExperimentPlan& plan, size_t config,
                                        size_t environment);
// The threshold of a failed run: Environment::failure_return(), the return of an episode that
// never succeeds (max_steps times the model's lowest reward by default: -200 in the grid world;
// -max_steps in cliffwalking and taxi; 0 in frozenlake). A run fails when its first stable maximum
// is <= it. None for an environment without a model or without truncation (then no run counts as
// failed).
std::optional<double> lowest_return(const Environment& env);
// The training options of a configuration (train.* keys) for a run seed. Throws Error(OutOfRange)
// naming the key for train.steps < 0, train.eval_every < 1 (the protocol needs a curve) or
// train.eval_episodes < 1.
TrainOptions experiment_train_options(const Config& cfg, uint64_t seed);

// A factory that asks `inner` once per (name, parameters) and gives that instance to every later
// call (thread-safe): the runs of an experiment then share one similarity instance per name and
// parameters, and with it the neighbourhood data built from it (QS-Learning's table of similarity
// rows, SimilarityRows), which each run would otherwise rebuild. Similarities are deterministic
// and may be evaluated from several threads at once (docs/similarity.md), so the results are the
// same.
SimilarityFactory shared_similarity_factory(SimilarityFactory inner);

// Runs one job: builds the world, makes the agent through make_agent (`similarities` resolves the
// similarity of the algorithms that need one) and trains it with the job's seed. Deterministic:
// the curve depends only on the plan and the job.
// When `memory` is not null it receives agent_memory_note(agent, kMemoryNoteBytes) after the
// training.
std::vector<EvalPoint> run_job(const ExperimentPlan& plan, const Job& job,
                               const SimilarityFactory& similarities,
                               std::string* memory = nullptr);

// Agents holding at least this many bytes are reported in the runner's progress (64 MiB).
inline constexpr size_t kMemoryNoteBytes = size_t{64} << 20;
// "Q-table 76.3 MiB, neighbourhoods 12.0 MiB (stencil: ...)" for an agent whose Q-table and
// neighbourhoods (XSQ's propagation: PairNeighbourhoods::memory_bytes()) hold at least
// `min_bytes`; empty below that.
std::string agent_memory_note(const Agent& agent, size_t min_bytes);

// The keys a job's algorithm does not read: the agent keys that other algorithms declare
// (AlgorithmSpec::keys and shared_keys) and `algorithm` does not. Every other key (the common agent
// keys, env.*, train.*, anything else) counts as read. Throws Error(InvalidArgument) for an
// algorithm that is not registered.
std::vector<std::string> keys_not_read(const std::string& algorithm);

// For each job, the index in `jobs` of the first job whose run gives the same curve (the job's own
// index when none comes before it): the same environment, algorithm and seed, and the same values
// of every set key its algorithm reads (keys_not_read aside). A --grid over a key of one algorithm
// (xsq.delta, say) thus runs the other algorithms once, not once per configuration.
std::vector<size_t> first_equivalent_jobs(const ExperimentPlan& plan, const std::vector<Job>& jobs);

// Builds the world and the agent of every (configuration, environment, algorithm) once without
// training, so that a bad key, algorithm or similarity is reported before any run. Throws the
// first error, prefixed by the configuration label, environment label and algorithm. A world with
// max_steps 0 (an MDP file's "never truncated") is Error(InvalidArgument): greedy evaluation needs
// a step limit.
void validate_plan(const ExperimentPlan& plan, const SimilarityFactory& similarities);

// The paper's scenario (1, 2 or 3) whose figures apply to (configuration, environment), or 0: the
// environment is the paper's scenario k (paper_scenario(label), paper.hpp), the configuration
// sets none of the environment's keys and every other key at its default (agent "seed",
// "neighbours.mode" and "neighbours.index" other than lsh excepted: they do not change a curve),
// 20 seeds and the metric to the end of the curve.
int paper_setting(const ExperimentPlan& plan, size_t config, size_t environment);

// ---------------------------------------------------------------------------------------------
// The metric and the statistics

// The first stable maximum of an evaluation curve R_0..R_K (docs/protocol.md):
// H_k = min(R_k..R_K), M = max_k H_k, index = the first k with H_k = M.
// With window W > 0: H_k = min(R_k..R_min(k+W-1, K)) (W points, fewer at the end of the curve; a
// window of K+1 points or more is the unwindowed metric, W = 1 gives the curve's first maximum).
struct StableMaximum {
  double reward = 0.0;
  size_t index = 0;
  int64_t step = 0;  // eval_every * index, or the step of that point of an EvalPoint curve
};

// Throws Error(InvalidArgument) for an empty curve or a non-finite value.
StableMaximum first_stable_maximum(const std::vector<double>& returns, int64_t eval_every,
                                   size_t window = 0);
// The same on a training curve; the step is curve[index].step.
StableMaximum first_stable_maximum(const std::vector<EvalPoint>& curve, size_t window = 0);
// The mean returns of `curve`, point by point.
std::vector<double> curve_returns(const std::vector<EvalPoint>& curve);

// `m` (the first stable maximum of `curve`) with the step `policy` gives a failed run: unchanged
// unless m.reward <= min_return and the policy is Budget, then the last point's index and step.
StableMaximum apply_failed_step(const StableMaximum& m, const std::vector<EvalPoint>& curve,
                                double min_return, FailedStep policy);

// Mean, sample standard deviation (n - 1 in the denominator) and standard error sd / sqrt(n) of a
// sample; n = 1 gives sd = se = 0. Throws Error(InvalidArgument) for an empty sample.
struct MeanSe {
  double mean = 0.0;
  double sd = 0.0;
  double se = 0.0;
  size_t n = 0;
};
MeanSe mean_se(const std::vector<double>& values);

// The statistics of one (configuration, environment, algorithm) cell over its runs.
struct GroupSummary {
  size_t runs = 0;
  size_t failed = 0;  // runs whose first stable maximum is the minimum return
  MeanSe reward;      // of the first stable maximum reward
  MeanSe step;        // of its step
  bool all_failed() const { return runs > 0 && failed == runs; }
};
// `min_return` is the threshold of a failed run (lowest_return(): -200 in the grid world).
GroupSummary summarize_runs(const std::vector<StableMaximum>& runs, double min_return);

// Table 5: (steps_algo / steps_ref - 1) * 100. None ("n/a") when the algorithm failed in every
// run, when the reference did, or when the reference's mean step is not positive.
std::optional<double> relative_step_difference(const GroupSummary& algo,
                                               const GroupSummary& reference);
// The same on plain means (no failure test): none when steps_ref <= 0.
std::optional<double> relative_step_difference(double steps_algo, double steps_ref);

// Learning curves across runs (the paper's Figure 2): per evaluation point the mean and the sample
// standard deviation (0 for one run). Throws Error(InvalidArgument) for no curves or curves whose
// evaluation steps differ.
struct CurveBand {
  std::vector<int64_t> steps;
  std::vector<double> mean;
  std::vector<double> sd;
};
CurveBand curve_band(const std::vector<std::vector<EvalPoint>>& curves);

}  // namespace xsq
