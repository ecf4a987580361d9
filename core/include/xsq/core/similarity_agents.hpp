// The similarity-based agents of docs/algorithms.md: QL-Smooth Observation and Action (paper
// ref. [7]), QSLearning (ref. [8]) and XSQ-Learning (the paper, Section 3.3). Each is implemented
// and registered in its own file under core/src/algorithms/ (algorithm_registry.hpp); the options
// they share (neighbours.*, similarity) are read in core/src/similarity_options.cpp.
//
// Common rules (docs/algorithms.md): y and td are computed once per step from the table as it is
// before the step; every pair is updated at most once per step, and each propagated update reads
// that pair's own value from before the step. Every value a step needs from a similarity function
// (its neighbourhood or its dense row) is obtained before the first Q value is written, so an error
// of the similarity (Error(Numeric) for a NaN, say) leaves the table, the step count and the
// threshold state as they were. When a step has no neighbour the code does exactly what
// QLearning::apply does (q += alpha * (y - q)), so the invariants of docs/algorithms.md hold bit
// for bit.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/threshold.hpp"

namespace xsq {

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

// Options shared by the agents that search neighbourhoods; the members start at the defaults of
// the neighbours.* keys.
struct NeighbourOptions {
  NeighbourMode mode =
      parse_neighbour_mode(key_default_string("neighbours.mode"), "neighbours.mode");
  size_t cache_bytes = cache_mb_to_bytes(key_default_double("neighbours.cache_mb"));
  bool eager = parse_neighbour_build(key_default_string("neighbours.build"));
};

// Reads neighbours.mode, neighbours.cache_mb and neighbours.build (Error naming the key).
NeighbourOptions neighbour_options_from_config(const Config& cfg);
// Appends the neighbours.* values of `o` (Agent::parameters).
void append_parameters(const NeighbourOptions& o, std::vector<std::pair<std::string, Value>>& out);

// Resolves the `similarity` and `similarity.params` keys of `cfg` for `algorithm` through
// `similarities`; errors name the key and keep their code (Error(UnknownName) naming the algorithm
// when `similarities` is empty).
std::shared_ptr<const Similarity> similarity_from_config(const std::string& algorithm,
                                                         const Config& cfg,
                                                         const SimilarityFactory& similarities);

// An agent whose step also changes other pairs; observers see every such change.
class PropagatingAgent : public Agent {
 public:
  using Agent::Agent;
  // Called for every propagated update, after the step's writes (empty: none). Costs nothing when
  // unset.
  void set_observer(PropagationObserver observer) { observer_ = std::move(observer); }

 protected:
  PropagationObserver observer_;
};

// QL-Smooth Observation: the Q-learning update, then Q(u,a) += alpha * beta * (y - Q(u,a)) for
// every state u != s with ||x(u) - x(s)|| <= delta_s (Euclidean, euclidean_distance()). The states
// within delta_s of a state are found through a StateGrid and cached per state (4 bytes a
// neighbour, within the cache budget), or scanned on every step in brute mode.
class QLSmoothObservation final : public PropagatingAgent {
 public:
  QLSmoothObservation(const Matrix& state_features, int32_t num_actions, double alpha, double gamma,
                      EpsilonSchedule epsilon, double beta, double delta_s,
                      NeighbourOptions options = {});
  std::string algorithm() const override;
  // States u != s within delta_s, ascending ids (through the grid, or scanned in brute mode).
  const std::vector<int32_t>& neighbours(int32_t state);
  double beta() const { return beta_; }
  double delta_s() const { return delta_; }
  const NeighbourOptions& neighbour_options() const { return options_; }
  std::vector<std::pair<std::string, Value>> parameters() const override;

 protected:
  void apply(const Transition& t) override;

 private:
  void compute(int32_t state, std::vector<int32_t>& out);
  Matrix xs_;
  double beta_, delta_;
  NeighbourOptions options_;
  std::unique_ptr<StateGrid> grid_;
  std::vector<std::vector<int32_t>> lists_;
  std::vector<uint8_t> built_;
  size_t cached_bytes_ = 0;
  std::vector<int32_t> scratch_, candidates_;
};

// QL-Smooth Action: the Q-learning update, then Q(s,b) += alpha * beta * (y - Q(s,b)) for every
// action b != a with ||m(b) - m(a)|| <= delta_a (Euclidean). The action lists are computed once.
class QLSmoothAction final : public PropagatingAgent {
 public:
  QLSmoothAction(int32_t num_states, const Matrix& action_features, double alpha, double gamma,
                 EpsilonSchedule epsilon, double beta, double delta_a);
  std::string algorithm() const override;
  const std::vector<int32_t>& neighbours(int32_t action) const {
    return lists_[static_cast<size_t>(action)];
  }
  double beta() const { return beta_; }
  double delta_a() const { return delta_; }
  std::vector<std::pair<std::string, Value>> parameters() const override;

 protected:
  void apply(const Transition& t) override;

 private:
  Matrix ms_;
  double beta_, delta_;
  std::vector<std::vector<int32_t>> lists_;
  std::vector<double> dist_;  // |A| x |A| distances
};

// QSLearning: Q(u,b) += alpha * sigma(s,a,u,b) * (y - Q(u,b)) for every pair (sigma(s,a,s,a) = 1,
// so this contains the Q-learning update; pairs with sigma = 0 are unchanged). One dense,
// vectorised pass over the table per step with the row of similarities of (s, a) (SimilarityRows:
// cached per visited pair within the cache budget; a row packed as |S| indices of blocks of |A|
// values when they repeat, as on a grid, the pass then reading alpha * sigma from the agent's
// scaled copy of the blocks; else |S||A| doubles). Both give the same table bit for bit.
class QSLearning final : public PropagatingAgent {
 public:
  QSLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
             double gamma, EpsilonSchedule epsilon, std::shared_ptr<const Similarity> similarity,
             NeighbourOptions options = {});
  std::string algorithm() const override;
  SimilarityRows& rows() { return rows_; }
  const NeighbourOptions& neighbour_options() const { return options_; }
  const Similarity& similarity() const { return *similarity_; }
  const Similarity* similarity_used() const override { return similarity_.get(); }
  std::vector<std::pair<std::string, Value>> parameters() const override;

 protected:
  void apply(const Transition& t) override;

 private:
  NeighbourOptions options_;
  std::shared_ptr<const Similarity> similarity_;
  SimilarityRows rows_;
};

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
  // (`steps` the learning steps taken; visits: the pair's own count).
  void prepare(int32_t pair, int64_t steps);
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
  // visits: the updates of `pair` as a step's own pair so far (0 for the other policies).
  int64_t visits(int32_t pair) const {
    return visits_.empty() ? 0 : visits_[static_cast<size_t>(pair)];
  }
  // Checkpoints (Agent::save_state): the td averages and the visit counts.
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
  XsqParams params_;
  NeighbourOptions options_;
  std::shared_ptr<const Similarity> similarity_;
  ThresholdPolicy threshold_;
  PairNeighbourhoods neighbours_;
  std::vector<int64_t> visits_;  // visits: per pair
  NeighbourList nb_;             // the prepared step's neighbourhood
  int32_t pair_ = -1;
  size_t n_ = 0;  // the prepared list's entries the step may walk (capped)
  size_t last_propagated_ = 0;
  bool prefetch_ = false;  // index mode on a table of at least kPrefetchBytes (run)
};

// XSQ-Learning: the Q-learning update, then XSQ's propagation rule (XsqPropagator).
// Neighbourhoods come from a PairNeighbourhoods built for the lowest threshold the policy can still
// reach when the pair is first visited (ThresholdPolicy::lowest_from).
class XSQLearning final : public PropagatingAgent {
 public:
  XSQLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
              double gamma, EpsilonSchedule epsilon, std::shared_ptr<const Similarity> similarity,
              const XsqParams& params, NeighbourOptions options = {});
  std::string algorithm() const override;
  // Throws Error(OutOfRange) naming the key of a bad clip, iota or threshold parameter.
  static const XsqParams& validate(const XsqParams& params) {
    return XsqPropagator::validate(params);
  }
  const ThresholdPolicy& threshold() const { return prop_.threshold(); }
  PairNeighbourhoods& neighbourhoods() { return prop_.neighbourhoods(); }
  const XsqParams& params() const { return prop_.params(); }
  const NeighbourOptions& neighbour_options() const { return prop_.neighbour_options(); }
  const Similarity& similarity() const { return prop_.similarity(); }
  std::vector<std::pair<std::string, Value>> parameters() const override;
  // Number of neighbours the last step propagated to.
  size_t last_propagated() const { return prop_.last_propagated(); }
  const XsqPropagator& propagator() const { return prop_; }
  void save_state(StateWriter& w) const override;
  void load_state(StateReader& r) override;
  const Similarity* similarity_used() const override { return &prop_.similarity(); }

 protected:
  void apply(const Transition& t) override;
  friend class TrainingAccess;  // train()'s loop steps through apply_fixed, or apply directly

  // The step of a transition from (valid) pair `pair` when the threshold no longer changes
  // (constant, or linear at its end), the rule is `target` and no observer is set, inline (apply()
  // and train()'s loop over tables): returns false, doing nothing, in the other cases.
  bool apply_fixed(int32_t pair, double reward, int32_t next_state, bool terminated) {
    if (steps_ < fixed_from_ || observer_) return false;
    prop_.prepare_fixed(pair, fixed_delta_);
    const double y =
        terminated ? reward : reward + gamma_ * max_value(q_.row(next_state).data(), num_actions());
    double* q = q_.data();
    const double td = y - q[pair];
    q[pair] += alpha_ * td;  // = QLearning::apply
    prop_.propagate_fixed(q, alpha_, y, td, next_state - pair / num_actions());
    return true;
  }

 private:
  void apply_general(const Transition& t);
  XsqPropagator prop_;
  // apply_fixed's condition: the first step from which the threshold is fixed_delta_ for good
  // (INT64_MAX: never, or not the target rule).
  int64_t fixed_from_ = 0;
  double fixed_delta_ = 0.0;
};

}  // namespace xsq
