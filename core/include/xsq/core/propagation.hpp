// What the similarity-based agents share (docs/algorithms.md): the options of their neighbourhoods
// and similarity, the observer of propagated updates, XSQ's propagation rule (XsqPropagator: XSQ-
// Learning's, and the xsq_* variants' of the other one-step TD rules) and their base class,
// PropagatingAgent, which holds the propagator's plumbing once. Each algorithm's class and its code
// live in its own file under core/src/algorithms/ (algorithm_registry.hpp); the options are read in
// core/src/similarity_options.cpp, the propagator's code is in algorithms/xsq_learning.cpp.
//
// Common rules (docs/algorithms.md): y and td are computed once per step from the table as it is
// before the step; every pair is updated at most once per step, and each propagated update reads
// that pair's own value from before the step. Every value a step needs from a similarity function
// (its neighbourhood or its dense row) is obtained before the first Q value is written, so an error
// of the similarity (Error(Numeric) for a NaN, say) leaves the table, the step count and the
// threshold state as they were. When a step has no neighbour the code does exactly what Q-learning
// does (q += alpha * (y - q)), so the invariants of docs/algorithms.md hold bit for bit.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/threshold.hpp"

namespace xsq {

struct AgentContext;  // algorithm_registry.hpp

// One propagated update (a pair other than (s, a) changed by a step), for tests and diagnostics.
struct PropagationEvent {
  int32_t state;             // s of the step
  int32_t action;            // a of the step
  int32_t neighbour_state;   // u
  int32_t neighbour_action;  // b
  // XSQ: f(s,a,u,b); QS: sigma(s,a,u,b); QL-Smooth: the distance ||x(u)-x(s)|| or ||m(b)-m(a)||.
  double weight;
  double old_q;  // Q(u,b) before the step
  double new_q;  // Q(u,b) after it
  double y;      // the step's target
  double td;     // the step's TD error y - Q(s,a)
};
using PropagationObserver = std::function<void(const PropagationEvent&)>;

// neighbours.build: "lazy" (false) or "eager" (true); Error(InvalidArgument) naming the key.
bool parse_neighbour_build(const std::string& text);
// neighbours.cache_mb in bytes.
size_t cache_mb_to_bytes(double mb);

// The defaults of the neighbours.lsh.* keys.
LshParams lsh_params_defaults();

// Options shared by the agents that search neighbourhoods; the members start at the defaults of
// the neighbours.* keys.
struct NeighbourOptions {
  NeighbourMode mode =
      parse_neighbour_mode(key_default_string("neighbours.mode"), "neighbours.mode");
  size_t cache_bytes = cache_mb_to_bytes(key_default_double("neighbours.cache_mb"));
  bool eager = parse_neighbour_build(key_default_string("neighbours.build"));
  // XSQ's propagation only (PairNeighbourhoods): neighbours.index and the environment's lattice.
  NeighbourIndex index =
      parse_neighbour_index(key_default_string("neighbours.index"), "neighbours.index");
  std::shared_ptr<const Lattice> lattice;
  // neighbours.lsh.* (read with neighbours.index; used when it is lsh).
  LshParams lsh = lsh_params_defaults();
};

// Reads neighbours.mode, neighbours.cache_mb and neighbours.build (Error naming the key).
NeighbourOptions neighbour_options_from_config(const Config& cfg);
// neighbour_options_from_config, with neighbours.index and the lattice of the context's
// environment (XSQ's propagation).
NeighbourOptions xsq_neighbour_options(const AgentContext& c);
// Appends the neighbours.* values of `o` (Agent::parameters).
void append_parameters(const NeighbourOptions& o, std::vector<std::pair<std::string, Value>>& out);
// Appends the neighbours.lsh.* values of `p` (XSQ's parameters).
void append_lsh_parameters(const LshParams& p, std::vector<std::pair<std::string, Value>>& out);

// Resolves the `similarity` and `similarity.params` keys of `cfg` for `algorithm` through
// `similarities`; errors name the key and keep their code (Error(UnknownName) naming the algorithm
// when `similarities` is empty).
std::shared_ptr<const Similarity> similarity_from_config(const std::string& algorithm,
                                                         const Config& cfg,
                                                         const SimilarityFactory& similarities);

enum class Propagation { Target, Td };
// Parses "target" / "td"; Error(InvalidArgument) naming `key` and the choices.
Propagation parse_propagation(const std::string& text, const std::string& key);
// The values of xsq.propagation.
const std::vector<std::pair<std::string, Propagation>>& propagation_choices();

// The members start at the defaults of the xsq.* keys.
struct XsqParams {
  double clip = key_default_double("xsq.clip");  // c (sim_clip_value), in [0, 1]
  double iota = key_default_double("xsq.iota");  // > 0
  Propagation propagation =
      parse_propagation(key_default_string("xsq.propagation"), "xsq.propagation");
  // The safe rule (docs/algorithms.md, "The safe propagation rule"); off: the paper's.
  bool safe = key_default_bool("xsq.propagation.safe");
  // xsq.propagation.safe_reach: "lowest" (true: a catastrophe walks every neighbour with f >=
  // threshold().lowest()) or "schedule" (false: the step's own delta_t, as any step).
  bool safe_lowest = key_default_string("xsq.propagation.safe_reach") == "lowest";
  ThresholdParams threshold;
};

// Reads the xsq.* keys of `cfg` (the threshold keys through threshold_params_from_config).
XsqParams xsq_params_from_config(const Config& cfg);

// XSQ's propagation rule, the component shared by XSQ-Learning and the xsq_* variants of the other
// one-step TD rules (xsq_sarsa, xsq_expected_sarsa, xsq_double_q): after the base's own update of
// (s,a) with its target y and td = y - Q(s,a), for every pair (u,b) != (s,a) with
// f(s,a,u,b) >= delta (knn: the first k of them):
//   beta      = alpha * f * |td| / (|y - Q(u,b)| + iota)
//   beta_clip = min(beta, c)
//   Q(u,b)   += beta_clip * (y - Q(u,b))        (propagation = target, the default)
//   Q(u,b)   += beta_clip * td                  (propagation = td, the other reading of the paper)
// With the safe rule (params().safe, docs/algorithms.md) a pair is marked once a step of its own
// was a catastrophe (Transition::catastrophe); a propagated change that would raise a marked pair
// is not made, and a catastrophe step makes only the changes that lower a value, walking every
// neighbour with f >= threshold().lowest() (not delta_t) unless safe_reach is "schedule".
// A step calls prepare() before its first write (every similarity of the step is then known),
// then the base's update, then propagate() with the table the base updated.
class XsqPropagator {
 public:
  // Q-tables of this many bytes and more (out of the caches) take the prefetching walk (run).
  static constexpr size_t kPrefetchBytes = size_t{4} << 20;
  XsqPropagator(const Matrix& state_features, const Matrix& action_features,
                std::shared_ptr<const Similarity> similarity, const XsqParams& params,
                NeighbourOptions options);
  // Throws Error(OutOfRange) naming the key of a bad clip, iota or threshold parameter.
  static const XsqParams& validate(const XsqParams& params);
  // Reads and validates the xsq.* and neighbours.* keys and the similarity of `c`.
  static XsqPropagator from_context(const AgentContext& c);

  // Before the step's first write: the neighbourhood of `pair` and the threshold of the step
  // (`steps` the learning steps taken; visits: the pair's own count). `catastrophe`: the step's
  // transition is one (only the safe rule reads it: the walk at threshold().lowest()).
  void prepare(int32_t pair, int64_t steps, bool catastrophe = false);
  // prepare() at a threshold that no longer changes, delta = threshold().fixed_delta(steps) > 0
  // (inline: XSQ-Learning's step at a fixed threshold). `pair` must be in range.
  void prepare_fixed(int32_t pair, double delta) {
    nb_ = neighbours_.get_valid(pair, delta, delta);
    set_walk(pair, delta, nb_.size);
  }
  // After the base's update of the prepared pair: moves the neighbours in `table` (row-major,
  // `num_actions` columns; their values from before the step) toward y, tells `observer` (when
  // set) of each change, and absorbs |td| into the threshold policy and the pair's visit count.
  void propagate(double* table, int32_t num_actions, double alpha, const Transition& t, double y,
                 double td, const PropagationObserver& observer);
  // propagate() with the target rule (params().propagation) and no observer, after
  // prepare_fixed(): a fixed threshold (constant, or linear at its end) absorbs no |td| and keeps
  // no visit counts, so nothing is left to do after the walk. `moved` is the step's next state
  // minus its state (the prefetches of run()).
  void propagate_fixed(double* table, double alpha, double y, double td, int32_t moved) {
    last_propagated_ = n_ > 0 ? run_target(table, alpha, y, td, moved) : 0;
  }

  const ThresholdPolicy& threshold() const { return threshold_; }
  PairNeighbourhoods& neighbourhoods() { return neighbours_; }
  const PairNeighbourhoods& neighbourhoods() const { return neighbours_; }
  const XsqParams& params() const { return params_; }
  const NeighbourOptions& neighbour_options() const { return options_; }
  const Similarity& similarity() const { return *similarity_; }
  // Appends the values of the xsq.* and neighbours.* keys (Agent::parameters).
  void append_parameters(std::vector<std::pair<std::string, Value>>& out) const;
  // Number of neighbours the last step propagated to, and their pair ids.
  size_t last_propagated() const { return last_propagated_; }
  // True when the walk prefetches (index mode, a Q-table of at least kPrefetchBytes: run()).
  bool prefetching() const { return prefetch_; }
  int32_t propagated_pair(size_t i) const { return nb_.id(i); }
  // The safe rule: whether a step of `pair` itself was a catastrophe (false without the rule).
  bool marked(int32_t pair) const {
    return !marks_.empty() && marks_[static_cast<size_t>(pair)] != 0;
  }
  // visits: the updates of `pair` as a step's own pair so far (0 for the other policies).
  int64_t visits(int32_t pair) const {
    return visits_.empty() ? 0 : visits_[static_cast<size_t>(pair)];
  }
  // Checkpoints (Agent::save_state): the td averages, the visit counts and (safe rule) the marks.
  void save_state(StateWriter& w) const;
  void load_state(StateReader& r);

 private:
  // The prepared walk: the pair and the number of entries with f >= delta among the n, a
  // prefix (the list is sorted by descending similarity). Usually none (delta above the first
  // similarity, e.g. 1.0 at the end of the default schedule) or all of them (a list built at this
  // step's threshold): one comparison; else a binary search.
  void set_walk(int32_t pair, double delta, size_t n) {
    if (n > 0 && !(nb_.sims[0] >= delta))
      n = 0;
    else if (n > 0 && !(nb_.sims[n - 1] >= delta))
      n = count_walk(n, delta);
    pair_ = pair;
    n_ = n;
  }
  size_t count_walk(size_t n, double delta) const;
  // After the walk: the entries updated, |td| to the policy, the pair's visit count.
  void finish_step(size_t propagated, double td) {
    last_propagated_ = propagated;
    threshold_.observe(std::abs(td));
    if (!visits_.empty()) ++visits_[static_cast<size_t>(pair_)];
  }
  // run<false, true> over the prepared walk (n_ > 0).
  size_t run_target(double* table, double alpha, double y, double td, int32_t moved);
  // Updates the prepared list's first n entries (f >= the step's threshold); returns n. On a large
  // table (prefetch_) the walk also prefetches, for each entry, the cache header of that pair (the
  // states of a step's neighbours are where the next steps mostly go, and the header is the first,
  // dependent, load of their steps) and the table cell `moved` states further (the cells the next
  // step's walk touches when neighbourhoods are the same shifted, as on a grid); wrong guesses
  // cost only the prefetch.
  template <bool kObserve, bool kTarget>
  size_t run(double* table, int32_t num_actions, double alpha, const Transition& t, size_t n,
             double y, double td, int32_t moved, const PropagationObserver& observer);
  // The safe rule's walk (scalar): returns the number of changes made.
  size_t run_safe(double* table, int32_t num_actions, double alpha, const Transition& t, double y,
                  double td, const PropagationObserver& observer);
  XsqParams params_;
  NeighbourOptions options_;
  std::shared_ptr<const Similarity> similarity_;
  ThresholdPolicy threshold_;
  PairNeighbourhoods neighbours_;
  std::vector<int64_t> visits_;  // visits: per pair
  std::vector<uint8_t>
      marks_;         // the safe rule: per pair, 1 once a step of its own was a catastrophe
  NeighbourList nb_;  // the prepared step's neighbourhood
  int32_t pair_ = -1;
  size_t n_ = 0;  // the prepared list's entries the step may walk (capped)
  size_t last_propagated_ = 0;
  bool prefetch_ = false;  // index mode on a table of at least kPrefetchBytes (run)
};

// The keys an xsq_* variant reads besides the common ones: XSQ-Learning's (xsq.*, declared with
// it) and the similarity and neighbours.* keys.
const std::vector<std::string>& xsq_propagation_keys();

// An agent whose step also changes other pairs; observers see every such change. An algorithm that
// applies XSQ's propagation rule after its own update (xsq, the xsq_* variants) gives its
// propagator to this base, which then reports the propagator's keys (parameters), saves and
// restores its state after the algorithm's own (save_state) and names its similarity.
class PropagatingAgent : public Agent {
 public:
  PropagatingAgent(int32_t num_states, int32_t num_actions, double alpha, double gamma,
                   EpsilonSchedule epsilon, std::optional<XsqPropagator> propagator = std::nullopt);
  // Called for every propagated update, after the step's writes (empty: none). Costs nothing when
  // unset.
  void set_observer(PropagationObserver observer) { observer_ = std::move(observer); }
  // XSQ's propagation rule of the agent; null for the algorithms without it.
  const XsqPropagator* propagator() const { return prop_ ? &*prop_ : nullptr; }
  // Agent's values, the algorithm's own (own_parameters), then the propagator's keys.
  std::vector<std::pair<std::string, Value>> parameters() const final;
  // Agent's state, the algorithm's own (save_own_state), then the propagator's: the td averages
  // and the visit counts (checkpoint.hpp).
  void save_state(StateWriter& w) const final;
  void load_state(StateReader& r) final;
  // The propagator's similarity, or nullptr.
  const Similarity* similarity_used() const override {
    return prop_ ? &prop_->similarity() : nullptr;
  }

 protected:
  // The values of the algorithm's own keys (Agent::parameters), appended after Agent's.
  virtual void own_parameters(std::vector<std::pair<std::string, Value>>& /*out*/) const {}
  // What a future step reads besides the step count, the Q-table and the propagator's state.
  virtual void save_own_state(StateWriter& /*w*/) const {}
  virtual void load_own_state(StateReader& /*r*/) {}
  PropagationObserver observer_;
  std::optional<XsqPropagator> prop_;
};

}  // namespace xsq
