// QSLearning (qs_learning.cpp), for the code that makes one directly (tests, benchmarks).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/neighbourhood.hpp"
#include "xsq/core/propagation.hpp"

namespace xsq {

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

 protected:
  void apply(const Transition& t) override;
  void own_parameters(std::vector<std::pair<std::string, Value>>& out) const override;

 private:
  NeighbourOptions options_;
  std::shared_ptr<const Similarity> similarity_;
  SimilarityRows rows_;
};

}  // namespace xsq
