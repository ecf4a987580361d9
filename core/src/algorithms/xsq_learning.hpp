// XSQ-Learning (xsq_learning.cpp), for the code that makes one directly (tests, benchmarks).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/table_loop.hpp"
#include "xsq/core/threshold.hpp"

namespace xsq {

// XSQ-Learning: the Q-learning update, then XSQ's propagation rule (XsqPropagator).
// Neighbourhoods come from a PairNeighbourhoods built for the lowest threshold the policy can still
// reach when the pair is first visited (ThresholdPolicy::lowest_from).
class XSQLearning final : public PropagatingAgent {
 public:
  XSQLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
              double gamma, EpsilonSchedule epsilon, std::shared_ptr<const Similarity> similarity,
              const XsqParams& params, NeighbourOptions options = {});
  std::string algorithm() const override;
  // The registration's fused loop (AlgorithmSpec::train_tables): apply_fixed inlined in the loop,
  // the other steps through apply (a direct call).
  static bool train_tables(Agent& agent, TableLoop& loop);
  // Throws Error(OutOfRange) naming the key of a bad clip, iota or threshold parameter.
  static const XsqParams& validate(const XsqParams& params) {
    return XsqPropagator::validate(params);
  }
  const ThresholdPolicy& threshold() const { return prop_->threshold(); }
  PairNeighbourhoods& neighbourhoods() { return prop_->neighbourhoods(); }
  const XsqParams& params() const { return prop_->params(); }
  const NeighbourOptions& neighbour_options() const { return prop_->neighbour_options(); }
  const Similarity& similarity() const { return prop_->similarity(); }
  // Number of neighbours the last step propagated to.
  size_t last_propagated() const { return prop_->last_propagated(); }

 protected:
  void apply(const Transition& t) override;

  // The step of a transition from (valid) pair `pair` when the threshold no longer changes
  // (constant, or linear at its end), the rule is `target` and no observer is set, inline (apply()
  // and the fused loop, train_tables): returns false, doing nothing, in the other cases.
  bool apply_fixed(int32_t pair, double reward, int32_t next_state, bool terminated) {
    if (steps_ < fixed_from_ || observer_) return false;
    prop_->prepare_fixed(pair, fixed_delta_);
    const double y =
        terminated ? reward : reward + gamma_ * max_value(q_.row(next_state).data(), num_actions());
    double* q = q_.data();
    const double td = y - q[pair];
    q[pair] += alpha_ * td;  // = QLearning::apply
    prop_->propagate_fixed(q, alpha_, y, td, next_state - pair / num_actions());
    return true;
  }

 private:
  void apply_general(const Transition& t);
  // apply_fixed's condition: the first step from which the threshold is fixed_delta_ for good
  // (INT64_MAX: never, or not the target rule).
  int64_t fixed_from_ = 0;
  double fixed_delta_ = 0.0;
};

}  // namespace xsq
