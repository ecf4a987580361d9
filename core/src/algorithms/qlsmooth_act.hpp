// QL-Smooth Action (qlsmooth_act.cpp), for the code that makes one directly (tests, benchmarks).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"

namespace xsq {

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

 protected:
  void apply(const Transition& t) override;
  void own_parameters(std::vector<std::pair<std::string, Value>>& out) const override;

 private:
  Matrix ms_;
  double beta_, delta_;
  std::vector<std::vector<int32_t>> lists_;
  std::vector<double> dist_;  // |A| x |A| distances
};

}  // namespace xsq
