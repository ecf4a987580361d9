// XSQ-Learning (the paper, Section 3.3), docs/algorithms.md: the Q-learning update, then every pair
// (u,b) != (s,a) with f(s,a,u,b) >= delta_t moves toward y by a step clipped at c, delta_t from a
// threshold policy (threshold.hpp). The propagation rule is XsqPropagator, shared with the xsq_*
// variants of the other one-step TD rules (sarsa.cpp, expected_sarsa.cpp, double_q.cpp).
#include "xsq_learning.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/checkpoint.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "xsq";
// run<false, ...> takes an observer it never calls (no function-local static: no guard per step).
const PropagationObserver kNoObserver;
}  // namespace

std::string XSQLearning::algorithm() const {
  return kName;
}

const std::vector<std::pair<std::string, Propagation>>& propagation_choices() {
  static const std::vector<std::pair<std::string, Propagation>> table = {
      {"target", Propagation::Target}, {"td", Propagation::Td}};
  return table;
}

Propagation parse_propagation(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, propagation_choices());
}

XsqParams xsq_params_from_config(const Config& cfg) {
  XsqParams p;
  p.clip = cfg.get_double("xsq.clip");
  p.iota = cfg.get_double("xsq.iota");
  p.propagation = parse_propagation(cfg.get_string("xsq.propagation"), "xsq.propagation");
  p.safe = cfg.get_bool("xsq.propagation.safe");
  p.safe_lowest = cfg.get_string("xsq.propagation.safe_reach") == "lowest";
  p.threshold = threshold_params_from_config(cfg);
  return p;
}

namespace {
using VT = ValueType;

// The keys of the similarity and the neighbourhoods (similarity_options.cpp) XSQ reads.
const std::vector<std::string>& xsq_similarity_keys() {
  static const std::vector<std::string> keys = {"similarity",
                                                "similarity.params",
                                                "neighbours.mode",
                                                "neighbours.cache_mb",
                                                "neighbours.build",
                                                "neighbours.index",
                                                "neighbours.lsh.tables",
                                                "neighbours.lsh.projections",
                                                "neighbours.lsh.width",
                                                "neighbours.lsh.seed",
                                                "neighbours.lsh.min_recall",
                                                "neighbours.lsh.sample",
                                                "neighbours.lsh.family",
                                                "neighbours.lsh.rows"};
  return keys;
}

// The keys of XSQ's propagation rule, declared with XSQ-Learning (its key group) and read as shared
// keys by the xsq_* variants.
const std::vector<KeySpec>& xsq_key_specs() {
  static const std::vector<KeySpec> keys = {
      {"xsq.threshold", VT::String, std::string("linear"),
       "threshold policy: constant, linear, exponential, knn, td or visits", std::nullopt,
       choice_names(threshold_kinds())},
      {"xsq.delta", VT::Double, 0.8, "threshold delta (constant) or its start delta0",
       Range::open_closed(0, 1)},
      {"xsq.threshold.delta_end", VT::Double, 1.0, "linear/exponential/visits: final threshold",
       Range::open_closed(0, 1)},
      {"xsq.threshold.steps", VT::Int, int64_t{10000}, "linear: steps from delta0 to delta_end",
       Range::at_least(0)},
      {"xsq.threshold.half_life", VT::Double, 2500.0, "exponential: half-life in steps",
       Range::above(0)},
      {"xsq.threshold.k", VT::Int, int64_t{8}, "knn: neighbours per pair", Range::at_least(0)},
      {"xsq.threshold.delta_floor", VT::Double, 0.5, "knn: lowest similarity considered",
       Range::open_closed(0, 1)},
      {"xsq.threshold.delta_min", VT::Double, 0.5, "td: lowest threshold",
       Range::open_closed(0, 1)},
      {"xsq.threshold.fast", VT::Double, 0.1, "td: rate of the fast moving average of |td|",
       Range::open_closed(0, 1)},
      {"xsq.threshold.slow", VT::Double, 0.001, "td: rate of the slow moving average of |td|",
       Range::open_closed(0, 1)},
      {"xsq.threshold.n_conf", VT::Int, int64_t{20},
       "visits: updates of a pair after which its threshold is delta_end, >= 1",
       Range::at_least(1)},
      {"xsq.clip", VT::Double, 0.4, "sim_clip_value c, in [0, 1]", Range::closed(0, 1)},
      {"xsq.iota", VT::Double, 1e-5, "iota, > 0", Range::above(0)},
      {"xsq.propagation", VT::String, std::string("target"),
       "target: neighbour moves toward y; td: neighbour receives beta_clip * td", std::nullopt,
       choice_names(propagation_choices())},
      {"xsq.propagation.safe", VT::Bool, false,
       "the safe rule: no propagated rise into a pair with a catastrophe of its own; a "
       "catastrophe's falls reach every pair with f >= the threshold's lowest"},
      {"xsq.propagation.safe_reach", VT::String, std::string("lowest"),
       "the safe rule's reach of a catastrophe: lowest (every pair with f >= the threshold's "
       "lowest) or schedule (the step's delta_t)",
       std::nullopt, std::vector<std::string>{"lowest", "schedule"}},
  };
  return keys;
}
}  // namespace

const std::vector<std::string>& xsq_propagation_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k;
    for (const KeySpec& key : xsq_key_specs()) k.push_back(key.key);
    for (const std::string& shared : xsq_similarity_keys()) k.push_back(shared);
    return k;
  }();
  return keys;
}

// ---------------------------------------------------------------------------------------------
// XsqPropagator

namespace {
// The LSH parameters with the way StateLsh finds candidates: by a join at construction when every
// neighbourhood is built up front (an eager build that builds), else by per-state queries.
LshParams lsh_for(const NeighbourOptions& o, const XsqParams& params) {
  LshParams p = o.lsh;
  p.join = o.eager && ThresholdPolicy(params.threshold).cap() != 0;
  return p;
}
}  // namespace

XsqPropagator::XsqPropagator(const Matrix& state_features, const Matrix& action_features,
                             std::shared_ptr<const Similarity> similarity, const XsqParams& params,
                             NeighbourOptions options)
    : params_(validate(params)),
      options_(options),
      similarity_(std::move(similarity)),
      threshold_(params.threshold),
      neighbours_(state_features, action_features, similarity_, options.mode,
                  ThresholdPolicy(params.threshold).lowest(), options.cache_bytes, options.index,
                  options.lattice.get(), lsh_for(options, params)) {
  if (options.eager && threshold_.cap() != 0) neighbours_.build_all(threshold_.lowest_from(0));
  const auto pairs = static_cast<size_t>(state_features.rows() * action_features.rows());
  if (threshold_.per_pair()) visits_.assign(pairs, 0);
  if (params_.safe) marks_.assign(pairs, 0);
  prefetch_ =
      neighbours_.mode() == NeighbourMode::Index && pairs * sizeof(double) >= kPrefetchBytes;
}

XsqPropagator XsqPropagator::from_context(const AgentContext& c) {
  const XsqParams p = validate(xsq_params_from_config(c.cfg));  // the keys first
  const NeighbourOptions options = xsq_neighbour_options(c);
  return XsqPropagator(c.env.state_features(), c.env.action_features(), c.similarity(), p, options);
}

const XsqParams& XsqPropagator::validate(const XsqParams& params) {
  check_key_value("xsq.clip", Value(params.clip));
  check_key_value("xsq.iota", Value(params.iota));
  ThresholdPolicy check(params.threshold);
  (void)check;
  return params;
}

void XsqPropagator::append_parameters(std::vector<std::pair<std::string, Value>>& p) const {
  const ThresholdParams& t = threshold_.params();
  p.emplace_back("xsq.threshold", std::string(to_string(t.kind)));
  p.emplace_back("xsq.delta", t.delta0);
  p.emplace_back("xsq.threshold.delta_end", t.delta_end);
  p.emplace_back("xsq.threshold.steps", t.steps);
  p.emplace_back("xsq.threshold.half_life", t.half_life);
  p.emplace_back("xsq.threshold.k", t.k);
  p.emplace_back("xsq.threshold.delta_floor", t.delta_floor);
  p.emplace_back("xsq.threshold.delta_min", t.delta_min);
  p.emplace_back("xsq.threshold.fast", t.fast);
  p.emplace_back("xsq.threshold.slow", t.slow);
  p.emplace_back("xsq.threshold.n_conf", t.n_conf);
  p.emplace_back("xsq.clip", params_.clip);
  p.emplace_back("xsq.iota", params_.iota);
  if (t.iota != params_.iota) p.emplace_back("xsq.iota", t.iota);  // would be a contradiction
  p.emplace_back("xsq.propagation",
                 std::string(choice_name(propagation_choices(), params_.propagation)));
  p.emplace_back("xsq.propagation.safe", params_.safe);
  p.emplace_back("xsq.propagation.safe_reach",
                 std::string(params_.safe_lowest ? "lowest" : "schedule"));
  xsq::append_parameters(options_, p);
  p.emplace_back("neighbours.index", std::string(choice_name(neighbour_indexes(), options_.index)));
  append_lsh_parameters(options_.lsh, p);
}

void XsqPropagator::save_state(StateWriter& w) const {
  w.finite(threshold_.e_fast(), "xsq td average e_fast");
  w.finite(threshold_.e_slow(), "xsq td average e_slow");
  w.u64(visits_.size());
  for (const int64_t v : visits_) w.i64(v);
  if (!params_.safe) return;  // the marks follow only with the safe rule (its key is then set)
  w.u64(marks_.size());
  for (const uint8_t m : marks_) w.u64(m);
}

void XsqPropagator::load_state(StateReader& r) {
  const double fast = r.finite("xsq td average e_fast");
  const double slow = r.finite("xsq td average e_slow");
  if (fast < 0.0 || slow < 0.0) r.bad("xsq td averages", "negative");
  threshold_.set_averages(fast, slow);
  const uint64_t n = r.u64("xsq visit count size");
  if (n != visits_.size())
    r.bad("xsq visit count size",
          std::to_string(n) + " counts where the agent keeps " + std::to_string(visits_.size()));
  for (int64_t& v : visits_)
    v = r.i64_in("xsq visit count", 0, std::numeric_limits<int64_t>::max());
  if (!params_.safe) return;
  const uint64_t m = r.u64("xsq catastrophe mark count");
  if (m != marks_.size())
    r.bad("xsq catastrophe mark count",
          std::to_string(m) + " marks where the agent keeps " + std::to_string(marks_.size()));
  for (uint8_t& mark : marks_) {
    const uint64_t v = r.u64("xsq catastrophe mark");
    if (v > 1) r.bad("xsq catastrophe mark", std::to_string(v) + " is not 0 or 1");
    mark = static_cast<uint8_t>(v);
  }
}

void XsqPropagator::prepare(int32_t pair, int64_t steps, bool catastrophe) {
  if (params_.safe && params_.safe_lowest && catastrophe && threshold_.cap() != 0) {
    // The safe rule: a catastrophe's step walks every neighbour the policy could ever reach.
    const double lowest = threshold_.lowest();
    nb_ = neighbours_.get(pair, lowest, lowest);
    size_t n = nb_.size;
    const int64_t cap = threshold_.cap();
    if (cap > 0 && n > static_cast<size_t>(cap)) n = static_cast<size_t>(cap);
    set_walk(pair, lowest, n);
    return;
  }
  const double fixed = threshold_.fixed_delta(steps);
  if (fixed > 0.0) {
    prepare_fixed(pair, fixed);
    return;
  }
  const int64_t visits = threshold_.per_pair() ? visits_[static_cast<size_t>(pair)] : 0;
  const double delta =
      threshold_.per_pair() ? threshold_.delta_for_visits(visits) : threshold_.delta(steps);
  const int64_t cap = threshold_.cap();
  nb_ = NeighbourList();
  if (cap != 0) {  // every similarity of the step is known before the first write
    const double lowest = threshold_.per_pair() ? threshold_.lowest_from_visits(visits)
                                                : threshold_.lowest_from(steps);
    // The list is prefetched only when its first entry will be walked.
    nb_ = neighbours_.get(pair, std::min(lowest, delta), delta);
  }
  size_t n = nb_.size;
  if (cap > 0 && n > static_cast<size_t>(cap)) n = static_cast<size_t>(cap);
  set_walk(pair, delta, n);
}

size_t XsqPropagator::count_walk(size_t n, double delta) const {
  return static_cast<size_t>(
      std::partition_point(nb_.sims, nb_.sims + n, [delta](double f) { return f >= delta; }) -
      nb_.sims);
}

namespace {

#if defined(__GNUC__)
// Two entries at a time (SSE2 on x86-64, NEON on AArch64, or scalar code where neither): a list
// holds each other pair once, so the two entries of a block are distinct table cells and their
// updates independent; each lane computes exactly the scalar expression (the same IEEE
// operations in the same order, no contraction: -ffp-contract=off), so the results are the
// scalar loop's bit for bit (Xsq.* tests compare against the observer's scalar path).
typedef double Double2 __attribute__((vector_size(16)));
typedef int64_t Int2 __attribute__((vector_size(16)));

template <bool kTarget, bool kPrefetch, bool kHeaders = kPrefetch>
size_t run_pairs(double* qb, const uint64_t* hb, ptrdiff_t moved_bytes, const int32_t* offsets,
                 const double* sims, size_t n, double alpha, double y, double td, double abs_td,
                 double c, double iota) {
  const Double2 va = {alpha, alpha}, vy = {y, y}, vtd = {td, td}, vabs = {abs_td, abs_td};
  const Double2 vc = {c, c}, viota = {iota, iota};
  const Int2 no_sign = {INT64_MAX, INT64_MAX};
  size_t i = 0;
  for (; i + 2 <= n; i += 2) {
    double* const q0 = qb + offsets[i];
    double* const q1 = qb + offsets[i + 1];
    if (kHeaders) {
      __builtin_prefetch(hb + offsets[i]);
      __builtin_prefetch(hb + offsets[i + 1]);
    }
    if (kPrefetch) {
      // The cells `moved` states away, as addresses (they may lie outside the table: a prefetch
      // does not fault, and no pointer is formed outside it).
      __builtin_prefetch(reinterpret_cast<const void*>(reinterpret_cast<uintptr_t>(q0) +
                                                       static_cast<uintptr_t>(moved_bytes)),
                         1);
      __builtin_prefetch(reinterpret_cast<const void*>(reinterpret_cast<uintptr_t>(q1) +
                                                       static_cast<uintptr_t>(moved_bytes)),
                         1);
    }
    const Double2 f = {sims[i], sims[i + 1]};
    const Double2 old = {*q0, *q1};
    const Double2 diff = vy - old;
    const Double2 abs_diff = reinterpret_cast<Double2>(reinterpret_cast<Int2>(diff) & no_sign);
    const Double2 beta = va * f * vabs / (abs_diff + viota);
    const Double2 beta_clip = vc < beta ? vc : beta;  // std::min(beta, c)
    const Double2 updated = old + beta_clip * (kTarget ? diff : vtd);
    *q0 = updated[0];
    *q1 = updated[1];
  }
  return i;
}
#endif

}  // namespace

template <bool kObserve, bool kTarget>
size_t XsqPropagator::run(double* q, int32_t num_actions, double alpha, const Transition& t,
                          size_t n, double y, double td, int32_t moved,
                          const PropagationObserver& observer) {
  const double abs_td = std::abs(td);
  const double c = params_.clip, iota = params_.iota;
  // Locals: the stores into q may not alias the list, but the compiler cannot know it of nb_.
  const int32_t* const offsets = nb_.offsets;
  const double* const sims = nb_.sims;
  double* const qb = q + nb_.base;
  size_t i = 0;
#if defined(__GNUC__)
  if (!kObserve && prefetch_) {
    const ptrdiff_t moved_bytes =
        static_cast<ptrdiff_t>(moved) * neighbours_.num_actions() * ptrdiff_t{sizeof(double)};
    const uint64_t* headers = neighbours_.header_data();
    if (headers != nullptr)
      i = run_pairs<kTarget, true>(qb, headers + nb_.base, moved_bytes, offsets, sims, n, alpha, y,
                                   td, abs_td, c, iota);
    else  // a stencil: no per-pair headers to prefetch
      i = run_pairs<kTarget, true, false>(qb, nullptr, moved_bytes, offsets, sims, n, alpha, y, td,
                                          abs_td, c, iota);
  } else if (!kObserve) {
    i = run_pairs<kTarget, false>(qb, nullptr, 0, offsets, sims, n, alpha, y, td, abs_td, c, iota);
  }
#endif
  // One pass over the n entries with f >= delta (prepare counted them); the rest after the pairs.
  for (; i < n; ++i) {
    const double f = sims[i];
    double* const qu = qb + offsets[i];
    const double old = *qu;
    const double diff = y - old;
    const double beta = alpha * f * abs_td / (std::abs(diff) + iota);
    const double beta_clip = std::min(beta, c);
    *qu = old + beta_clip * (kTarget ? diff : td);
    if (kObserve) {
      const auto u = static_cast<int32_t>(qu - q);
      observer({t.state, t.action, u / num_actions, u % num_actions, f, old, *qu, y, td});
    }
  }
  return n;
}

size_t XsqPropagator::run_safe(double* q, int32_t num_actions, double alpha, const Transition& t,
                               double y, double td, const PropagationObserver& observer) {
  const bool target_rule = params_.propagation == Propagation::Target;
  const bool catastrophe = t.catastrophe;
  const double abs_td = std::abs(td);
  const double c = params_.clip, iota = params_.iota;
  double* const qb = q + nb_.base;
  for (size_t i = 0; i < n_; ++i) {
    const double f = nb_.sims[i];
    double* const qu = qb + nb_.offsets[i];
    const auto u = static_cast<int32_t>(qu - q);
    const double old = *qu;
    const double diff = y - old;
    const double beta = alpha * f * abs_td / (std::abs(diff) + iota);
    const double beta_clip = std::min(beta, c);
    const double change = beta_clip * (target_rule ? diff : td);
    // A catastrophe lowers its neighbours and raises none; any other step raises no marked pair.
    const bool keep =
        catastrophe ? change < 0.0 : !(change > 0.0 && marks_[static_cast<size_t>(u)] != 0);
    if (!keep) continue;
    *qu = old + change;  // the paper's expression, bit for bit
    if (observer)
      observer({t.state, t.action, u / num_actions, u % num_actions, f, old, *qu, y, td});
  }
  return n_;
}

void XsqPropagator::propagate(double* table, int32_t num_actions, double alpha, const Transition& t,
                              double y, double td, const PropagationObserver& observer) {
  if (params_.safe) {
    if (t.catastrophe) marks_[static_cast<size_t>(pair_)] = 1;
    finish_step(n_ > 0 ? run_safe(table, num_actions, alpha, t, y, td, observer) : 0, td);
    return;
  }
  const bool target_rule = params_.propagation == Propagation::Target;
  const int32_t moved = t.next_state - t.state;
  size_t n = 0;
  if (n_ > 0) {
    if (observer) {
      n = target_rule ? run<true, true>(table, num_actions, alpha, t, n_, y, td, moved, observer)
                      : run<true, false>(table, num_actions, alpha, t, n_, y, td, moved, observer);
    } else {
      n = target_rule ? run<false, true>(table, num_actions, alpha, t, n_, y, td, moved, observer)
                      : run<false, false>(table, num_actions, alpha, t, n_, y, td, moved, observer);
    }
  }
  finish_step(n, td);
}

size_t XsqPropagator::run_target(double* table, double alpha, double y, double td, int32_t moved) {
  return run<false, true>(table, 0, alpha, Transition{}, n_, y, td, moved, kNoObserver);
}

// ---------------------------------------------------------------------------------------------
// XSQ-Learning

XSQLearning::XSQLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
                         double gamma, EpsilonSchedule epsilon,
                         std::shared_ptr<const Similarity> similarity, const XsqParams& params,
                         NeighbourOptions options)
    : PropagatingAgent(
          static_cast<int32_t>(state_features.rows()), static_cast<int32_t>(action_features.rows()),
          alpha, gamma, epsilon,
          XsqPropagator(state_features, action_features, std::move(similarity), params, options)) {
  // When apply_fixed applies: the target rule without the safe rule, from the step the threshold
  // is fixed.
  if (prop_->params().propagation == Propagation::Target && !prop_->params().safe) {
    fixed_from_ = prop_->threshold().fixed_from();
    fixed_delta_ = prop_->threshold().fixed_delta(fixed_from_);  // 0 when never fixed
  } else {
    fixed_from_ = std::numeric_limits<int64_t>::max();
  }
}

bool XSQLearning::train_tables(Agent& agent, TableLoop& loop) {
  XSQLearning* x = exactly<XSQLearning>(agent);
  if (x == nullptr) return false;
  const ModelTables& w = loop.tables();
  loop.run(*x, [x, &w, &loop](size_t i, int32_t st, int32_t a) {
    // At a fixed threshold inline; the other steps through apply, a direct call.
    if (!x->apply_fixed(static_cast<int32_t>(i), w.reward[i], w.next[i], w.terminal[i] != 0))
      x->apply(loop.transition(i, st, a));
  });
  return true;
}

// The step of most runs (a fixed threshold: constant, or linear at its end; no observer; the
// target rule) takes the short path, everything inlined; the others the general one.
__attribute__((flatten)) void XSQLearning::apply(const Transition& t) {
  if (!apply_fixed(t.state * num_actions() + t.action, t.reward, t.next_state, t.terminated))
    apply_general(t);
}

// Flattened: prepare, propagate and its loop are inlined into the step (they live in this file).
__attribute__((flatten, noinline)) void XSQLearning::apply_general(const Transition& t) {
  const int32_t p = t.state * num_actions() + t.action;
  prop_->prepare(p, steps_, t.catastrophe);
  const double y = target(t);
  double* q = q_.data();
  const double td = y - q[p];
  q[p] += alpha_ * td;  // = QLearning::apply
  prop_->propagate(q, num_actions(), alpha_, t, y, td, observer_);
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"XSQ-Learning",
    /*doc=*/"Q-learning, then pairs with f >= delta_t move toward y, by alpha * f * |td| clipped",
    /*section=*/AlgorithmSection::Paper,
    /*needs_next_action=*/false,
    /*keys=*/xsq_key_specs(),
    /*shared_keys=*/xsq_similarity_keys(),
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      const XsqParams p = XSQLearning::validate(xsq_params_from_config(c.cfg));  // the keys first
      const NeighbourOptions options = xsq_neighbour_options(c);
      return std::make_unique<XSQLearning>(c.env.state_features(), c.env.action_features(), c.alpha,
                                           c.gamma, c.epsilon, c.similarity(), p, options);
    },
    /*train_tables=*/&XSQLearning::train_tables,
})

}  // namespace xsq
