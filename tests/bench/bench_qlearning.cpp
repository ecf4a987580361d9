// Q-learning training throughput through the in-library loop (steps per second), scenarios 1-3,
// against a hand-written single-function loop with the same generator and arithmetic
// (minimal_loops.hpp; test_minimal_loops.cpp checks that it computes the same table bit for bit).
//   build/bin/bench_qlearning
// The ratio library / minimal is BM_QLearningTrain / BM_MinimalQLearningTrain at one scenario.
#include <benchmark/benchmark.h>

#include <vector>

#include "minimal_loops.hpp"

#include "xsq/core/agent.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/training.hpp"

namespace {

// Pure training steps (no evaluation), the docs/protocol.md settings.
void BM_QLearningTrain(benchmark::State& state) {
  xsq::GridWorld world = xsq::GridWorld::scenario(static_cast<int32_t>(state.range(0)));
  const int64_t steps = 80000;
  for (auto _ : state) {
    auto agent = xsq::make_agent("q", world, xsq::Config{});
    xsq::TrainOptions o;
    o.steps = steps;
    o.eval_every = 0;
    xsq::train(*agent, world, o);
    benchmark::DoNotOptimize(agent->q().data());
  }
  state.SetItemsProcessed(state.iterations() * steps);
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_QLearningTrain)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

// The same training (same table, same streams) by the hand-written loop.
void BM_MinimalQLearningTrain(benchmark::State& state) {
  const xsq::GridWorld world = xsq::GridWorld::scenario(static_cast<int32_t>(state.range(0)));
  const xsq::minimal::Tables tables = xsq::minimal::tables_of(world);
  const int64_t steps = 80000;
  std::vector<double> q;
  for (auto _ : state) {
    q.assign(static_cast<size_t>(world.num_states()) * static_cast<size_t>(world.num_actions()),
             0.0);
    xsq::minimal::q_learning(tables, xsq::minimal::Params{}, steps, 0, q.data());
    benchmark::DoNotOptimize(q.data());
  }
  state.SetItemsProcessed(state.iterations() * steps);
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_MinimalQLearningTrain)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

// The whole protocol of one run: 80,000 steps with 161 evaluations of 21 greedy episodes.
void BM_QLearningProtocolRun(benchmark::State& state) {
  xsq::GridWorld world = xsq::GridWorld::scenario(static_cast<int32_t>(state.range(0)));
  for (auto _ : state) {
    auto agent = xsq::make_agent("q", world, xsq::Config{});
    xsq::TrainOptions o;
    benchmark::DoNotOptimize(xsq::train(*agent, world, o).back().mean_return);
  }
}
BENCHMARK(BM_QLearningProtocolRun)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
