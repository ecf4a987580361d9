// QSLearning (paper ref. [8]), docs/algorithms.md: Q(u,b) += alpha * sigma(s,a,u,b) * (y - Q(u,b))
// for every pair (u,b) with sigma > 0, the pair (s,a) itself (sigma = 1) included.
#include "qs_learning.hpp"

#include <Eigen/Core>
#include <cstring>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/error.hpp"

namespace xsq {

namespace {
constexpr const char* kName = "qs";

// Clones for AVX2 and the baseline, chosen at load time by an ifunc resolver. Not under
// ThreadSanitizer: the resolver runs during relocation, before TSan's runtime is set up, and its
// instrumented code crashes the process at start (seen: every test program segfaulted).
#if defined(__SANITIZE_THREAD__)
#define XSQ_CLONES_AVX2
#else
#define XSQ_CLONES_AVX2 __attribute__((target_clones("avx2", "default")))
#endif

// q[i] += alpha * sigma[i] * (y - q[i]) for i < n, in that order of operations (Eigen's array
// expression of before, as a plain loop), compiled for AVX2 and for the baseline, the one the
// processor runs chosen at load time. No multiply-add is contracted (the build passes
// -ffp-contract=off: g++'s C++ default contracts whenever the target has FMA, even with
// -std=c++17; neither clone's target has FMA anyway), so every path gives the same values bit for
// bit.
XSQ_CLONES_AVX2 void dense_update(double* __restrict q, const double* __restrict sigma, size_t n,
                                  double alpha, double y) {
  for (size_t i = 0; i < n; ++i) q[i] += alpha * sigma[i] * (y - q[i]);
}

// The same update over a packed row: the pairs of state u take their alpha * sigma from block
// blocks[u] of `scaled` (alpha * sigma, which the expression above evaluates first), so every
// value is the same bit for bit. NA: the number of actions when known at compile time (a multiple
// of 4: the block is updated as 4-wide vectors, GCC's vector extension, lowered to AVX or SSE2 by
// the clone; element-wise the same operations), else 0.
using Double4 = double __attribute__((vector_size(32)));

template <size_t NA>
inline void packed_rows(double* __restrict q, const uint16_t* __restrict blocks,
                        const double* __restrict scaled, size_t states, size_t na, double y) {
  if constexpr (NA > 0) {
    const Double4 y4 = {y, y, y, y};
    for (size_t u = 0; u < states; ++u) {
      const double* a = scaled + size_t{blocks[u]} * NA;
      double* qu = q + u * NA;
      for (size_t b = 0; b < NA; b += 4) {
        Double4 av, qv;
        std::memcpy(&av, a + b, sizeof av);
        std::memcpy(&qv, qu + b, sizeof qv);
        qv += av * (y4 - qv);
        std::memcpy(qu + b, &qv, sizeof qv);
      }
    }
  } else {
    for (size_t u = 0; u < states; ++u) {
      const double* a = scaled + size_t{blocks[u]} * na;
      double* qu = q + u * na;
      for (size_t b = 0; b < na; ++b) qu[b] += a[b] * (y - qu[b]);
    }
  }
}

XSQ_CLONES_AVX2 void packed_update(double* __restrict q, const uint16_t* __restrict blocks,
                                   const double* __restrict scaled, size_t states, size_t na,
                                   double y) {
  switch (na) {  // the common action counts with a fixed inner loop
    case 4:
      packed_rows<4>(q, blocks, scaled, states, na, y);
      break;
    case 8:
      packed_rows<8>(q, blocks, scaled, states, na, y);
      break;
    default:
      packed_rows<0>(q, blocks, scaled, states, na, y);
      break;
  }
}
}  // namespace

std::string QSLearning::algorithm() const {
  return kName;
}

QSLearning::QSLearning(const Matrix& state_features, const Matrix& action_features, double alpha,
                       double gamma, EpsilonSchedule epsilon,
                       std::shared_ptr<const Similarity> similarity, NeighbourOptions options)
    : PropagatingAgent(static_cast<int32_t>(state_features.rows()),
                       static_cast<int32_t>(action_features.rows()), alpha, gamma, epsilon),
      options_(options),
      similarity_(std::move(similarity)),
      rows_(state_features, action_features, similarity_, options.mode, options.cache_bytes) {
  if (options.eager) rows_.build_all();
}

void QSLearning::own_parameters(std::vector<std::pair<std::string, Value>>& p) const {
  append_parameters(options_, p);
}

void QSLearning::apply(const Transition& t) {
  const double y = target(t);
  const int32_t p = t.state * num_actions() + t.action;
  double* q = q_.data();
  const auto n = static_cast<Eigen::Index>(q_.size());
  const double qp = q[p];
  const double td = y - qp;
  if (observer_) {
    const double* sigma = rows_.get(p);  // before any write
    for (Eigen::Index i = 0; i < n; ++i) {
      if (i == p || !(sigma[i] > 0.0)) continue;
      const double old = q[i];
      q[i] += alpha_ * sigma[i] * (y - q[i]);
      observer_({t.state, t.action, static_cast<int32_t>(i) / num_actions(),
                 static_cast<int32_t>(i) % num_actions(), sigma[i], old, q[i], y, td});
    }
  } else {
    // sigma = 0 adds +-0: the pair is unchanged.
    const SimilarityRows::Row row = rows_.row(p);  // before any write
    if (row.blocks != nullptr) {
      packed_update(q, row.blocks, rows_.scaled_blocks(alpha_), static_cast<size_t>(num_states()),
                    static_cast<size_t>(num_actions()), y);
    } else {
      dense_update(q, row.values, static_cast<size_t>(n), alpha_, y);
    }
  }
  q[p] = qp + alpha_ * td;  // the pair itself: exactly the Q-learning update
}

XSQ_REGISTER_ALGORITHM({
    /*name=*/kName,
    /*display_name=*/"QS-Learning",
    /*doc=*/"every pair moves toward y by alpha * sigma(s,a,u,b), a similarity plugin's value",
    /*section=*/AlgorithmSection::Paper,
    /*needs_next_action=*/false,
    /*keys=*/{},
    /*shared_keys=*/
    {"similarity", "similarity.params", "neighbours.mode", "neighbours.cache_mb",
     "neighbours.build"},
    /*factory=*/
    [](const AgentContext& c) -> std::unique_ptr<Agent> {
      const NeighbourOptions options = neighbour_options_from_config(c.cfg);
      return std::make_unique<QSLearning>(c.env.state_features(), c.env.action_features(), c.alpha,
                                          c.gamma, c.epsilon, c.similarity(), options);
    },
})

}  // namespace xsq
