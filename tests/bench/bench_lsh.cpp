// Neighbourhood build time and recall (docs/performance.md): the exact index (grid hash) against
// locality-sensitive hashing (neighbours.index = lsh) on n random states in [0, 1)^d (a fixed
// seed), d = 4, 8, 16, one action, a Gaussian similarity whose radius bound at the level 0.3 holds
// about 30 states in its ball (R = (30 / (n V_d))^(1/d), V_d the unit ball's volume; fewer at
// the cube's faces).
//
// lsh (index 1): the time to construct the neighbourhoods (hash tables and the recall sample of
// neighbours.lsh.sample pairs) and to build every pair's list (build_all), as an eager build does
// (LshParams::join: the candidate pairs found at construction). Counters: build_s (the
// whole build, CPU), recall (the construction's, on its sample), check_recall (found / exact
// neighbours of 1,000 other pairs drawn from seed 7, against exact searches made outside the
// timing), neighbours (a pair's list, mean over all pairs), index_MB (PairNeighbourhoods'
// memory_bytes after the build).
// exact (index 0): the full build is out of reach at 8 and 16 dimensions (the grid hash projects
// on three coordinates, so a query visits a large part of the states), so the time is that of the
// lists of 1,000 pairs (the check sample above), scaled to all n pairs: build_s_est. recall = 1.
//
// BM_MinHashBuild: the same for MinHash (neighbours.lsh.family = minhash) and the Jaccard index of
// the states' non-zero sets (the jaccard plugin with parts=state) at the level 0.8 (XSQ's default
// xsq.delta): n states over 64 columns in n / 30 clusters, each cluster a random set of 8 columns,
// each state its cluster's set with every column swapped for a random one with chance 0.05 (seed
// 20261224), one action. The exact index there is the Jaccard prefilter (every state's set
// compared with the query's).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/similarity.hpp"

namespace {

class Gaussian final : public xsq::Similarity {
 public:
  explicit Gaussian(double sigma_s) : ss_(sigma_s) {}
  std::string name() const override { return "bench_gaussian"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      double ds = 0.0;
      for (size_t j = 0; j < p.state_len; ++j) {
        const double t = p.state[j] - batch[i].state[j];
        ds += t * t;
      }
      out[i] = std::exp(-ds / (2 * ss_ * ss_));
    }
  }
  bool has_radius() const override { return true; }
  double radius(double delta) const override { return ss_ * std::sqrt(-2.0 * std::log(delta)); }

 private:
  double ss_;
};

constexpr double kLevel = 0.3;
constexpr int kCheck = 1000;

xsq::Matrix random_states(int64_t n, int64_t d) {
  xsq::Matrix x(n, d);
  xsq::Rng rng(20261224);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t j = 0; j < d; ++j) x(i, j) = rng.uniform();
  return x;
}

// sigma_s such that R(0.3) holds about 30 states of n uniform ones in the unit cube.
double sigma_for(int64_t n, int64_t d) {
  const double pi = 3.14159265358979323846;
  const double dd = static_cast<double>(d);
  const double volume = std::pow(pi, dd / 2) / std::tgamma(dd / 2 + 1);
  const double r = std::pow(30.0 / (static_cast<double>(n) * volume), 1.0 / dd);
  return r / std::sqrt(-2.0 * std::log(kLevel));
}

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Measures one row: with `lsh`, the whole approximate build of `xs` under `f` at `level` with
// `p` (construction, every list) and its recall; without, the exact lists of the check sample,
// scaled to all states. Sets the counters both benchmarks report (see the file comment).
void measure(benchmark::State& state, const xsq::Matrix& xs,
             const std::shared_ptr<const xsq::Similarity>& f, double level, bool lsh,
             const xsq::LshParams& p, const char* lsh_label, const char* exact_label) {
  const int64_t n = xs.rows();
  const xsq::Matrix ms = xsq::Matrix::Zero(1, 1);
  // The check sample and its exact lists (outside the timing).
  std::vector<int32_t> check;
  xsq::Rng pick(7);
  for (int i = 0; i < kCheck; ++i) check.push_back(static_cast<int32_t>(pick.bounded(n)));
  std::vector<int32_t> ids;
  std::vector<double> sims;
  double exact_seconds = 0.0;
  uint64_t exact_found = 0;
  {
    xsq::PairNeighbourhoods exact(xs, ms, f, xsq::NeighbourMode::Index, level, 0);
    const double t0 = cpu_seconds();
    for (const int32_t pair : check) {
      exact.search(pair, level, ids, sims);
      exact_found += ids.size();
    }
    exact_seconds = cpu_seconds() - t0;
  }
  double build = 0.0, construct = 0.0, recall = 1.0, found = 0.0, neighbours = 0.0, bytes = 0.0;
  for (auto _ : state) {
    if (!lsh) {
      build = exact_seconds * static_cast<double>(n) / kCheck;
      neighbours = static_cast<double>(exact_found) / kCheck;
      found = static_cast<double>(exact_found);
      continue;
    }
    const double t0 = cpu_seconds();
    xsq::PairNeighbourhoods nb(xs, ms, f, xsq::NeighbourMode::Index, level, size_t{3} << 30,
                               xsq::NeighbourIndex::Lsh, nullptr, p);
    construct = cpu_seconds() - t0;
    nb.build_all(level);
    build = cpu_seconds() - t0;
    recall = nb.lsh_recall();
    bytes = static_cast<double>(nb.memory_bytes());
    double total = 0.0;
    for (int32_t q = 0; q < static_cast<int32_t>(n); ++q)
      total += static_cast<double>(nb.get(q, level).size);
    neighbours = total / static_cast<double>(n);
    found = 0.0;
    for (const int32_t pair : check) found += static_cast<double>(nb.get(pair, level).size);
  }
  state.SetLabel(lsh ? lsh_label : exact_label);
  state.counters[lsh ? "build_s" : "build_s_est"] = build;
  if (lsh) state.counters["construct_s"] = construct;
  state.counters["recall"] = recall;
  state.counters["check_recall"] =
      exact_found == 0 ? 1.0 : found / static_cast<double>(exact_found);
  state.counters["neighbours"] = neighbours;
  state.counters["index_MB"] = bytes / (1024.0 * 1024.0);
}

// Args: states, dimensions, index (0 exact, 1 lsh), tables, projections, width x 10.
void BM_NeighbourhoodBuild(benchmark::State& state) {
  const int64_t n = state.range(0), d = state.range(1);
  xsq::LshParams p;
  p.tables = static_cast<int>(state.range(3));
  p.projections = static_cast<int>(state.range(4));
  p.width = static_cast<double>(state.range(5)) / 10.0;
  p.min_recall = 0.0;  // measured and reported, not enforced here
  p.join = true;       // an eager build (neighbours.build = eager): the join at construction
  measure(state, random_states(n, d), std::make_shared<Gaussian>(sigma_for(n, d)), kLevel,
          state.range(2) == 1, p, "lsh", "exact (lists of 1000 pairs, scaled)");
}

// 10^5 (to iterate: --benchmark_filter=n:100000/) and 10^6 states; exact then lsh (the keys'
// defaults: 40 tables of 10 projections, width 4 R) for each dimension.
void build_args(benchmark::internal::Benchmark* b) {
  for (const int64_t n : {100000, 1000000})
    for (const int64_t d : {4, 8, 16}) {
      b->Args({n, d, 0, 40, 10, 40});
      b->Args({n, d, 1, 40, 10, 40});
    }
}
// Other parameter sets (the trade-off of docs/performance.md).
void sweep_args(benchmark::internal::Benchmark* b) {
  for (const auto& [tables, projections, width10] :
       std::vector<std::array<int64_t, 3>>{{60, 12, 40}, {90, 14, 40}})
    b->Args({1000000, 8, 1, tables, projections, width10});
  // At 16 dimensions the defaults' buckets hold many far states: more, narrower keys.
  b->Args({1000000, 16, 1, 100, 14, 40});
}
BENCHMARK(BM_NeighbourhoodBuild)
    ->Apply(sweep_args)
    ->ArgNames({"n", "d", "lsh", "L", "k", "w10"})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_NeighbourhoodBuild)
    ->Apply(build_args)
    ->ArgNames({"n", "d", "lsh", "L", "k", "w10"})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// The jaccard plugin with parts=state: J(Z(s), Z(u)), declaring J(delta) = delta.
class JaccardState final : public xsq::Similarity {
 public:
  std::string name() const override { return "bench_jaccard_state"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i)
      out[i] = xsq::nonzero_jaccard(p.state, p.state_len, batch[i].state, batch[i].state_len);
  }
  bool has_jaccard_bound() const override { return true; }
  double jaccard_bound(double delta) const override { return delta; }
};

xsq::Matrix clustered_sets(int64_t n) {
  const int64_t d = 64, size = 8, clusters = std::max<int64_t>(1, n / 30);
  xsq::Rng rng(20261224);
  std::vector<int64_t> sets(static_cast<size_t>(clusters * size));
  for (int64_t c = 0; c < clusters; ++c)
    for (int64_t k = 0; k < size;) {
      const auto col = static_cast<int64_t>(rng.bounded(d));
      bool seen = false;
      for (int64_t j = 0; j < k; ++j) seen = seen || sets[static_cast<size_t>(c * size + j)] == col;
      if (!seen) sets[static_cast<size_t>(c * size + k++)] = col;
    }
  xsq::Matrix x = xsq::Matrix::Zero(n, d);
  for (int64_t i = 0; i < n; ++i) {
    const auto c = static_cast<int64_t>(rng.bounded(static_cast<uint64_t>(clusters)));
    for (int64_t k = 0; k < size; ++k) {
      int64_t col = sets[static_cast<size_t>(c * size + k)];
      if (rng.uniform() < 0.05) col = static_cast<int64_t>(rng.bounded(d));
      x(i, col) = 1.0;
    }
  }
  return x;
}

constexpr double kJaccardLevel = 0.8;

// Args: states, index (0 exact, 1 lsh), tables, rows (0: automatic).
void BM_MinHashBuild(benchmark::State& state) {
  xsq::LshParams p;
  p.family = xsq::LshFamily::MinHash;
  p.tables = static_cast<int>(state.range(2));
  p.rows = static_cast<int>(state.range(3));
  p.min_recall = 0.0;
  p.join = true;
  const bool lsh = state.range(1) == 1;
  measure(state, clustered_sets(state.range(0)), std::make_shared<JaccardState>(), kJaccardLevel,
          lsh, p, "minhash", "exact (Jaccard prefilter, 1000 pairs, scaled)");
  if (lsh)
    state.counters["rows"] = p.rows > 0 ? p.rows : xsq::minhash_rows(p.tables, kJaccardLevel);
}
BENCHMARK(BM_MinHashBuild)
    ->Args({100000, 0, 40, 0})
    ->Args({100000, 1, 40, 0})
    ->Args({1000000, 0, 40, 0})
    ->Args({1000000, 1, 40, 0})
    ->Args({1000000, 1, 20, 0})
    ->ArgNames({"n", "lsh", "L", "r"})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
