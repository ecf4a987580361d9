// The classic-control environments' step (BM_ControlEnvStep: the dynamics and the bins of one
// step, resets included) against a whole Q-Learning step on them (BM_ControlQStep: act, the
// environment's step, update), both in ns a step; and XSQ-Learning's whole step at each task's
// finest resolution of the control study (docs/study/control.md) with a Gaussian similarity
// spanning several bins (BM_ControlXsqStep: ns a step, neighbours a step, bytes a state). Run:
//   cmake --build build -j2 --target bench_control &&
//     XSQ_PLUGIN_PATH=$PWD/build/lib/xsq/plugins build/bin/bench_control
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "algorithms/xsq_learning.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/plugin_registry.hpp"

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

// The study's finest resolutions: 100^2, 20^4, 20^4, 100^2 states.
const char* const kFinest[] = {"100", "20", "20", "100"};
const double kFinestBins[] = {100.0, 20.0, 20.0, 100.0};

// XSQ-Learning on its own episode (epsilon 0.25, the study's exploration after its decay) at the
// finest resolution, the Gaussian's sigma_s = W bins (range(1)) and a constant threshold of 0.5,
// so that every step propagates (the study's `visits` threshold stops a pair propagating after
// n_conf updates of its own: this is the worst case). Neighbourhoods are built lazily, on a pair's
// first visit, as in the study: the first iterations include the builds, and the bytes a state
// count the neighbourhoods of the pairs visited so far.
void BM_ControlXsqStep(benchmark::State& state) {
  const auto k = state.range(0);
  const auto width = static_cast<double>(state.range(1));
  xsq::Config ec;
  ec.set(std::string("env.") + kTasks[k] + ".bins", std::string(kFinest[k]));
  auto env = xsq::make_environment(kTasks[k], ec);
  xsq::Config c;
  c.set("similarity", std::string("gaussian"));
  c.set("similarity.params", "sigma_s=" + std::to_string(width / kFinestBins[k]) + ";sigma_a=0.1");
  c.set("xsq.threshold", std::string("constant"));
  c.set("xsq.delta", 0.5);
  c.set("epsilon.schedule", std::string("constant"));
  c.set("epsilon.start", 0.25);
  c.set("neighbours.cache_mb", 4096.0);
  auto agent = xsq::make_agent("xsq", *env, c, xsq::default_similarity_factory());
  auto* x = dynamic_cast<xsq::XSQLearning*>(agent.get());
  xsq::Episode ep(*env);
  xsq::Rng rng(1), explore(2);
  ep.reset(rng);
  size_t propagated = 0;
  for (auto _ : state) {
    const int32_t s = ep.state();
    const int32_t a = agent->act(s, explore);
    const xsq::Episode::Outcome o = ep.step(a, rng);
    agent->update({s, a, o.reward, o.state, o.terminated});
    propagated += x->last_propagated();
    if (!ep.active()) ep.reset(rng);
  }
  const double states = static_cast<double>(env->num_states());
  const double q_bytes = static_cast<double>(agent->q().size()) * sizeof(double);
  const double nb_bytes = static_cast<double>(x->neighbourhoods().memory_bytes());
  state.SetLabel(std::string(kTasks[k]) + " bins=" + kFinest[k] +
                 " sigma=" + std::to_string(state.range(1)) + " bins");
  state.counters["states"] = states;
  state.counters["neighbours"] =
      static_cast<double>(propagated) / static_cast<double>(state.iterations());
  state.counters["q_B_per_state"] = q_bytes / states;
  state.counters["nb_B_per_state"] = nb_bytes / states;
  per_step(state);
}
BENCHMARK(BM_ControlXsqStep)
    ->ArgsProduct({{0, 1, 2, 3}, {2, 4}})
    ->ArgNames({"task", "sigma_bins"})
    ->Iterations(1000000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
