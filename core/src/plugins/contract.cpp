// The contract check (xsq/core/plugins/contract.hpp): range, identity, symmetry and determinism on
// sampled pairs. A similarity from outside the core (a plugin's or a user callback's, both
// CheckedSimilarity) is checked on its raw values, so that a value out of range is reported as a
// contract violation naming the pairs rather than as Error(Numeric).
#include "xsq/core/plugins/contract.hpp"

#include <cmath>
#include <cstring>
#include <string>

#include "format.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/plugins/checked_similarity.hpp"
#include "xsq/core/rng.hpp"

namespace xsq {

namespace {

using plugins::format_number;
using plugins::format_pair;

struct Sampled {
  int32_t s, a;
  PairView view;
};

std::string pair_id(const Sampled& p) {
  return "(s=" + std::to_string(p.s) + ",a=" + std::to_string(p.a) + ")";
}

}  // namespace

void check_similarity(const Similarity& f, const Matrix& xs, const Matrix& ms,
                      const CheckOptions& options) {
  if (xs.rows() < 1 || ms.rows() < 1)
    fail(ErrorCode::InvalidArgument, "check: the features describe no state or no action");
  if (options.samples < 1)
    fail(ErrorCode::InvalidArgument,
         "check: samples must be >= 1, got " + std::to_string(options.samples));
  if (!(options.tolerance >= 0.0))
    fail(ErrorCode::InvalidArgument, "check: tolerance must be >= 0");

  const auto* checked = dynamic_cast<const plugins::CheckedSimilarity*>(&f);
  const std::string who = checked != nullptr ? checked->label() : "similarity '" + f.name() + "'";
  auto contract = [&](const char* property, int32_t sample, const std::string& what) {
    fail(ErrorCode::PluginContract, who + " breaks the contract (" + property + ") on sample " +
                                        std::to_string(sample) + ": " + what);
  };
  auto eval = [&](const char* call, int32_t sample, const Sampled& p, const Sampled* q, size_t n,
                  double* out) {
    PairView batch[2];
    for (size_t i = 0; i < n; ++i) batch[i] = q[i].view;
    if (checked != nullptr) {
      checked->evaluate_raw(p.view, batch, n, out);
    } else {
      try {
        f.evaluate(p.view, batch, n, out);
      } catch (const Error& e) {
        if (e.code() != ErrorCode::Numeric) throw;
        contract("range", sample, std::string(call) + ": " + e.what());
      }
    }
    for (size_t i = 0; i < n; ++i)
      if (!(out[i] >= 0.0 && out[i] <= 1.0))
        contract("range", sample,
                 "f(" + pair_id(p) + ", " + pair_id(q[i]) + ") = " + format_number(out[i]) +
                     " is not a number in [0, 1]");
  };

  const int64_t ds = xs.cols(), da = ms.cols();
  auto sample_pair = [&](Rng& rng) {
    Sampled p;
    p.s = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(xs.rows())));
    p.a = static_cast<int32_t>(rng.bounded(static_cast<uint64_t>(ms.rows())));
    p.view = PairView{xs.row(p.s).data(), static_cast<size_t>(ds), ms.row(p.a).data(),
                      static_cast<size_t>(da)};
    return p;
  };

  Rng rng(derive_seed(options.seed, 0x636865636b));  // "check"
  const double tol = options.tolerance;
  for (int32_t k = 0; k < options.samples; ++k) {
    const Sampled p = sample_pair(rng);
    const Sampled q = sample_pair(rng);
    const Sampled pq[2] = {p, q}, qp[2] = {q, p};
    double a[2], b[2], c[2], d[2];
    eval("f(p, [p, q])", k, p, pq, 2, a);  // f(p,p), f(p,q)
    eval("f(q, [q, p])", k, q, qp, 2, b);  // f(q,q), f(q,p)
    if (std::fabs(a[0] - 1.0) > tol)
      contract("identity", k,
               "f(p, p) = " + format_number(a[0]) + " for p = " + pair_id(p) + " " +
                   format_pair(p.view) + ", expected 1");
    if (std::fabs(b[0] - 1.0) > tol)
      contract("identity", k,
               "f(p, p) = " + format_number(b[0]) + " for p = " + pair_id(q) + " " +
                   format_pair(q.view) + ", expected 1");
    if (std::fabs(a[1] - b[1]) > tol)
      contract("symmetry", k,
               "f(" + pair_id(p) + ", " + pair_id(q) + ") = " + format_number(a[1]) + " but f(" +
                   pair_id(q) + ", " + pair_id(p) + ") = " + format_number(b[1]));
    eval("f(p, [p, q]) again", k, p, pq, 2, c);
    // Bit for bit is meant: the same call must give the same bits (a NaN or a -0.0 included).
    if (std::memcmp(a, c, sizeof a) != 0)  // NOLINT(bugprone-suspicious-memory-comparison)
      contract("determinism", k,
               "the same call f(" + pair_id(p) + ", [" + pair_id(p) + ", " + pair_id(q) +
                   "]) gave " + format_number(a[0]) + ", " + format_number(a[1]) + " and then " +
                   format_number(c[0]) + ", " + format_number(c[1]));
    // A declared Jaccard bound must hold: f(p, q) = v > 0 implies J(Z(s), Z(u)) >= J(v).
    if (f.has_jaccard_bound() && a[1] > 0.0) {
      const double bound = f.jaccard_bound(a[1]);
      const double j =
          nonzero_jaccard(p.view.state, p.view.state_len, q.view.state, q.view.state_len);
      if (!(j >= bound))
        contract("Jaccard bound", k,
                 "f(" + pair_id(p) + ", " + pair_id(q) + ") = " + format_number(a[1]) +
                     " but the Jaccard index of the states' non-zero features is " +
                     format_number(j) + ", below the declared bound " + format_number(bound));
    }
    eval("f(p, [q, p])", k, p, qp, 2, d);
    if (std::fabs(d[0] - a[1]) > tol || std::fabs(d[1] - a[0]) > tol)
      contract("determinism", k,
               "f(" + pair_id(p) + ", ...) depends on the batch order: [" + pair_id(p) + ", " +
                   pair_id(q) + "] gave " + format_number(a[0]) + ", " + format_number(a[1]) +
                   ", the reversed batch " + format_number(d[1]) + ", " + format_number(d[0]));
  }
}

}  // namespace xsq
