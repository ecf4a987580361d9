// The classic-control environments' step (BM_ControlEnvStep: the dynamics and the bins of one
// step, resets included) against a whole Q-Learning step on them (BM_ControlQStep: act, the
// environment's step, update), both in ns a step. Run:
//   cmake --build build -j2 --target bench_control && build/bin/bench_control
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"

namespace {

const char* const kTasks[] = {"mountaincar", "cartpole", "acrobot", "pendulum"};

std::unique_ptr<xsq::Environment> task(int64_t k) {
  return xsq::make_environment(kTasks[k], xsq::Config{});
}

void per_step(benchmark::State& state) {
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_ControlEnvStep(benchmark::State& state) {
  auto env = task(state.range(0));
  state.SetLabel(kTasks[state.range(0)]);
  xsq::Episode ep(*env);
  xsq::Rng rng(1), pick(2);
  ep.reset(rng);
  const auto actions = static_cast<uint64_t>(env->num_actions());
  for (auto _ : state) {
    const xsq::Episode::Outcome o = ep.step(static_cast<int32_t>(pick.bounded(actions)), rng);
    benchmark::DoNotOptimize(o);
    if (!ep.active()) ep.reset(rng);
  }
  per_step(state);
}
BENCHMARK(BM_ControlEnvStep)->DenseRange(0, 3)->ArgName("task");

void BM_ControlQStep(benchmark::State& state) {
  auto env = task(state.range(0));
  state.SetLabel(kTasks[state.range(0)]);
  auto agent = xsq::make_agent("q", *env, xsq::Config{});
  xsq::Episode ep(*env);
  xsq::Rng rng(1), explore(2);
  ep.reset(rng);
  for (auto _ : state) {
    const int32_t s = ep.state();
    const int32_t a = agent->act(s, explore);
    const xsq::Episode::Outcome o = ep.step(a, rng);
    agent->update({s, a, o.reward, o.state, o.terminated});
    if (!ep.active()) ep.reset(rng);
  }
  per_step(state);
}
BENCHMARK(BM_ControlQStep)->DenseRange(0, 3)->ArgName("task");

}  // namespace

BENCHMARK_MAIN();
