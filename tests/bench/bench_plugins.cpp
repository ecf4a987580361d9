// Throughput of the shipped similarity plugins through the batch call, as the core sees them
// (xsq::Similarity::evaluate: one plugin call per batch plus the host's range check of every
// value). items_per_second is pairs per second. Plugins come from XSQ_PLUGIN_PATH when it is set,
// else from the build tree (build/lib/xsq/plugins, found beside bin/).
//
//   build/bin/bench_plugins --benchmark_filter=batch:2736
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugin_registry.hpp"
#include "xsq/core/rng.hpp"

namespace {

xsq::PluginRegistry& registry() {
  static xsq::PluginRegistry* r = [] {
    auto* reg = new xsq::PluginRegistry();
    reg->scan();
    return reg;
  }();
  return *r;
}

// Random features shaped like scenario 3 of docs/gridworld.md: 342 states x 8 actions, d_s = d_a
// = 2.
struct Features {
  xsq::Matrix xs, ms;
  std::vector<xsq::PairView> pairs;
  Features(int32_t ns, int32_t na) : xs(ns, 2), ms(na, 2) {
    xsq::Rng rng(7);
    for (int32_t i = 0; i < ns; ++i)
      for (int j = 0; j < 2; ++j) xs(i, j) = rng.uniform();
    for (int32_t i = 0; i < na; ++i)
      for (int j = 0; j < 2; ++j) ms(i, j) = rng.uniform() * 2.0 - 1.0;
    for (int32_t s = 0; s < ns; ++s)
      for (int32_t a = 0; a < na; ++a)
        pairs.push_back(xsq::PairView{xs.row(s).data(), 2, ms.row(a).data(), 2});
  }
};

void bench(benchmark::State& state, const std::string& name, const std::string& params) {
  static const Features features(342, 8);
  std::shared_ptr<xsq::Similarity> f;
  try {
    f = registry().create(name, params);
  } catch (const xsq::Error& e) {
    state.SkipWithError(e.what());
    return;
  }
  const size_t n = std::min<size_t>(static_cast<size_t>(state.range(0)), features.pairs.size());
  std::vector<double> out(n);
  size_t next = 0;
  for (auto _ : state) {
    const xsq::PairView& p = features.pairs[next];
    next = (next + 97) % features.pairs.size();
    f->evaluate(p, features.pairs.data(), n, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(n));
  state.SetLabel(name + (params.empty() ? "" : "(" + params + ")"));
}

#define XSQ_BENCH_PLUGIN(id, name, params) \
  void id(benchmark::State& state) {       \
    bench(state, name, params);            \
  }                                        \
  BENCHMARK(id)->ArgName("batch")->Arg(1)->Arg(16)->Arg(256)->Arg(2736)

XSQ_BENCH_PLUGIN(BM_inverse_distance, "inverse_distance", "");
XSQ_BENCH_PLUGIN(BM_gaussian, "gaussian", "sigma_s=0.5;sigma_a=1");
XSQ_BENCH_PLUGIN(BM_jaccard, "jaccard", "");
XSQ_BENCH_PLUGIN(BM_mixed, "mixed", "gaussian=0,1:sigma=0.5:w=2;match=2,3;jaccard=0-3");

}  // namespace

BENCHMARK_MAIN();
