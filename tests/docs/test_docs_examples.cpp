// The worked examples of docs/adding-an-algorithm.md (qdecay) and docs/adding-an-environment.md
// (chain), extracted as written and built with the core beside their own tests: the algorithm and
// the environment register, are listed where the pages say, and train through the library's loop.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/training.hpp"
#include "xsq/core/value_iteration.hpp"

using namespace xsq;

namespace {

size_t schema_index(const std::string& key) {
  const auto& schema = config_schema();
  const auto it =
      std::find_if(schema.begin(), schema.end(), [&](const KeySpec& k) { return k.key == key; });
  return static_cast<size_t>(it - schema.begin());
}

TEST(DocsExamples, QDecayIsRegisteredAfterTheShippedAlgorithms) {
  const AlgorithmSpec* spec = find_algorithm("qdecay");
  ASSERT_NE(spec, nullptr);
  EXPECT_EQ(spec->section, AlgorithmSection::Added);
  EXPECT_EQ(spec->display_name, "Q-Learning (decaying alpha)");
  EXPECT_EQ(spec->train_tables, nullptr);  // the page's algorithm takes the loop with apply()
  EXPECT_EQ(agent_algorithms().back(), "qdecay");
  ASSERT_GE(agent_algorithms().size(), 12u);
  EXPECT_EQ(agent_algorithms().front(), "q");
  // Its key, listed after the shipped algorithms' and before the similarity's.
  ASSERT_NE(find_key("qdecay.rate"), nullptr);
  EXPECT_TRUE(find_key("qdecay.rate")->default_value == Value(1e-4));
  EXPECT_GT(schema_index("qdecay.rate"), schema_index("xsq.propagation"));
  EXPECT_LT(schema_index("qdecay.rate"), schema_index("similarity"));
}

TEST(DocsExamples, ChainIsRegisteredWithItsKeys) {
  const std::vector<std::string> names = environment_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "chain"), names.end());
  Config cfg;
  cfg.set("env.chain.length", int64_t{5});
  const auto env = make_environment("chain", cfg);
  EXPECT_EQ(env->num_states(), 5);
  EXPECT_EQ(env->num_actions(), 2);
  EXPECT_EQ(env->max_steps(), 100);
  EXPECT_THROW(cfg.set("env.chain.length", int64_t{1}), Error);
}

// qdecay at rate 0 is Q-learning exactly (alpha / 1.0 == alpha): trained by train(), on the chain
// and on a grid scenario, it gives q's table and curve bit for bit, q through its fused loop and
// qdecay through the loop's default step (apply), so the two loops agree.
TEST(DocsExamples, QDecayAtRateZeroTrainsAsQ) {
  Config chain_cfg;
  chain_cfg.set("env.chain.length", int64_t{12});
  const auto chain = make_environment("chain", chain_cfg);
  GridWorld grid = GridWorld::scenario(1);
  for (Environment* env :
       {static_cast<Environment*>(chain.get()), static_cast<Environment*>(&grid)}) {
    Config c;
    c.set("qdecay.rate", 0.0);
    auto q = make_agent("q", *env, c);
    auto d = make_agent("qdecay", *env, c);
    TrainOptions o;
    o.steps = 20000;
    o.eval_every = 1000;
    o.eval_episodes = 3;
    const std::vector<EvalPoint> cq = train(*q, *env, o);
    const std::vector<EvalPoint> cd = train(*d, *env, o);
    EXPECT_EQ(q->q(), d->q());
    ASSERT_EQ(cq.size(), cd.size());
    for (size_t i = 0; i < cq.size(); ++i) EXPECT_EQ(cq[i].mean_return, cd[i].mean_return) << i;
    EXPECT_EQ(d->steps(), 20000);
  }
  // With the default rate the learning rate decays: another table.
  auto q = make_agent("q", grid, Config());
  auto d = make_agent("qdecay", grid, Config());
  TrainOptions o;
  o.steps = 5000;
  o.eval_every = 0;
  train(*q, grid, o);
  train(*d, grid, o);
  EXPECT_NE(q->q(), d->q());
}

TEST(DocsExamples, QDecayLearnsTheChain) {
  Config cfg;
  const auto env = make_environment("chain", cfg);
  const double optimum = solve(*env, 0.99).optimal_return;
  EXPECT_EQ(optimum, -8.0);
  auto a = make_agent("qdecay", *env, cfg);
  TrainOptions o;
  o.steps = 20000;
  o.eval_every = 20000;
  o.eval_episodes = 1;
  const std::vector<EvalPoint> curve = train(*a, *env, o);
  EXPECT_EQ(curve.back().mean_return, optimum);
}

}  // namespace
