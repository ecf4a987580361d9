// The tables' level, robust and paired statistics (outputs.hpp, statistics.hpp) written from
// hand-made curves: the "faster but lower" flag of a faster algorithm that settles lower, a faster
// one at the same level, and a run that never reaches the level (censored at the budget).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/outputs.hpp"
#include "xsq/experiment/paper.hpp"
#include "xsq/experiment/spec.hpp"

using namespace xsq;

// ---------------------------------------------------------------------------------------------
// The tables: "faster but lower", written from hand-made curves

namespace {

// Writes the outputs of two algorithms (q against the reference xsq) on grid:scenario=1 (level
// 91.06) over 8 seeds and 11 evaluation points (0..5000 steps) from hand-made curves: q at
// `q_value` from point 2 (seed-varying: 2 + seed % 2), xsq at 94 from point 6 + seed % 3.
std::string write_tables(double q_value, const std::string& name, std::string* summary = nullptr) {
  RunSpec spec;
  spec.environments = {"grid:scenario=1"};
  spec.algorithms = {"q", "xsq"};
  for (uint64_t s = 0; s < 8; ++s) spec.seeds.push_back(s);
  spec.steps = 5000;
  spec.eval_every = 500;
  spec.reference = "xsq";
  const ExperimentPlan plan = build_plan(spec);
  const std::vector<Job> jobs = make_jobs(plan);
  std::vector<std::vector<EvalPoint>> curves;
  for (const Job& j : jobs) {
    const bool q = plan.algorithms[j.algorithm] == "q";
    const size_t from = q ? 2 + j.seed % 2 : 6 + j.seed % 3;
    std::vector<EvalPoint> c;
    for (size_t k = 0; k <= 10; ++k)
      c.push_back({static_cast<int64_t>(k) * 500, k >= from ? (q ? q_value : 94.0) : -200.0});
    curves.push_back(c);
  }
  const std::string dir =
      ::testing::TempDir() + "xsq_stats_" + std::to_string(::getpid()) + "_" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  write_outputs(dir, spec, plan, jobs, curves, PaperFigures{});
  const auto read = [&](const char* file) {
    std::ifstream in(dir + "/" + file);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  if (summary != nullptr) *summary = read("summary.json");
  const std::string tables = read("tables.md");
  std::filesystem::remove_all(dir);
  return tables;
}

}  // namespace

TEST(StatisticsTables, AFasterRunThatSettlesLowerIsFlagged) {
  std::string summary;
  // q holds 92 (>= L = 91.06) from 1000-1500 steps; xsq 94 from 3000-4000: q reaches the level
  // sooner (paired differences -2000, -2000, -3000, -1500, -2500, -2500, -2000, -2000: median
  // -2000) but settles 2 lower in every pair.
  const std::string t = write_tables(92.0, "lower", &summary);
  EXPECT_NE(t.find("### Table 4L. Steps to level L"), std::string::npos) << t;
  EXPECT_NE(t.find("`grid:scenario=1`: 91.06"), std::string::npos) << t;
  EXPECT_NE(t.find("### Table 6L. Steps to level L against XSQ-Learning"), std::string::npos);
  // Table 5L, from the medians of Table 4L: q's median 1250, xsq's 3500: (1250 / 3500 - 1) x 100.
  EXPECT_NE(t.find("### Table 5L. Relative steps to level L"), std::string::npos);
  EXPECT_NE(t.find("| Q-Learning | -64.29 % |"), std::string::npos) << t;
  EXPECT_NE(t.find("| Q-Learning | **faster but lower**: -2000 ("), std::string::npos) << t;
  EXPECT_NE(t.find("| Q-Learning | **lower**: -2.00 (-2.00 to -2.00), p "), std::string::npos) << t;
  EXPECT_NE(t.find("steps to level 91.06: **faster but lower** (median paired difference -2000 "
                   "steps"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find(": faster but settles significantly lower."), std::string::npos) << t;
  // The paper's tables are still there, with their numbers.
  EXPECT_NE(t.find("### Table 4. Steps to the first stable maximum"), std::string::npos);
  EXPECT_NE(t.find("### Table 5. Relative steps to the first stable maximum"), std::string::npos);
  EXPECT_NE(t.find("| Q-Learning | 0/8 [0.00, 0.32] |"), std::string::npos) << t;
  // summary.json carries the same.
  EXPECT_NE(summary.find("\"schema\": \"xsq-experiment/summary/3\""), std::string::npos);
  EXPECT_NE(summary.find("\"settles_lower\": true, \"level_verdict\": \"faster but lower\", "
                         "\"stable_verdict\": \"faster but lower\""),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"level\": {\"reached\": true, \"step\": 1000, \"index\": 2}"),
            std::string::npos);
}

TEST(StatisticsTables, AFasterRunAtTheSameLevelIsNotFlagged) {
  const std::string t = write_tables(94.0, "same");
  EXPECT_NE(t.find("| Q-Learning | **faster**: -2000 ("), std::string::npos) << t;
  EXPECT_EQ(t.find("**faster but lower**"), std::string::npos) << t;
  EXPECT_EQ(t.find("**lower**"), std::string::npos) << t;
  EXPECT_NE(t.find(": faster without settling significantly lower."), std::string::npos) << t;
}

TEST(StatisticsTables, ARunThatNeverReachesTheLevelIsCensored) {
  // q holds 90 < L: never reached, counted at the budget (5000); xsq reaches it.
  std::string summary;
  const std::string t = write_tables(90.0, "censored", &summary);
  EXPECT_NE(t.find("| Q-Learning | 5000 [5000, 5000]; CI 5000 to 5000; 0/8 |"), std::string::npos)
      << t;
  EXPECT_NE(t.find("| Q-Learning | **slower**: 1500 ("), std::string::npos) << t;
  // Every q run censored: no relative steps.
  EXPECT_NE(t.find("| Q-Learning | n/a |"), std::string::npos) << t;
  EXPECT_NE(summary.find("\"level\": {\"reached\": false, \"step\": 5000, \"index\": 10}"),
            std::string::npos);
}

TEST(StatisticsTables, TheLevelTravelsThroughThePartDescription) {
  RunSpec spec;
  spec.environments = {"grid:scenario=1"};
  spec.algorithms = {"q"};
  spec.seeds = {0};
  // The default is not written: parts of an experiment without --level keep their description.
  for (const auto& line : serialize_spec(spec)) EXPECT_NE(line.rfind("level ", 0), 0u) << line;
  EXPECT_EQ(deserialize_spec(serialize_spec(spec)).level, "default");
  spec.level = "optimum-1";
  const std::vector<std::string> lines = serialize_spec(spec);
  EXPECT_NE(std::find(lines.begin(), lines.end(), "level optimum-1"), lines.end());
  EXPECT_EQ(deserialize_spec(lines).level, "optimum-1");
  EXPECT_EQ(build_plan(spec).level.kind, LevelSpec::Kind::OptimumMinus);
  spec.level = "soon";
  EXPECT_THROW(build_plan(spec), Error);
}
