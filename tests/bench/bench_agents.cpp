// Throughput of the similarity-based agents (docs/algorithms.md) and of the neighbourhood index.
//   build/bin/bench_agents [--benchmark_filter=...]
//
// - BM_Train/<algorithm>/<scenario>: learning steps per second through the in-library loop, the
//   protocol's settings (docs/protocol.md), no evaluation; a fresh agent per iteration, so lazy
//   neighbourhood building is included.
// - BM_ProtocolRun/<algorithm>/<scenario>: one whole protocol run (80,000 steps, 161 evaluations of
//   21 greedy episodes).
// - BM_TrainAfterAnneal/<algorithm>/<scenario>: training steps per second of an agent that has
//   already trained 20,000 steps (XSQ's default threshold at its end, 1.0; epsilon at its end).
// - BM_XsqStep/<side>/<mode>: XSQ per-step time (agent.update only, over a pre-generated
//   random-walk transition list with uniformly drawn episode starts) with a constant threshold,
//   through the warm index (mode 0: all neighbourhoods built up front), the lazy index (1: a fresh
//   agent, builds included) or brute force (2); mode 3 is the warm index over walks that all start
//   from the map's centre, so that the cells they touch stay in the caches whatever the size (the
//   step's cost without the memory traffic of a large table). side 0 is scenario 3 at delta 0.8
//   (unit features); side n > 0 an open n x n map with `cells` features at delta 0.3 (about 30
//   neighbours a pair whatever the size).
//
// - BM_MinimalXsqStep: the same steps as BM_XsqStep/side:0/mode:0 through a hand-written kernel
//   over precomputed neighbour lists (minimal_loops.hpp, same arithmetic: test_minimal_loops.cpp
//   checks the tables are equal bit for bit); the ratio BM_XsqStep / BM_MinimalXsqStep is the
//   library's overhead.
//
// Similarities come from the shipped plugins (the process-wide registry: build/lib/xsq/plugins)
// when they are built, else from an equivalent C++ inverse distance (the label says which).
#include <benchmark/benchmark.h>

#include <cmath>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "minimal_loops.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"

namespace {

const char* const kAlgorithms[] = {"q", "qlsmooth_obs", "qlsmooth_act", "qs", "xsq"};

class InverseDistance final : public xsq::Similarity {
 public:
  std::string name() const override { return "cxx_inverse_distance"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      double s = 0.0, a = 0.0;
      for (size_t j = 0; j < p.state_len; ++j)
        s += (p.state[j] - batch[i].state[j]) * (p.state[j] - batch[i].state[j]);
      for (size_t j = 0; j < p.action_len; ++j)
        a += (p.action[j] - batch[i].action[j]) * (p.action[j] - batch[i].action[j]);
      out[i] = 1.0 / (std::sqrt(s) + std::sqrt(a) + 1.0);
    }
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return 1.0 / delta - 1.0; }
};

const xsq::SimilarityFactory& factory() {
  static const xsq::SimilarityFactory f = [] {
    xsq::PluginRegistry& reg = xsq::PluginRegistry::shared();
    if (reg.contains("inverse_distance")) return reg.factory();
    return xsq::SimilarityFactory(
        [](const std::string&, const std::string&) -> std::shared_ptr<xsq::Similarity> {
          return std::make_shared<InverseDistance>();
        });
  }();
  return f;
}

std::string similarity_label() {
  return xsq::PluginRegistry::shared().contains("inverse_distance") ? "plugin" : "c++";
}

void BM_Train(benchmark::State& state) {
  const char* algorithm = kAlgorithms[state.range(0)];
  xsq::GridWorld world = xsq::GridWorld::scenario(static_cast<int32_t>(state.range(1)));
  const int64_t steps = 80000;
  for (auto _ : state) {
    auto agent = xsq::make_agent(algorithm, world, xsq::Config{}, factory());
    xsq::TrainOptions o;
    o.steps = steps;
    o.eval_every = 0;
    xsq::train(*agent, world, o);
    benchmark::DoNotOptimize(agent->q().data());
  }
  state.SetLabel(std::string(algorithm) + " " + similarity_label());
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Train)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {1, 2, 3}})
    ->ArgNames({"algo", "scenario"})
    ->Unit(benchmark::kMillisecond);

// Training steps after XSQ's default threshold schedule has reached its end (delta 1.0 from step
// 10,000: no neighbour is then walked, each list's first similarity is below it), against
// Q-learning under the same conditions: both agents first train 20,000 steps (so epsilon is at
// its end too), then each iteration trains 80,000 more steps, no evaluation.
// Out of line, for callgrind: --toggle-collect='*train_after_anneal*' counts only the timed steps.
[[gnu::noinline]] void train_after_anneal(xsq::Agent& agent, xsq::Environment& world,
                                          const xsq::TrainOptions& o) {
  xsq::train(agent, world, o);
}

void BM_TrainAfterAnneal(benchmark::State& state) {
  const char* algorithm = kAlgorithms[state.range(0)];
  const auto scenario = static_cast<int32_t>(state.range(1));
  // The agents are kept across the framework's calls: the first 20,000 steps run once.
  static std::map<std::pair<int64_t, int32_t>,
                  std::pair<std::unique_ptr<xsq::GridWorld>, std::unique_ptr<xsq::Agent>>>
      kept;
  auto& slot = kept[{state.range(0), scenario}];
  xsq::TrainOptions o;
  o.eval_every = 0;
  if (!slot.second) {
    slot.first = std::make_unique<xsq::GridWorld>(xsq::GridWorld::scenario(scenario));
    slot.second = xsq::make_agent(algorithm, *slot.first, xsq::Config{}, factory());
    o.steps = 20000;
    xsq::train(*slot.second, *slot.first, o);
  }
  o.steps = 80000;
  for (auto _ : state) {
    o.seed += 1;  // another run's streams, the same agent
    train_after_anneal(*slot.second, *slot.first, o);
    benchmark::DoNotOptimize(slot.second->q().data());
  }
  state.SetLabel(std::string(algorithm) + " " + similarity_label());
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(o.steps),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TrainAfterAnneal)
    ->ArgsProduct({{0, 4}, {1, 2, 3}})
    ->ArgNames({"algo", "scenario"})
    ->Unit(benchmark::kMillisecond);

void BM_ProtocolRun(benchmark::State& state) {
  const char* algorithm = kAlgorithms[state.range(0)];
  xsq::GridWorld world = xsq::GridWorld::scenario(static_cast<int32_t>(state.range(1)));
  for (auto _ : state) {
    auto agent = xsq::make_agent(algorithm, world, xsq::Config{}, factory());
    benchmark::DoNotOptimize(xsq::train(*agent, world, xsq::TrainOptions{}).back().mean_return);
  }
  state.SetLabel(std::string(algorithm) + " " + similarity_label());
  state.counters["steps_per_s"] =
      benchmark::Counter(80000.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ProtocolRun)
    ->ArgsProduct({{0, 4}, {1, 2, 3}})
    ->ArgNames({"algo", "scenario"})
    ->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------------------------
// Per-step XSQ time: index against brute force, and its growth with the number of states.

// An open side x side map: start top left, goal bottom right.
std::string open_map_text(int32_t side) {
  std::string text;
  for (int32_t r = 0; r < side; ++r) {
    std::string row(static_cast<size_t>(side), '.');
    if (r == 0) row[0] = 'S';
    if (r == side - 1) row[static_cast<size_t>(side - 1)] = 'G';
    text += row + "\n";
  }
  return text;
}

xsq::GridOptions cells_features() {
  xsq::GridOptions o;
  o.features = xsq::StateFeatures::Cells;
  return o;
}

xsq::GridWorld open_map(int32_t side) {
  return xsq::GridWorld(xsq::GridMap::parse(open_map_text(side)), cells_features());
}

struct Workload {
  std::unique_ptr<xsq::GridWorld> world;
  std::vector<xsq::Transition> transitions;
  double delta;
};

// Random walks of 200 steps from uniformly drawn states (`local`: all from the middle state, the
// map's centre), uniformly random actions.
const Workload& workload(int32_t side, bool local = false) {
  static std::map<std::pair<int32_t, bool>, Workload> cache;
  auto it = cache.find({side, local});
  if (it != cache.end()) return it->second;
  Workload w;
  w.world =
      std::make_unique<xsq::GridWorld>(side == 0 ? xsq::GridWorld::scenario(3) : open_map(side));
  w.delta = side == 0 ? 0.8 : 0.3;
  xsq::Rng rng(11);
  const auto ns = static_cast<uint64_t>(w.world->num_states());
  const auto middle = static_cast<int32_t>(ns / 2 + static_cast<uint64_t>(side / 2));
  int32_t s = 0;
  for (int i = 0; i < 400000; ++i) {
    if (i % 200 == 0) s = local ? middle : static_cast<int32_t>(rng.bounded(ns));
    const auto a = static_cast<int32_t>(rng.bounded(8));
    const xsq::StepResult r = w.world->move(s, a);
    w.transitions.push_back({s, a, r.reward, r.next_state, r.terminated});
    if (r.terminated)
      s = local ? middle : static_cast<int32_t>(rng.bounded(ns));
    else
      s = r.next_state;
  }
  return cache.emplace(std::make_pair(side, local), std::move(w)).first->second;
}

std::unique_ptr<xsq::Agent> xsq_agent(const Workload& w, const std::string& mode, bool eager) {
  xsq::Config c;
  c.set("xsq.threshold", std::string("constant"));
  c.set("xsq.delta", w.delta);
  c.set("neighbours.mode", mode);
  c.set("neighbours.cache_mb", 4096.0);
  c.set("neighbours.build", std::string(eager ? "eager" : "lazy"));
  c.set("epsilon.start", 0.0);
  return xsq::make_agent("xsq", *w.world, c, factory());
}

const char* const kModes[] = {"index_warm", "index_lazy", "brute", "index_warm_local"};

void BM_XsqStep(benchmark::State& state) {
  const auto side = static_cast<int32_t>(state.range(0));
  const int mode = static_cast<int>(state.range(1));
  const Workload& w = workload(side, mode == 3);
  // Warm and brute agents are kept across the framework's calls (the eager build runs once; modes
  // 0 and 3 share one agent).
  static std::map<std::pair<int32_t, int>, std::unique_ptr<xsq::Agent>> kept;
  std::unique_ptr<xsq::Agent> fresh;
  xsq::Agent* agent = nullptr;
  if (mode == 1) {
    fresh = xsq_agent(w, "index", false);
    agent = fresh.get();
  } else {
    auto& slot = kept[{side, mode == 3 ? 0 : mode}];
    if (!slot) slot = xsq_agent(w, mode == 2 ? "brute" : "index", mode != 2);
    agent = slot.get();
  }
  auto* x = dynamic_cast<xsq::XSQLearning*>(agent);
  size_t i = 0, propagated = 0;
  for (auto _ : state) {
    agent->update(w.transitions[i]);
    propagated += x->last_propagated();
    if (++i == w.transitions.size()) i = 0;
  }
  state.SetLabel(std::string(kModes[mode]) + " " + similarity_label() + " " +
                 std::to_string(w.world->num_states()) + " states");
  state.counters["states"] = static_cast<double>(w.world->num_states());
  state.counters["neighbours"] =
      static_cast<double>(propagated) / static_cast<double>(state.iterations());
  state.counters["cache_MB"] =
      static_cast<double>(x->neighbourhoods().memory_bytes()) / (1024.0 * 1024.0);
  // Memory per state (after the steps): the Q-table (8 |A| bytes) and the neighbourhoods
  // (PairNeighbourhoods::memory_bytes(): stored lists, intern table, 16 |A| bytes of headers, the
  // feature copy, the grid's index; brute: the features), not the world.
  const double states = static_cast<double>(w.world->num_states());
  const double q_bytes = static_cast<double>(agent->q().size()) * sizeof(double);
  const double nb_bytes = static_cast<double>(x->neighbourhoods().memory_bytes());
  state.counters["q_B_per_state"] = q_bytes / states;
  state.counters["nb_B_per_state"] = nb_bytes / states;
  state.counters["B_per_state"] = (q_bytes + nb_bytes) / states;
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
// Warm and brute: the framework picks the number of steps. Lazy: 400,000 steps from a fresh agent
// (builds on first visits included). Side 1000 (10^6 states, 8 M pairs): no brute force (a scan
// of 8 M pairs a step); its warm agent's eager build takes about 30 s, once.
BENCHMARK(BM_XsqStep)
    ->ArgsProduct({{0, 32, 100, 317}, {0, 2}})
    ->ArgNames({"side", "mode"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_XsqStep)->Args({1000, 0})->ArgNames({"side", "mode"})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_XsqStep)
    ->ArgsProduct({{32, 100, 317, 1000}, {3}})
    ->ArgNames({"side", "mode"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_XsqStep)
    ->ArgsProduct({{0, 32, 100, 317, 1000}, {1}})
    ->ArgNames({"side", "mode"})
    ->Iterations(400000)
    ->Unit(benchmark::kMicrosecond);

// The hand-written kernel on BM_XsqStep's workload (scenario 3, delta 0.8), lists precomputed.
void BM_MinimalXsqStep(benchmark::State& state) {
  const Workload& w = workload(0);
  xsq::PairNeighbourhoods index(w.world->state_features(), w.world->action_features(),
                                factory()("inverse_distance", ""), xsq::NeighbourMode::Index,
                                w.delta, size_t{1} << 32);
  const xsq::minimal::Neighbours lists = xsq::minimal::neighbours_at(index, w.delta);
  const xsq::XsqParams params;
  std::vector<double> q(
      static_cast<size_t>(w.world->num_states()) * static_cast<size_t>(w.world->num_actions()),
      0.0);
  size_t i = 0;
  for (auto _ : state) {
    xsq::minimal::xsq_update(lists, w.world->num_actions(), 0.1, 0.99, params.clip, params.iota,
                             w.transitions[i], q.data());
    if (++i == w.transitions.size()) i = 0;
  }
  benchmark::DoNotOptimize(q.data());
  state.SetLabel(similarity_label());
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MinimalXsqStep)->Unit(benchmark::kMicrosecond);

// QSLearning's dense step on scenario 3 (rows cached after the first visit).
void BM_QsStep(benchmark::State& state) {
  const Workload& w = workload(0);
  auto agent = xsq::make_agent("qs", *w.world, xsq::Config{}, factory());
  size_t i = 0;
  for (auto _ : state) {
    agent->update(w.transitions[i]);
    if (++i == w.transitions.size()) i = 0;
  }
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_QsStep)->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------------------------
// Creation on open maps (registered last: they fix glibc's mmap threshold, below).
//
// Large blocks are given to the program as fresh pages, and a page costs when it is first written
// (on this virtual machine about 11 us a 4 KiB page: 64 MB, 180 ms). Once blocks have been freed,
// glibc serves later ones from pages already written (and raises its mmap threshold), so creating
// an agent again in one process (or after other benchmarks) would look faster than creating it
// once in a new process. fresh_pages() sets the threshold to glibc's default (128 KiB, which also
// turns the adjustment off) and returns the free pages to the system (malloc_trim), before every
// timed creation: each one writes fresh pages, as in a new process.
void fresh_pages() {
#ifdef __GLIBC__
  static const bool fixed = mallopt(M_MMAP_THRESHOLD, 128 * 1024) == 1;
  (void)fixed;
  malloc_trim(0);
#endif
}

// BM_OpenMapWorld/side: the grid world built from a parsed open map (`cells` features).
void BM_OpenMapWorld(benchmark::State& state) {
  fresh_pages();
  const xsq::GridMap map = xsq::GridMap::parse(open_map_text(static_cast<int32_t>(state.range(0))));
  const xsq::GridOptions o = cells_features();
  int32_t states = 0;
  for (auto _ : state) {
    xsq::GridWorld world(map, o);
    states = world.num_states();
    benchmark::DoNotOptimize(world.state_features().data());
    state.PauseTiming();  // destruction not timed
    { const xsq::GridWorld gone = std::move(world); }
    fresh_pages();
    state.ResumeTiming();
  }
  state.counters["states"] = states;
}
BENCHMARK(BM_OpenMapWorld)->Arg(32)->Arg(1000)->ArgName("side")->Unit(benchmark::kMillisecond);

// BM_MakeAgent/side/config: xsq::make_agent("xsq", ...) with the default lazy build on an open
// map; config 0: BM_XsqStep's (constant threshold 0.3, about 34 neighbours a pair), 1: the
// library's defaults (linear threshold from 0.8: a grid of smaller cells). Destruction not timed.
void BM_MakeAgent(benchmark::State& state) {
  fresh_pages();
  const Workload& w = workload(static_cast<int32_t>(state.range(0)));
  xsq::Config c;
  if (state.range(1) == 0) {
    c.set("xsq.threshold", std::string("constant"));
    c.set("xsq.delta", w.delta);
  }
  size_t bytes = 0;
  for (auto _ : state) {
    std::unique_ptr<xsq::Agent> agent = xsq::make_agent("xsq", *w.world, c, factory());
    benchmark::DoNotOptimize(agent->q().data());
    state.PauseTiming();
    bytes = agent->q().size() * sizeof(double) +
            dynamic_cast<xsq::XSQLearning&>(*agent).neighbourhoods().memory_bytes();
    agent.reset();
    fresh_pages();
    state.ResumeTiming();
  }
  state.SetLabel(similarity_label());
  state.counters["states"] = static_cast<double>(w.world->num_states());
  state.counters["B_per_state"] =
      static_cast<double>(bytes) / static_cast<double>(w.world->num_states());
}
BENCHMARK(BM_MakeAgent)
    ->ArgsProduct({{32, 1000}, {0, 1}})
    ->ArgNames({"side", "config"})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
