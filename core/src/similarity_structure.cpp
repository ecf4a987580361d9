// similarity_structure (similarity_structure.hpp, docs/similarity.md "Similarity structure").
#include "xsq/core/similarity_structure.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/core/value_iteration.hpp"

namespace xsq {

SimilarityStructure similarity_structure(const Environment& env, const Similarity& similarity,
                                         double threshold, double gamma) {
  const FiniteModel* model = env.model();
  if (model == nullptr)
    fail(ErrorCode::InvalidArgument,
         "similarity structure: the environment has no exact model (Q* is needed)");
  if (!(threshold > 0.0 && threshold <= 1.0))
    fail(ErrorCode::OutOfRange,
         "similarity structure: threshold " + std::to_string(threshold) + " is outside (0, 1]");
  if (!(gamma >= 0.0 && gamma < 1.0))
    fail(ErrorCode::OutOfRange,
         "similarity structure: gamma " + std::to_string(gamma) + " is outside [0, 1)");
  const Solution sol = solve(env, gamma);
  const int32_t ns = env.num_states(), na = env.num_actions();
  const Matrix& xs = env.state_features();
  const Matrix& ms = env.action_features();
  std::vector<int32_t> live;  // non-terminal states
  for (int32_t s = 0; s < ns; ++s)
    if (!model->is_terminal(s)) live.push_back(s);
  SimilarityStructure out;
  out.threshold = threshold;
  if (live.empty()) return out;
  double lo = sol.q(live[0], 0), hi = lo;
  for (const int32_t s : live)
    for (int32_t a = 0; a < na; ++a) {
      lo = std::min(lo, sol.q(s, a));
      hi = std::max(hi, sol.q(s, a));
    }
  out.value_range = hi - lo;
  // The pairs, state-major, and their views.
  std::vector<PairView> views;
  std::vector<double> q;
  for (const int32_t s : live)
    for (int32_t a = 0; a < na; ++a) {
      views.push_back({xs.row(s).data(), static_cast<size_t>(xs.cols()), ms.row(a).data(),
                       static_cast<size_t>(ms.cols())});
      q.push_back(sol.q(s, a));
    }
  const size_t n = views.size(), nl = live.size();
  const auto una = static_cast<size_t>(na);
  out.pairs = static_cast<int64_t>(n);
  // Optimal action sets, per live state.
  const double tol = 1e-9 * out.value_range;
  std::vector<uint8_t> optimal(n, 0);
  for (size_t i = 0; i < nl; ++i) {
    double best = q[i * una];
    for (size_t a = 1; a < una; ++a) best = std::max(best, q[i * una + a]);
    for (size_t a = 0; a < una; ++a) optimal[i * una + a] = q[i * una + a] >= best - tol ? 1 : 0;
  }
  // f(p, .) for every p: the value sums, the neighbour counts and, for the same action in another
  // state, the state pairs' largest similarity.
  std::vector<double> row(n);
  std::vector<double> state_sim(nl, 0.0);  // of the current p's state to every state
  int64_t agree = 0;
  double weight = 0.0, weighted_gap = 0.0;
  int64_t total_neighbours = 0;
  out.min_neighbours = static_cast<int64_t>(n);
  for (size_t p = 0; p < n; ++p) {
    similarity.evaluate(views[p], views.data(), n, row.data());
    int64_t k = 0;
    for (size_t r = 0; r < n; ++r) {
      if (r == p || !(row[r] >= threshold)) continue;
      ++k;
      weight += row[r];
      weighted_gap += row[r] * std::abs(q[p] - q[r]);
      if (r % una == p % una) state_sim[r / una] = std::max(state_sim[r / una], row[r]);
    }
    total_neighbours += k;
    out.min_neighbours = std::min(out.min_neighbours, k);
    out.max_neighbours = std::max(out.max_neighbours, k);
    if (k == 0) ++out.isolated_pairs;
    if (p % una + 1 < una) continue;
    // The last action of state i = p / una: its similar states, then the next state's row.
    const size_t i = p / una;
    for (size_t j = 0; j < nl; ++j) {
      if (j == i || !(state_sim[j] >= threshold)) continue;
      ++out.similar_states;
      bool shared = false;
      for (size_t a = 0; a < una && !shared; ++a)
        shared = optimal[i * una + a] != 0 && optimal[j * una + a] != 0;
      if (shared) ++agree;
    }
    std::fill(state_sim.begin(), state_sim.end(), 0.0);
  }
  out.similar_pairs = total_neighbours;
  out.mean_neighbours = static_cast<double>(total_neighbours) / static_cast<double>(n);
  if (total_neighbours > 0)
    out.value_gap = out.value_range > 0.0 ? weighted_gap / (out.value_range * weight) : 0.0;
  if (out.similar_states > 0)
    out.action_agreement = static_cast<double>(agree) / static_cast<double>(out.similar_states);
  return out;
}

}  // namespace xsq
