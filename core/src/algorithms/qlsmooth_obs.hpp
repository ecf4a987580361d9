// QL-Smooth Observation (qlsmooth_obs.cpp), for the code that makes one directly (tests,
// benchmarks).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"

namespace xsq {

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

 protected:
  void apply(const Transition& t) override;
  void own_parameters(std::vector<std::pair<std::string, Value>>& out) const override;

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

}  // namespace xsq
