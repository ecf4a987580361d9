// XSQ on large lattices (docs/performance.md): the warm step and the memory of the list index
// (neighbours.index = exact) against the stencil, on open side x side lattices of 10^3 to 10^7
// states with about 30 and about 300 neighbours a pair.
//
// The world: integer coordinates as state features (exact differences), 4 moves (N, E, S, W) whose
// action features are their unit vectors, a Gaussian similarity with sigma_a = 10 (every action of
// a near state counts) and sigma_s = 1 (about 30 neighbours a pair at delta 0.3) or 3.15 (about
// 300), XSQ at a constant threshold of 0.3. A step: random walks of 200 steps from uniformly drawn
// states, 400,000 transitions, walked once before the timing (so the lists the steps need are
// built: warm), then over and over.
//
// Counters: ns_per_step, neighbours (propagated a step), nb_MB (PairNeighbourhoods::memory_bytes),
// q_MB, B_per_state (Q-table and neighbourhoods over the states) and rss_MB, the process's resident
// memory after the agent is made and warmed (the world, its transitions and one agent: the
// previous benchmark's agent is freed first).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/xsq_learning.hpp"
#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/similarity.hpp"

namespace {

class Gaussian final : public xsq::Similarity {
 public:
  Gaussian(double sigma_s, double sigma_a) : ss_(sigma_s), sa_(sigma_a) {}
  std::string name() const override { return "bench_gaussian"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      double ds = 0.0, da = 0.0;
      for (size_t j = 0; j < p.state_len; ++j) {
        const double t = p.state[j] - batch[i].state[j];
        ds += t * t;
      }
      for (size_t j = 0; j < p.action_len; ++j) {
        const double t = p.action[j] - batch[i].action[j];
        da += t * t;
      }
      out[i] = std::exp(-(ds / (2 * ss_ * ss_) + da / (2 * sa_ * sa_)));
    }
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return ss_ * std::sqrt(-2.0 * std::log(delta)); }

 private:
  double ss_, sa_;
};

// An open side x side lattice, state id r * side + c, declared as such.
class LatticeWorld final : public xsq::Environment {
 public:
  explicit LatticeWorld(int32_t side) : side_(side), xs_(int64_t{side} * side, 2), ms_(4, 2) {
    for (int32_t r = 0; r < side; ++r)
      for (int32_t c = 0; c < side; ++c) {
        xs_(int64_t{r} * side + c, 0) = r;
        xs_(int64_t{r} * side + c, 1) = c;
      }
    ms_ << -1, 0, 0, 1, 1, 0, 0, -1;
  }
  int32_t num_states() const override { return static_cast<int32_t>(xs_.rows()); }
  int32_t num_actions() const override { return 4; }
  const xsq::Matrix& state_features() const override { return xs_; }
  const xsq::Matrix& action_features() const override { return ms_; }
  int32_t max_steps() const override { return 200; }
  int32_t reset(xsq::Rng& rng) override {
    return static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(num_states())));
  }
  xsq::StepResult step(int32_t s, int32_t a, xsq::Rng&) override {
    int32_t r = s / side_, c = s % side_;
    const int32_t dr[] = {-1, 0, 1, 0}, dc[] = {0, 1, 0, -1};
    r = std::min(std::max(r + dr[a], 0), side_ - 1);
    c = std::min(std::max(c + dc[a], 0), side_ - 1);
    const int32_t next = r * side_ + c;
    return {next, next == 0 ? 10.0 : -1.0, next == 0};
  }
  std::optional<xsq::Lattice> lattice() const override { return xsq::Lattice{{side_, side_}, {}}; }

 private:
  int32_t side_;
  xsq::Matrix xs_, ms_;
};

struct Workload {
  std::unique_ptr<LatticeWorld> world;
  std::vector<xsq::Transition> transitions;
};

// One world at a time (10^7 states: 160 MB of features).
Workload& workload(int32_t side) {
  static std::map<int32_t, Workload> cache;
  auto it = cache.find(side);
  if (it != cache.end()) return it->second;
  cache.clear();
  Workload w;
  w.world = std::make_unique<LatticeWorld>(side);
  xsq::Rng rng(11), unused(0);
  const auto ns = static_cast<uint64_t>(w.world->num_states());
  int32_t s = 0;
  for (int i = 0; i < 400000; ++i) {
    if (i % 200 == 0) s = static_cast<int32_t>(rng.bounded(ns));
    const auto a = static_cast<int32_t>(rng.bounded(4));
    const xsq::StepResult r = w.world->step(s, a, unused);
    w.transitions.push_back({s, a, r.reward, r.next_state, r.terminated});
    s = r.terminated ? static_cast<int32_t>(rng.bounded(ns)) : r.next_state;
  }
  return cache.emplace(side, std::move(w)).first->second;
}

double resident_mb() {
  long pages = 0, resident = 0;
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return 0.0;
  if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
  std::fclose(f);
  return static_cast<double>(resident) * 4096.0 / (1024.0 * 1024.0);
}

const char* const kIndexes[] = {"exact", "stencil"};

// Args: side, neighbours (30 or 300), index (0 exact, 1 stencil).
void BM_LatticeXsqStep(benchmark::State& state) {
  const auto side = static_cast<int32_t>(state.range(0));
  const auto wanted = state.range(1);
  const int index = static_cast<int>(state.range(2));
  // One agent at a time: kept across the repetitions of a benchmark, freed before the next one's
  // is made (so rss_MB counts one).
  static std::map<std::vector<int64_t>, std::unique_ptr<xsq::Agent>> kept;
  const std::vector<int64_t> key = {side, wanted, index};
  Workload& w = workload(side);
  if (kept.count(key) == 0) {
    kept.clear();
    xsq::Config c;
    c.set("similarity", std::string("bench"));
    c.set("xsq.threshold", std::string("constant"));
    c.set("xsq.delta", 0.3);
    c.set("neighbours.index", std::string(kIndexes[index]));
    c.set("neighbours.cache_mb", 4096.0);
    c.set("epsilon.start", 0.0);
    const double sigma = wanted >= 300 ? 3.15 : 1.0;
    auto f = [sigma](const std::string&, const std::string&) -> std::shared_ptr<xsq::Similarity> {
      return std::make_shared<Gaussian>(sigma, 10.0);
    };
    auto agent = xsq::make_agent("xsq", *w.world, c, f);
    for (const xsq::Transition& t : w.transitions) agent->update(t);  // warm
    kept[key] = std::move(agent);
  }
  xsq::Agent* agent = kept[key].get();
  auto* x = dynamic_cast<xsq::XSQLearning*>(agent);
  size_t i = 0, propagated = 0;
  for (auto _ : state) {
    agent->update(w.transitions[i]);
    propagated += x->last_propagated();
    if (++i == w.transitions.size()) i = 0;
  }
  const xsq::PairNeighbourhoods& nb = x->neighbourhoods();
  const double states = static_cast<double>(w.world->num_states());
  const double q_bytes = static_cast<double>(agent->q().size()) * sizeof(double);
  const double nb_bytes = static_cast<double>(nb.memory_bytes());
  state.SetLabel(std::string(nb.stencil() ? "stencil" : "lists") + " " +
                 std::to_string(w.world->num_states()) + " states");
  state.counters["states"] = states;
  state.counters["neighbours"] =
      static_cast<double>(propagated) / static_cast<double>(state.iterations());
  state.counters["nb_MB"] = nb_bytes / (1024.0 * 1024.0);
  state.counters["q_MB"] = q_bytes / (1024.0 * 1024.0);
  state.counters["B_per_state"] = (q_bytes + nb_bytes) / states;
  state.counters["rss_MB"] = resident_mb();
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
// Sides 32, 100, 317, 1000, 3163: 1,024 to 10,004,569 states; exact, then stencil, for each size
// and neighbourhood (side by side: the cores' speed changes from hour to hour).
void lattice_args(benchmark::internal::Benchmark* b) {
  for (const int64_t nb : {30, 300})
    for (const int64_t side : {32, 100, 317, 1000, 3163})
      for (const int64_t index : {0, 1}) b->Args({side, nb, index});
}
BENCHMARK(BM_LatticeXsqStep)
    ->Apply(lattice_args)
    ->ArgNames({"side", "nb", "index"})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
