// The experiment protocol (docs/protocol.md): the first-stable-maximum metric, the statistics of
// Tables 3-5 and Figure 2, the job list, sweeps, the paper's own figures, the part files
// (checksums, limits, curves against the plan) and bounded reads of input files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/text_file.hpp"
#include "xsq/core/training.hpp"
#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/outputs.hpp"
#include "xsq/experiment/paper.hpp"

#include "test_agents_doubles.hpp"

using namespace xsq;

namespace {

ExperimentPlan small_plan(size_t seeds = 2) {
  ExperimentPlan plan;
  for (const auto& text : paper_environments()) plan.environments.push_back(plan_environment(text));
  plan.algorithms = {"q"};
  for (size_t s = 0; s < seeds; ++s) plan.seeds.push_back(s);
  plan.configs = expand_sweep(Config{}, {});
  return plan;
}

// The paper's figures as the runner ships them.
const PaperFigures& figures() {
  static const PaperFigures f = PaperFigures::load(XSQ_PAPER_FIGURES);
  return f;
}

using xsq::test::code_of;

}  // namespace

// ---------------------------------------------------------------------------------------------
// The metric

TEST(FirstStableMaximum, FlatCurveGivesStepZero) {
  const StableMaximum m = first_stable_maximum(std::vector<double>{93, 93, 93, 93}, 500);
  EXPECT_EQ(m.reward, 93.0);
  EXPECT_EQ(m.index, 0u);
  EXPECT_EQ(m.step, 0);
}

TEST(FirstStableMaximum, RisingThenStable) {
  const StableMaximum m =
      first_stable_maximum(std::vector<double>{-200, -200, -50, 80, 93, 93, 93}, 500);
  EXPECT_EQ(m.reward, 93.0);
  EXPECT_EQ(m.index, 4u);
  EXPECT_EQ(m.step, 2000);
}

TEST(FirstStableMaximum, AnEarlierPeakThatIsLostDoesNotCount) {
  // H = [-200, 80, 80, 80, 90, 90]: the 95 is not held, 90 is from point 4 on.
  const StableMaximum m = first_stable_maximum(std::vector<double>{-200, 95, 95, 80, 90, 90}, 100);
  EXPECT_EQ(m.reward, 90.0);
  EXPECT_EQ(m.index, 4u);
  EXPECT_EQ(m.step, 400);
}

TEST(FirstStableMaximum, NeverStableGivesTheLastPoint) {
  const StableMaximum m = first_stable_maximum(std::vector<double>{0, 10, 0, 10, 0, 20}, 500);
  EXPECT_EQ(m.reward, 20.0);
  EXPECT_EQ(m.index, 5u);
  EXPECT_EQ(m.step, 2500);
}

TEST(FirstStableMaximum, AFailedRunHoldsTheMinimumFromTheStart) {
  const StableMaximum m = first_stable_maximum(std::vector<double>{-200, -150, -200, -200}, 500);
  EXPECT_EQ(m.reward, -200.0);
  EXPECT_EQ(m.index, 0u);
}

TEST(FirstStableMaximum, WindowedVariant) {
  const std::vector<double> r = {-200, 95, 95, 95, -200, 90, 90, 90, 90};
  // To the end: only the final 90 is held.
  const StableMaximum end = first_stable_maximum(r, 500, 0);
  EXPECT_EQ(end.reward, 90.0);
  EXPECT_EQ(end.index, 5u);
  // Over 3 points, the 95 held on points 1..3 counts.
  const StableMaximum w3 = first_stable_maximum(r, 500, 3);
  EXPECT_EQ(w3.reward, 95.0);
  EXPECT_EQ(w3.index, 1u);
  EXPECT_EQ(w3.step, 500);
  // Over 4 points the 95 is not held (the window reaches the -200), the 90 is from point 5.
  const StableMaximum w4 = first_stable_maximum(r, 500, 4);
  EXPECT_EQ(w4.reward, 90.0);
  EXPECT_EQ(w4.index, 5u);
  // One point: the curve's first maximum.
  const StableMaximum w1 = first_stable_maximum(r, 500, 1);
  EXPECT_EQ(w1.reward, 95.0);
  EXPECT_EQ(w1.index, 1u);
  // A window as long as the curve is the unwindowed metric.
  for (size_t w : {r.size(), r.size() + 5}) {
    const StableMaximum m = first_stable_maximum(r, 500, w);
    EXPECT_EQ(m.reward, end.reward);
    EXPECT_EQ(m.index, end.index);
  }
}

TEST(FirstStableMaximum, WindowsShrinkAtTheEnd) {
  // Point 3's window holds only itself.
  const StableMaximum m = first_stable_maximum(std::vector<double>{0, 0, 0, 50}, 10, 2);
  EXPECT_EQ(m.reward, 50.0);
  EXPECT_EQ(m.index, 3u);
  EXPECT_EQ(m.step, 30);
}

TEST(FirstStableMaximum, WindowedAgreesWithBruteForce) {
  std::vector<double> r;
  uint64_t x = 12345;
  for (int i = 0; i < 60; ++i) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    r.push_back(static_cast<double>((x >> 33) % 7));
  }
  for (size_t w = 1; w < 70; w += 3) {
    double best = -1e300;
    size_t best_k = 0;
    for (size_t k = 0; k < r.size(); ++k) {
      double h = 1e300;
      for (size_t j = k; j < std::min(r.size(), k + w); ++j) h = std::min(h, r[j]);
      if (h > best) {
        best = h;
        best_k = k;
      }
    }
    const StableMaximum m = first_stable_maximum(r, 1, w);
    EXPECT_EQ(m.reward, best) << "window " << w;
    EXPECT_EQ(m.index, best_k) << "window " << w;
  }
}

TEST(FirstStableMaximum, EvalPointCurveUsesThePointsStep) {
  // A curve without the point at step 0 (train.eval_at_start = false).
  const std::vector<EvalPoint> curve = {{500, -200}, {1000, 50}, {1500, 95}, {2000, 95}};
  const StableMaximum m = first_stable_maximum(curve);
  EXPECT_EQ(m.reward, 95.0);
  EXPECT_EQ(m.index, 2u);
  EXPECT_EQ(m.step, 1500);
}

TEST(FirstStableMaximum, RejectsEmptyAndNonFiniteCurves) {
  EXPECT_EQ(code_of([] { first_stable_maximum(std::vector<double>{}, 500); }),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] {
              first_stable_maximum(std::vector<double>{1.0, std::nan("")}, 500);
            }),
            ErrorCode::InvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Statistics

TEST(MeanSe, SampleStandardDeviationAndStandardError) {
  const MeanSe s = mean_se({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.sd, std::sqrt(5.0 / 3.0));        // sum of squares 5, n - 1 = 3
  EXPECT_DOUBLE_EQ(s.se, std::sqrt(5.0 / 3.0) / 2.0);  // / sqrt(4)
  EXPECT_EQ(s.n, 4u);
}

TEST(MeanSe, OneRunHasNoSpread) {
  const MeanSe s = mean_se({42});
  EXPECT_EQ(s.mean, 42.0);
  EXPECT_EQ(s.sd, 0.0);
  EXPECT_EQ(s.se, 0.0);
  EXPECT_EQ(code_of([] { mean_se({}); }), ErrorCode::InvalidArgument);
}

TEST(MeanSe, ConstantSampleHasExactlyZeroSpread) {
  const MeanSe s = mean_se(std::vector<double>(20, 80.714285714285708));
  EXPECT_EQ(s.sd, 0.0);
  EXPECT_EQ(s.se, 0.0);
}

TEST(SummarizeRuns, CountsFailedRuns) {
  const GroupSummary g =
      summarize_runs({{-200, 0, 0}, {93, 10, 5000}, {-200, 0, 0}, {95, 8, 4000}}, -200);
  EXPECT_EQ(g.runs, 4u);
  EXPECT_EQ(g.failed, 2u);
  EXPECT_FALSE(g.all_failed());
  EXPECT_DOUBLE_EQ(g.reward.mean, (-200 + 93 - 200 + 95) / 4.0);
  EXPECT_DOUBLE_EQ(g.step.mean, 2250.0);
  const GroupSummary f = summarize_runs({{-200, 0, 0}, {-200, 160, 80000}}, -200);
  EXPECT_TRUE(f.all_failed());
}

TEST(Table5, RelativeStepDifference) {
  EXPECT_DOUBLE_EQ(*relative_step_difference(150.0, 100.0), 50.0);
  EXPECT_DOUBLE_EQ(*relative_step_difference(50.0, 100.0), -50.0);
  EXPECT_FALSE(relative_step_difference(50.0, 0.0).has_value());

  const GroupSummary ok = summarize_runs({{90, 1, 1000}, {90, 3, 3000}}, -200);   // mean 2000
  const GroupSummary slow = summarize_runs({{90, 5, 5000}, {-200, 0, 0}}, -200);  // mean 2500
  const GroupSummary failed = summarize_runs({{-200, 0, 0}, {-200, 0, 0}}, -200);
  EXPECT_DOUBLE_EQ(*relative_step_difference(slow, ok), 25.0);
  EXPECT_FALSE(relative_step_difference(failed, ok).has_value());  // "n/a"
  EXPECT_FALSE(relative_step_difference(ok, failed).has_value());
}

TEST(Table5, ThePapersHeadlinesFollowFromItsTable4) {
  const PaperRow* q = figures().row("q");
  const PaperRow* act = figures().row("qlsmooth_act");
  const PaperRow* xsq_row = figures().row("xsq");
  ASSERT_NE(q, nullptr);
  ASSERT_NE(act, nullptr);
  ASSERT_NE(xsq_row, nullptr);
  const double expected[3] = {22.56, 43.56, 58.30};
  for (int s = 0; s < 3; ++s) {
    const auto d = relative_step_difference(paper_summary(q->scenario[s]),
                                            paper_summary(xsq_row->scenario[s]));
    ASSERT_TRUE(d.has_value());
    EXPECT_NEAR(*d, expected[s], 0.005) << "scenario " << s + 1;
  }
  // Scenario 3: XSQ needs 36.83 % fewer steps than Q-learning, 24.43 % fewer than QL-SmoothActions.
  EXPECT_NEAR((1 - xsq_row->scenario[2].steps / q->scenario[2].steps) * 100, 36.83, 0.005);
  EXPECT_NEAR((1 - xsq_row->scenario[2].steps / act->scenario[2].steps) * 100, 24.43, 0.005);
  // QL-SmoothObservations and QS-Learning failed everywhere: n/a.
  for (const char* name : {"qlsmooth_obs", "qs"})
    for (int s = 0; s < 3; ++s)
      EXPECT_FALSE(relative_step_difference(paper_summary(figures().row(name)->scenario[s]),
                                            paper_summary(xsq_row->scenario[s]))
                       .has_value());
  EXPECT_EQ(figures().rows().size(), 5u);
  EXPECT_EQ(figures().row("nope"), nullptr);
  // The paper's names of its rows are the algorithms' display names.
  for (const auto& r : figures().rows())
    EXPECT_EQ(xsq::algorithm_display_name(r.algorithm), r.paper_name);
  EXPECT_EQ(xsq::algorithm_display_name("xsq"), "XSQ-Learning");
  EXPECT_EQ(xsq::algorithm_display_name("custom"), "custom");
}

TEST(CurveBand, MeanAndSampleSdPerPoint) {
  const std::vector<std::vector<EvalPoint>> curves = {{{0, -200}, {500, 10}},
                                                      {{0, -100}, {500, 30}}};
  const CurveBand b = curve_band(curves);
  EXPECT_EQ(b.steps, (std::vector<int64_t>{0, 500}));
  EXPECT_DOUBLE_EQ(b.mean[0], -150.0);
  EXPECT_DOUBLE_EQ(b.mean[1], 20.0);
  EXPECT_DOUBLE_EQ(b.sd[0], std::sqrt(5000.0));  // (50^2 + 50^2) / (2 - 1)
  EXPECT_DOUBLE_EQ(b.sd[1], std::sqrt(200.0));
  const CurveBand one = curve_band({curves[0]});
  EXPECT_EQ(one.sd[0], 0.0);
  EXPECT_EQ(code_of([] { curve_band({}); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] { curve_band({curves[0], {{0, 1}}}); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] {
              curve_band({curves[0], {{0, 1}, {400, 2}}});
            }),
            ErrorCode::InvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Sweeps and jobs

TEST(Sweep, ParsesAxesAndChecksValues) {
  const SweepAxis a = parse_sweep_axis("xsq.delta=0.7, 0.8,0.9");
  EXPECT_EQ(a.key, "xsq.delta");
  EXPECT_EQ(a.values, (std::vector<std::string>{"0.7", "0.8", "0.9"}));
  EXPECT_EQ(code_of([] { parse_sweep_axis("nope=1,2"); }), ErrorCode::UnknownKey);
  EXPECT_EQ(code_of([] { parse_sweep_axis("alpha=0.1,abc"); }), ErrorCode::WrongType);
  EXPECT_EQ(code_of([] { parse_sweep_axis("alpha=0.1,0.1"); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] { parse_sweep_axis("alpha=0.1,,0.2"); }), ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([] { parse_sweep_axis("alpha"); }), ErrorCode::InvalidArgument);
  try {
    parse_sweep_axis("env.grid.actions=4,x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("env.grid.actions"), std::string::npos);
  }
}

TEST(Sweep, CrossProductFirstAxisSlowest) {
  Config base;
  base.set("gamma", 0.9);
  const auto configs = expand_sweep(
      base, {parse_sweep_axis("env.grid.actions=4,8"), parse_sweep_axis("alpha=0.1,0.2,0.3")});
  ASSERT_EQ(configs.size(), 6u);
  EXPECT_EQ(configs[0].label, "env.grid.actions=4, alpha=0.1");
  EXPECT_EQ(configs[1].label, "env.grid.actions=4, alpha=0.2");
  EXPECT_EQ(configs[3].label, "env.grid.actions=8, alpha=0.1");
  EXPECT_EQ(configs[5].label, "env.grid.actions=8, alpha=0.3");
  EXPECT_EQ(configs[4].config.get_int("env.grid.actions"), 8);
  EXPECT_DOUBLE_EQ(configs[4].config.get_double("alpha"), 0.2);
  EXPECT_DOUBLE_EQ(configs[4].config.get_double("gamma"), 0.9);  // the base is kept
  EXPECT_EQ(configs[4].values.size(), 2u);
  const auto none = expand_sweep(base, {});
  ASSERT_EQ(none.size(), 1u);
  EXPECT_EQ(none[0].label, "default");
  EXPECT_EQ(
      code_of([] {
        expand_sweep(Config{}, {parse_sweep_axis("alpha=0.1"), parse_sweep_axis("alpha=0.2")});
      }),
      ErrorCode::InvalidArgument);
}

TEST(Jobs, OrderAndCount) {
  ExperimentPlan plan = small_plan(3);
  plan.algorithms = {"q", "q2"};
  plan.configs = expand_sweep(Config{}, {parse_sweep_axis("alpha=0.1,0.2")});
  const auto jobs = make_jobs(plan);
  ASSERT_EQ(jobs.size(), 2u * 3u * 2u * 3u);
  for (size_t i = 0; i < jobs.size(); ++i) EXPECT_EQ(jobs[i].index, i);
  EXPECT_EQ(jobs[1].seed, 1u);  // seed fastest
  EXPECT_EQ(jobs[1].algorithm, 0u);
  EXPECT_EQ(jobs[3].algorithm, 1u);
  EXPECT_EQ(jobs[6].environment, 1u);
  EXPECT_EQ(jobs[18].config, 1u);  // configuration slowest
  EXPECT_EQ(jobs[18].environment, 0u);
  // The same plan gives the same list.
  const auto again = make_jobs(plan);
  for (size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(again[i].config, jobs[i].config);
    EXPECT_EQ(again[i].seed, jobs[i].seed);
  }
}

TEST(Jobs, ShardsPartitionTheList) {
  const auto jobs = make_jobs(small_plan(7));  // 21 jobs
  for (size_t n : {1u, 2u, 4u, 21u, 30u}) {
    std::multiset<size_t> seen;
    for (size_t i = 1; i <= n; ++i)
      for (const auto& j : shard_jobs(jobs, i, n)) {
        EXPECT_EQ(j.index % n, i - 1);
        seen.insert(j.index);
      }
    ASSERT_EQ(seen.size(), jobs.size());
    for (size_t i = 0; i < jobs.size(); ++i) EXPECT_EQ(seen.count(i), 1u);
  }
  EXPECT_EQ(code_of([&] { shard_jobs(jobs, 0, 2); }), ErrorCode::OutOfRange);
  EXPECT_EQ(code_of([&] { shard_jobs(jobs, 3, 2); }), ErrorCode::OutOfRange);
}

TEST(Jobs, RunJobIsTheTrainingLoopOnTheScenario) {
  ExperimentPlan plan = small_plan(2);
  Config cfg;
  cfg.set("train.steps", int64_t{2000});
  cfg.set("train.eval_every", int64_t{250});
  cfg.set("train.eval_episodes", int64_t{3});
  plan.configs = expand_sweep(cfg, {});
  const auto jobs = make_jobs(plan);
  const Job& job = jobs[1 * 2 + 1];  // scenario 2, seed 1
  const auto curve = run_job(plan, job, {});
  ASSERT_EQ(curve.size(), 9u);  // 0, 250, ..., 2000

  GridWorld world = GridWorld::scenario(2);
  auto agent = make_agent("q", world, cfg);
  TrainOptions o;
  o.steps = 2000;
  o.eval_every = 250;
  o.eval_episodes = 3;
  o.seed = 1;
  const auto direct = train(*agent, world, o);
  ASSERT_EQ(direct.size(), curve.size());
  for (size_t k = 0; k < curve.size(); ++k) {
    EXPECT_EQ(curve[k].step, direct[k].step);
    EXPECT_EQ(curve[k].mean_return, direct[k].mean_return);
  }
  // Deterministic: the same job gives the same curve.
  const auto again = run_job(plan, job, {});
  for (size_t k = 0; k < curve.size(); ++k) EXPECT_EQ(again[k].mean_return, curve[k].mean_return);
}

// A valid value of `key` other than its default (the key's range or choices allowing).
Value another_value(const KeySpec& k) {
  std::vector<Value> candidates;
  switch (k.type) {
    case ValueType::Bool:
      candidates = {!std::get<bool>(k.default_value)};
      break;
    case ValueType::String:
      for (const std::string& c : k.choices) candidates.push_back(c);
      if (k.choices.empty()) candidates = {std::string("another")};
      break;
    case ValueType::Int: {
      const int64_t d = std::get<int64_t>(k.default_value);
      candidates = {d + 1, d - 1, d * 2};
      break;
    }
    case ValueType::Double: {
      const double d = std::get<double>(k.default_value);
      candidates = {d * 0.5, d * 2.0, d + 0.1, d - 0.1};
      break;
    }
  }
  for (const Value& v : candidates) {
    if (v == k.default_value) continue;
    try {
      check_value(k, v);
      return v;
    } catch (const Error&) {
    }
  }
  ADD_FAILURE() << "no other valid value for '" << k.key << "'";
  return k.default_value;
}

// What the runner relies on to give a job the curve of an equivalent earlier one
// (first_equivalent_jobs): each key an algorithm does not read (keys_not_read), set to another
// valid value, leaves that algorithm's Q-table and curve exactly as they are. Training goes through
// run_job's steps on scenario 1 (so that an undeclared read of any of those keys would show), and a
// key the algorithm reads (alpha) is checked to change both.
TEST(Jobs, KeysAnAlgorithmDoesNotReadLeaveItsRunAsItIs) {
  const GridWorld world = GridWorld::scenario(1);
  for (const AlgorithmSpec& spec : algorithms()) {
    SCOPED_TRACE(spec.name);
    Config base;
    base.set("similarity", std::string("test_inverse_distance"));
    base.set("seed", int64_t{3});
    const auto run = [&](const Config& cfg, std::vector<EvalPoint>& curve) {
      GridWorld w = world;
      auto agent = make_agent(spec.name, w, cfg, xsq_test::test_factory());
      TrainOptions o;
      o.steps = 1500;
      o.eval_every = 500;
      o.eval_episodes = 2;
      o.seed = 3;
      curve = train(*agent, w, o);
      return Matrix(agent->q());
    };
    std::vector<EvalPoint> ref_curve, curve;
    const Matrix ref = run(base, ref_curve);
    const std::vector<std::string> not_read = keys_not_read(spec.name);
    for (const std::string& key : not_read) {
      const KeySpec* k = find_key(key);
      ASSERT_NE(k, nullptr) << key;
      Config cfg = base;
      cfg.set(key, another_value(*k));
      EXPECT_TRUE(run(cfg, curve) == ref) << key << " changes the table";
      ASSERT_EQ(curve.size(), ref_curve.size());
      for (size_t i = 0; i < curve.size(); ++i)
        EXPECT_EQ(curve[i].mean_return, ref_curve[i].mean_return) << key;
    }
    Config read = base;
    read.set("alpha", 0.3);
    EXPECT_FALSE(run(read, curve) == ref);
  }
  // Q-learning reads none of XSQ-Learning's keys; XSQ-Learning reads them and the common ones.
  const auto q = keys_not_read("q");
  EXPECT_NE(std::find(q.begin(), q.end(), "xsq.delta"), q.end());
  EXPECT_NE(std::find(q.begin(), q.end(), "similarity"), q.end());
  const auto x = keys_not_read("xsq");
  EXPECT_EQ(std::find(x.begin(), x.end(), "xsq.delta"), x.end());
  EXPECT_EQ(std::find(x.begin(), x.end(), "similarity"), x.end());
  for (const auto& keys : {q, x})
    for (const char* common : {"alpha", "gamma", "epsilon.start", "train.steps", "env.grid.slip"})
      EXPECT_EQ(std::find(keys.begin(), keys.end(), common), keys.end()) << common;
  EXPECT_EQ(code_of([] { keys_not_read("nope"); }), ErrorCode::InvalidArgument);
}

TEST(Jobs, JobsThatRepeatARunPointToTheFirstOne) {
  ExperimentPlan plan = small_plan(2);
  plan.environments.pop_back();  // scenarios 1 and 2
  plan.algorithms = {"q", "xsq"};
  Config base;
  base.set("train.steps", int64_t{1000});
  plan.configs = expand_sweep(base, {{"xsq.delta", {"0.7", "0.9"}}, {"gamma", {"0.9", "0.99"}}});
  ASSERT_EQ(plan.configs.size(), 4u);
  const auto jobs = make_jobs(plan);
  const auto first = first_equivalent_jobs(plan, jobs);
  ASSERT_EQ(first.size(), jobs.size());
  size_t repeats = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Job& j = jobs[i];
    const Job& f = jobs[first[i]];
    EXPECT_LE(first[i], i);
    EXPECT_EQ(first[first[i]], first[i]);  // the first of its kind points to itself
    EXPECT_EQ(f.environment, j.environment);
    EXPECT_EQ(f.algorithm, j.algorithm);
    EXPECT_EQ(f.seed, j.seed);
    const Config& a = plan.configs[j.config].config;
    const Config& b = plan.configs[f.config].config;
    EXPECT_EQ(a.get_double("gamma"), b.get_double("gamma"));  // read by both algorithms
    if (plan.algorithms[j.algorithm] == "xsq") {
      EXPECT_EQ(first[i], i);  // xsq reads xsq.delta: every configuration is its own
    } else if (a.get_double("xsq.delta") != 0.7) {
      EXPECT_LT(first[i], i);  // q at delta 0.9 repeats q at delta 0.7 (same gamma)
      EXPECT_EQ(b.get_double("xsq.delta"), 0.7);
    }
    repeats += first[i] != i;
  }
  EXPECT_EQ(repeats, 2u * 2u * 2u);  // q: 2 gammas x 2 scenarios x 2 seeds at delta 0.9
  // Within a shard (a subset of the list) a repeat points to the first job of its kind there.
  const auto part = shard_jobs(jobs, 1, 4);  // q, seed 0 (a repeat is 16 jobs after its first)
  const auto in_part = first_equivalent_jobs(plan, part);
  size_t part_repeats = 0;
  for (size_t i = 0; i < part.size(); ++i) {
    const size_t f = in_part[i];
    ASSERT_LE(f, i);
    EXPECT_EQ(first[part[f].index], first[part[i].index]);  // of one kind in the whole list
    for (size_t e = 0; e < f; ++e) EXPECT_NE(first[part[e].index], first[part[i].index]);
    part_repeats += f != i;
  }
  EXPECT_GT(part_repeats, 0u);
  // The runner's copy is what the repeated job's own run gives.
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (first[i] == i) continue;
    const auto own = run_job(plan, jobs[i], {});
    const auto copied = run_job(plan, jobs[first[i]], {});
    ASSERT_EQ(own.size(), copied.size());
    for (size_t k = 0; k < own.size(); ++k) EXPECT_EQ(own[k].mean_return, copied[k].mean_return);
  }
}

TEST(Jobs, WorldsFollowTheEnvironmentSpecAndTheConfiguration) {
  ExperimentPlan plan = small_plan(1);
  EXPECT_EQ(plan.environments[1].label, "grid:scenario=2");
  EXPECT_EQ(plan.environments[1].spec.name, "grid");
  ASSERT_EQ(plan.environments[1].spec.values.size(), 1u);
  EXPECT_EQ(plan.environments[1].spec.values[0].first, "env.grid.scenario");
  // Scenario k: the built-in map at cell size k (7 x 7 base cells), 8 actions.
  for (size_t k = 0; k < 3; ++k) {
    const auto world = make_world(plan, 0, k);
    EXPECT_EQ(world->layout().size(), 7 * (k + 1)) << k;
    EXPECT_EQ(world->num_actions(), 8);
    EXPECT_EQ(world->base_layout().size(), 7u);
  }
  // The configuration's keys apply to every world; the spec's values over them.
  Config cfg;
  cfg.set("env.grid.actions", int64_t{4});
  cfg.set("env.features", std::string("cells"));  // the deprecated spelling of env.grid.features
  plan.configs = expand_sweep(cfg, {});
  EXPECT_EQ(world_config(plan, 0, 2).get_int("env.grid.scenario"), 3);
  EXPECT_EQ(world_config(plan, 0, 2).get_string("env.grid.features"), "cells");
  const auto world = make_world(plan, 0, 2);
  EXPECT_EQ(world->num_actions(), 4);
  EXPECT_EQ(world->layout().size(), 21u);
  EXPECT_EQ(world->state_features().cols(), 2);  // cells: the base cell's coordinates
  // A scenario says the cell size: giving it too is refused, naming the key.
  cfg.set("env.grid.cell_size", int64_t{2});
  plan.configs = expand_sweep(cfg, {});
  try {
    make_world(plan, 0, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("env.grid.scenario"), std::string::npos) << e.what();
  }
  EXPECT_EQ(code_of([] { plan_environment("grid:scenario=4"); }), ErrorCode::OutOfRange);
  EXPECT_EQ(code_of([] { plan_environment("grid:no_such_key=1"); }), ErrorCode::UnknownKey);
  // Another environment is made by its own name, with its own keys.
  ExperimentPlan other = small_plan(1);
  other.environments = {plan_environment("cliffwalking"), plan_environment("grid:cell_size=2")};
  EXPECT_EQ(make_world(other, 0, 0)->num_states(), 48);
  EXPECT_EQ(make_world(other, 0, 1)->layout().size(), 14u);
  EXPECT_EQ(other.environments[1].label, "grid:cell_size=2");
}

TEST(Jobs, TrainOptionsNeedACurve) {
  Config cfg;
  EXPECT_EQ(experiment_train_options(cfg, 7).steps, 80000);
  EXPECT_EQ(experiment_train_options(cfg, 7).seed, 7u);
  cfg.set("train.eval_every", int64_t{0});
  EXPECT_EQ(code_of([&] { experiment_train_options(cfg, 0); }), ErrorCode::OutOfRange);
}

TEST(Jobs, ValidatePlanReportsTheCellAtFault) {
  ExperimentPlan plan = small_plan(1);
  EXPECT_NO_THROW(validate_plan(plan, {}));
  plan.algorithms = {"q", "no_such_algorithm"};
  try {
    validate_plan(plan, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::UnknownName);
    EXPECT_NE(std::string(e.what()).find("no_such_algorithm"), std::string::npos);
  }
  plan = small_plan(1);
  Config bad;
  bad.set("env.grid.actions", int64_t{7});
  plan.configs = expand_sweep(bad, {});
  try {
    validate_plan(plan, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("environment 'grid:scenario=1'"), std::string::npos)
        << e.what();
  }
}

TEST(Jobs, PaperSetting) {
  ExperimentPlan plan = small_plan(20);
  for (size_t s = 0; s < 3; ++s) EXPECT_EQ(paper_setting(plan, 0, s), static_cast<int>(s + 1));
  EXPECT_EQ(paper_scenario("grid:scenario=2"), 2);
  EXPECT_EQ(paper_scenario("grid:cell_size=2"), 0);  // the same world, not the paper's spelling
  EXPECT_EQ(paper_scenario("grid:scenario=2,slip=0.1"), 0);
  // The agent's own seed and the neighbour search do not change a curve.
  Config c;
  c.set("seed", int64_t{5});
  c.set("neighbours.mode", std::string("brute"));
  c.set("alpha", 0.1);  // explicitly the default
  plan.configs = expand_sweep(c, {});
  EXPECT_EQ(paper_setting(plan, 0, 0), 1);
  // Anything else does, a key of the environment included.
  plan.configs = expand_sweep(
      Config{}, {parse_sweep_axis("alpha=0.1,0.2"), parse_sweep_axis("env.grid.actions=8,4")});
  EXPECT_EQ(paper_setting(plan, 0, 1), 0);  // env.grid.actions set, if to its default
  EXPECT_EQ(paper_setting(plan, 1, 1), 0);
  EXPECT_EQ(paper_setting(plan, 2, 1), 0);
  plan.configs = expand_sweep(Config{}, {parse_sweep_axis("alpha=0.1,0.2")});
  EXPECT_EQ(paper_setting(plan, 0, 1), 2);
  EXPECT_EQ(paper_setting(plan, 1, 1), 0);
  // A key of another environment is no part of the grid's setting.
  Config other;
  other.set("env.cliffwalking.max_steps", int64_t{50});
  plan.configs = expand_sweep(other, {});
  EXPECT_EQ(paper_setting(plan, 0, 2), 3);
  plan = small_plan(19);
  EXPECT_EQ(paper_setting(plan, 0, 0), 0);
  plan = small_plan(20);
  plan.stable_window = 5;
  EXPECT_EQ(paper_setting(plan, 0, 0), 0);
  plan = small_plan(20);
  plan.environments[0] = plan_environment("grid:cell_size=1");
  EXPECT_EQ(paper_setting(plan, 0, 0), 0);
  plan = small_plan(20);
  Config steps;
  steps.set("train.steps", int64_t{4000});
  plan.configs = expand_sweep(steps, {});
  EXPECT_EQ(paper_setting(plan, 0, 0), 0);
}

TEST(FirstStableMaximum, FailedStepPolicies) {
  const std::vector<EvalPoint> failed = {{0, -200}, {500, -150}, {1000, -200}, {1500, -200}};
  const StableMaximum m = first_stable_maximum(failed);
  EXPECT_EQ(m.step, 0);  // the formula: the minimum is held from the start
  const StableMaximum f = apply_failed_step(m, failed, -200, FailedStep::Formula);
  EXPECT_EQ(f.step, 0);
  const StableMaximum b = apply_failed_step(m, failed, -200, FailedStep::Budget);
  EXPECT_EQ(b.reward, -200.0);
  EXPECT_EQ(b.index, 3u);
  EXPECT_EQ(b.step, 1500);
  // A run that did not fail keeps its step under both.
  const std::vector<EvalPoint> ok = {{0, -200}, {500, 90}, {1000, 90}};
  const StableMaximum g = first_stable_maximum(ok);
  EXPECT_EQ(apply_failed_step(g, ok, -200, FailedStep::Budget).step, 500);
}

// ---------------------------------------------------------------------------------------------
// Part files: checksums, limits, curves checked against the plan; bounded reads

namespace {

std::string temp_path(const std::string& name) {
  // The process id in the name: another build folder's suite may run the same test at once.
  return ::testing::TempDir() + "xsq_exp_" + std::to_string(::getpid()) + "_" + name;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::string& path, const std::string& text) {
  std::remove(path.c_str());
  write_text_file(path, text);
}

template <typename F>
std::string message_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Parts, Fnv1a64KnownValues) {
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

TEST(Parts, RoundTripAndEveryByteChangeRefused) {
  Part part;
  part.spec_lines = {"env grid:scenario=1", "algorithms q"};
  part.shard = 2;
  part.count = 3;
  part.total_jobs = 5;  // shard 2 of 3: runs 1 and 4
  part.runs = {{1, {{0, -200.0}, {500, 0.1, 7}}}, {4, {{0, 95.0}, {500, -1e-3}}}};
  const std::string path = temp_path("part-2-of-3.xsqpart");
  std::remove(path.c_str());
  write_part(path, part);
  const Part back = read_part(path);
  EXPECT_EQ(back.spec_lines, part.spec_lines);
  ASSERT_EQ(back.runs.size(), 2u);
  EXPECT_EQ(back.runs[1].second[1].mean_return, -1e-3);  // exact, through %a
  EXPECT_EQ(back.runs[0].second[1].catastrophes, 7);     // version 4: the counts
  EXPECT_EQ(back.runs[0].second[0].catastrophes, 0);
  const std::string text = slurp(path);
  EXPECT_EQ(text.rfind("xsq-experiment-part 4\n", 0), 0u);
  // Every single-byte change of the file is refused (FNV-1a changes with every byte).
  size_t refused = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    std::string t = text;
    t[i] = static_cast<char>(t[i] ^ 0x01);
    spit(path, t);
    const std::string m = message_of([&] { read_part(path); });
    EXPECT_NE(m, "(no error)") << "byte " << i;
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find("field '"), std::string::npos) << m;
    refused += m != "(no error)";
  }
  EXPECT_EQ(refused, text.size());
  std::remove(path.c_str());
}

namespace {

// A double for a property test: one of the extreme but finite values (the largest, the smallest
// normal and subnormal, -0.0, ...), a random finite bit pattern, or (when `bad` is set) a value
// that is not finite.
double property_value(std::mt19937_64& gen, bool bad) {
  static const double special[] = {1.7e308,
                                   -1.7e308,
                                   std::numeric_limits<double>::max(),
                                   -std::numeric_limits<double>::max(),
                                   std::numeric_limits<double>::min(),
                                   -std::numeric_limits<double>::min(),
                                   std::numeric_limits<double>::denorm_min(),
                                   -std::numeric_limits<double>::denorm_min(),
                                   1e-310,
                                   0.0,
                                   -0.0,
                                   0.1,
                                   -200.0,
                                   94.0};
  return xsq::test::property_double(gen, bad, special);
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

// Property of the part writer and reader: 250 random parts (random shard counts, runs, curves of
// extreme but finite values: +-1.7e308, subnormals, -0.0, random bit patterns) are read back
// bit for bit; a part with a value that is not finite (which merge refuses) is refused by the
// writer, naming the run and the point, and leaves no file. Whatever the writer accepts, the
// reader accepts, with finite values only (merge's first check of a curve).
TEST(Parts, PropertyWrittenPartsReadBackBitExactly) {
  std::mt19937_64 gen(20261223);
  const std::string path = temp_path("property.xsqpart");
  size_t written = 0, refused = 0, values = 0;
  for (int trial = 0; trial < 250; ++trial) {
    Part part;
    part.spec_lines = {"env grid:scenario=1", "algorithms q", "trial " + std::to_string(trial)};
    part.count = 1 + gen() % 6;
    part.shard = 1 + gen() % part.count;
    part.total_jobs = gen() % 20;
    const bool poisoned = gen() % 5 == 0;
    bool has_bad = false;
    for (size_t i = part.shard - 1; i < part.total_jobs; i += part.count) {
      std::vector<EvalPoint> curve(gen() % 7);
      for (size_t k = 0; k < curve.size(); ++k) {
        const bool bad = poisoned && gen() % 4 == 0;
        has_bad = has_bad || bad;
        curve[k] = {static_cast<int64_t>(k * 500), property_value(gen, bad)};
      }
      part.runs.emplace_back(i, curve);
    }
    std::remove(path.c_str());
    if (has_bad) {
      const std::string m = message_of([&] { write_part(path, part); });
      EXPECT_NE(m.find("cannot write part '" + path + "': run "), std::string::npos) << m;
      EXPECT_NE(m.find("the mean return is not finite"), std::string::npos) << m;
      struct stat st {};
      EXPECT_NE(::stat(path.c_str(), &st), 0) << "trial " << trial << " left a part";
      ++refused;
      continue;
    }
    write_part(path, part);
    const Part back = read_part(path);
    ASSERT_EQ(back.runs.size(), part.runs.size()) << trial;
    EXPECT_EQ(back.spec_lines, part.spec_lines);
    for (size_t r = 0; r < part.runs.size(); ++r) {
      EXPECT_EQ(back.runs[r].first, part.runs[r].first);
      ASSERT_EQ(back.runs[r].second.size(), part.runs[r].second.size());
      for (size_t k = 0; k < part.runs[r].second.size(); ++k) {
        const double want = part.runs[r].second[k].mean_return;
        const double got = back.runs[r].second[k].mean_return;
        EXPECT_TRUE(same_bits(want, got))
            << "trial " << trial << ": " << want << " read as " << got;
        EXPECT_TRUE(std::isfinite(got));
        EXPECT_EQ(back.runs[r].second[k].step, part.runs[r].second[k].step);
        ++values;
      }
    }
    ++written;
  }
  std::remove(path.c_str());
  EXPECT_GT(written, 150u);
  EXPECT_GT(refused, 20u);
  EXPECT_GT(values, 1000u);
  std::printf("parts: %zu written and read back (%zu values bit for bit), %zu refused\n", written,
              values, refused);
}

TEST(Parts, WriteLimitsAreReadLimits) {
  Part part;
  part.shard = 1;
  part.count = kMaxShards + 1;
  EXPECT_NE(message_of([&] { write_part(temp_path("p.xsqpart"), part); }).find("100000"),
            std::string::npos);
  const std::string path = temp_path("limits.xsqpart");
  // A crafted part with a huge shard count or curve count (checksum recomputed) is refused at
  // once, before anything it announces is allocated.
  const auto sealed = [](std::string body) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a64(body)));
    return body + "end fnv1a64 " + buf + "\n";
  };
  const std::string spec_sum = [] {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a64("")));
    return std::string(buf);
  }();
  spit(path, sealed("xsq-experiment-part 3\nshard 1 10000000\ntotal 1\n"));
  EXPECT_NE(message_of([&] { read_part(path); }).find("field 'shard': 10000000 is more than"),
            std::string::npos);
  spit(path, sealed("xsq-experiment-part 3\nshard 1 1\ntotal 1\nspec-fnv1a64 " + spec_sum +
                    "\nrun 0 999999999999 0 0x0p+0\n"));
  EXPECT_NE(message_of([&] { read_part(path); }).find("field 'run': 999999999999 is more than"),
            std::string::npos);
  spit(path, sealed("xsq-experiment-part 3\nshard 1 1\ntotal 1\nspec-fnv1a64 " + spec_sum +
                    "\nrun 0 1 99999999999999999999 0x0p+0\n"));
  EXPECT_NE(message_of([&] { read_part(path); }).find("bad step"), std::string::npos);
  spit(path, "xsq-experiment-part 1\nshard 1 1\ntotal 0\nend\n");
  EXPECT_NE(message_of([&] { read_part(path); }).find("version '1'"), std::string::npos);
  std::remove(path.c_str());
}

TEST(Parts, RunIndexBelowTotalAndDescriptionChecksumChecked) {
  const auto seal = [](const std::string& body) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a64(body)));
    return body + "end fnv1a64 " + buf + "\n";
  };
  const std::string path = temp_path("sealed.xsqpart");
  char spec_sum[32];
  std::snprintf(spec_sum, sizeof spec_sum, "%016llx", static_cast<unsigned long long>(fnv1a64("")));
  // Runs are numbered 0 .. total - 1: with a total of 1, run 0 is read and run 1 is refused.
  const std::string head =
      std::string("xsq-experiment-part 3\nshard 1 1\ntotal 1\nspec-fnv1a64 ") + spec_sum + "\n";
  spit(path, seal(head + "run 0 1 0 0x0p+0\n"));
  EXPECT_EQ(read_part(path).runs.size(), 1u);
  spit(path, seal(head + "run 1 1 0 0x0p+0\n"));
  EXPECT_NE(message_of([&] { read_part(path); }).find("line 5, field 'run': 1 is more than"),
            std::string::npos)
      << message_of([&] { read_part(path); });
  // An edited description with the end checksum recomputed: the description's own checksum
  // still tells.
  Part part;
  part.spec_lines = {"env grid:scenario=1", "algorithms q"};
  part.shard = 1;
  part.count = 1;
  part.total_jobs = 1;
  part.runs = {{0, {{0, -200.0}}}};
  write_part(path, part);
  std::string text = slurp(path);
  ASSERT_EQ(read_part(path).spec_lines, part.spec_lines);
  const size_t at = text.find("scenario=1");
  ASSERT_NE(at, std::string::npos);
  text[at + 9] = '2';
  text = seal(text.substr(0, text.rfind("end fnv1a64 ")));
  spit(path, text);
  EXPECT_NE(message_of([&] {
              read_part(path);
            }).find("field 'spec-fnv1a64': the checksum of the experiment description"),
            std::string::npos)
      << message_of([&] { read_part(path); });
  std::remove(path.c_str());
}

TEST(Parts, CurvesMustFitThePlan) {
  const ExperimentPlan plan = small_plan(1);
  const auto jobs = make_jobs(plan);
  const auto world = make_world(plan, 0, 0);
  const auto bounds = return_bounds(*world);
  ASSERT_TRUE(bounds.has_value());
  EXPECT_EQ(bounds->lowest, -200.0);  // 200 steps x -1
  EXPECT_GE(bounds->highest, 100.0);
  const std::vector<int64_t> steps = evaluation_steps(plan.configs[0].config);
  ASSERT_EQ(steps.size(), 161u);
  std::vector<EvalPoint> curve;
  for (auto s : steps) curve.push_back({s, -200.0});
  check_part_curve(plan, jobs[0], curve, bounds, "here");
  auto bad = curve;
  bad[3].mean_return = -712;
  EXPECT_NE(message_of([&] {
              check_part_curve(plan, jobs[0], bad, bounds, "here");
            }).find("here, field 'run' (run 0): point 3: mean return -712 is outside [-200, "),
            std::string::npos);
  bad = curve;
  bad[2].step = 1001;
  EXPECT_NE(
      message_of([&] { check_part_curve(plan, jobs[0], bad, bounds, "here"); }).find("step 1001"),
      std::string::npos);
  bad = curve;
  bad.pop_back();
  EXPECT_NE(
      message_of([&] { check_part_curve(plan, jobs[0], bad, bounds, "here"); }).find("160 points"),
      std::string::npos);
}

TEST(BoundedRead, RefusesNonRegularFilesAndTheCap) {
  EXPECT_NE(message_of([] {
              read_text_file("/dev/zero", 100, "map file");
            }).find("cannot open map file '/dev/zero': it is a character device"),
            std::string::npos);
  const std::string fifo = temp_path("fifo");
  std::remove(fifo.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(message_of([&] { read_text_file(fifo, 100, "part"); }).find("it is a FIFO"),
            std::string::npos);  // and it does not block
  std::remove(fifo.c_str());
  const std::string file = temp_path("capped");
  spit(file, std::string(101, 'x'));
  EXPECT_NE(message_of([&] {
              read_text_file(file, 100, "MDP file");
            }).find(file + ": 101 bytes is more than the MDP file size cap of 100 bytes"),
            std::string::npos);
  EXPECT_EQ(read_text_file(file, 101, "MDP file").size(), 101u);
  std::remove(file.c_str());
  EXPECT_EQ(code_of([&] { read_text_file(file, 100, "map file"); }), ErrorCode::Io);
}

TEST(AgentMemoryNote, NamesTheQTableAndHowTheNeighbourhoodsAreHeld) {
  const GridWorld w = GridWorld::scenario(2);
  Config c;
  c.set("similarity", std::string("test_inverse_distance"));
  const auto q = make_agent("q", w, c, xsq_test::test_factory());
  const auto x = make_agent("xsq", w, c, xsq_test::test_factory());
  // Below the threshold: nothing.
  EXPECT_EQ(agent_memory_note(*q, size_t{1} << 40), "");
  EXPECT_EQ(agent_memory_note(*x, size_t{1} << 40), "");
  // 156 states x 8 actions x 8 bytes.
  char table[64];
  std::snprintf(table, sizeof table, "Q-table %.1f MiB", 156.0 * 8 * 8 / 1048576.0);
  EXPECT_EQ(agent_memory_note(*q, 0), table);
  const std::string note = agent_memory_note(*x, 0);
  EXPECT_EQ(note.rfind(std::string(table) + ", neighbourhoods ", 0), 0u) << note;
  EXPECT_NE(note.find("(lists: 0 pairs cached"), std::string::npos) << note;
  // A stencil says so (fine features: exact differences on the lattice).
  GridOptions o;
  o.cell_size = 4;
  o.features = StateFeatures::Fine;
  const GridWorld fine(GridMap::parse(builtin_base_map()), o);
  c.set("similarity", std::string("test_gaussian"));
  c.set("neighbours.index", std::string("auto"));
  c.set("xsq.delta", 0.99);
  const auto s = make_agent("xsq", fine, c, xsq_test::test_factory());
  EXPECT_NE(agent_memory_note(*s, 0).find("(stencil: "), std::string::npos)
      << agent_memory_note(*s, 0);
}
