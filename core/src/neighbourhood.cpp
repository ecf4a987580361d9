#include "xsq/core/neighbourhood.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <numeric>
#include <sstream>
#include <utility>

#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/rng.hpp"

namespace xsq {

const std::vector<std::pair<std::string, NeighbourMode>>& neighbour_modes() {
  static const std::vector<std::pair<std::string, NeighbourMode>> table = {
      {"index", NeighbourMode::Index}, {"brute", NeighbourMode::Brute}};
  return table;
}

NeighbourMode parse_neighbour_mode(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, neighbour_modes());
}

const std::vector<std::pair<std::string, NeighbourIndex>>& neighbour_indexes() {
  static const std::vector<std::pair<std::string, NeighbourIndex>> table = {
      {"exact", NeighbourIndex::Exact},
      {"auto", NeighbourIndex::Auto},
      {"stencil", NeighbourIndex::Stencil},
      {"lsh", NeighbourIndex::Lsh}};
  return table;
}

NeighbourIndex parse_neighbour_index(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, neighbour_indexes());
}

double euclidean_distance(const double* a, const double* b, size_t n) {
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double d = a[i] - b[i];
    sum += d * d;
  }
  return std::sqrt(sum);
}

double nonzero_jaccard(const double* a, size_t na, const double* b, size_t nb) {
  size_t inter = 0, uni = 0;
  const size_t n = std::max(na, nb);
  for (size_t i = 0; i < n; ++i) {
    const bool in_a = i < na && a[i] != 0.0;
    const bool in_b = i < nb && b[i] != 0.0;
    inter += static_cast<size_t>(in_a && in_b);
    uni += static_cast<size_t>(in_a || in_b);
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

void check_similarity_values(const Similarity& f, int32_t pair, const int32_t* others,
                             const double* values, size_t n, int32_t num_actions) {
  for (size_t i = 0; i < n; ++i) {
    const double v = values[i];
    if (v >= 0.0 && v <= 1.0) continue;
    const int32_t q = others != nullptr ? others[i] : static_cast<int32_t>(i);
    std::ostringstream os;
    os.precision(17);
    os << "similarity '" << f.name() << "' returned " << v << " (not in [0, 1]) for pairs (state "
       << pair / num_actions << ", action " << pair % num_actions << ") and (state "
       << q / num_actions << ", action " << q % num_actions << ")";
    fail(ErrorCode::Numeric, os.str());
  }
}

// ---------------------------------------------------------------------------------------------
// StateGrid

namespace {
constexpr int kMaxDims = 3;
constexpr int kBitsPerDim = 20;
constexpr int64_t kMaxCells = (int64_t{1} << kBitsPerDim) - 1;
constexpr double kRelativeSlack = 1e-9;

// The squared Euclidean distance of two rows of d features, summed left to right: every radius
// check of the grid and of the LSH index (the same arithmetic, so the same pairs).
inline double squared_distance(const double* p, const double* q, size_t d) {
  double sum = 0.0;
  for (size_t c = 0; c < d; ++c) {
    const double diff = p[c] - q[c];
    sum += diff * diff;
  }
  return sum;
}
}  // namespace

StateGrid::StateGrid(const Matrix& features, double cell)
    : StateGrid(std::make_shared<const Matrix>(features), cell) {}

StateGrid::StateGrid(std::shared_ptr<const Matrix> shared, double cell, double rows_per_cell)
    : x_(std::move(shared)) {
  if (x_ == nullptr) fail(ErrorCode::InvalidArgument, "StateGrid: the features are null");
  const Matrix& features = *x_;
  const Eigen::Index n = features.rows(), d = features.cols();
  double max_abs = 0.0;
  std::vector<std::pair<double, int>> extents;
  for (Eigen::Index j = 0; j < d; ++j) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = features(i, j);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      max_abs = std::max(max_abs, std::abs(v));
    }
    if (n > 0 && hi > lo) extents.push_back({hi - lo, static_cast<int>(j)});
  }
  abs_eps_ = 1e-12 * std::max(1.0, max_abs);
  // The coordinates of largest extent (ties: lower column), at most three.
  std::stable_sort(extents.begin(), extents.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  if (extents.size() > static_cast<size_t>(kMaxDims)) extents.resize(kMaxDims);
  if (std::isfinite(cell) && cell > 0.0 && !extents.empty()) {
    cell_ = std::max(cell, extents.front().first / static_cast<double>(kMaxCells - 1));
    if (rows_per_cell > 0.0 && n > 0) {  // at most about n / rows_per_cell cells in the box
      double volume = 1.0;
      for (const auto& e : extents) volume *= e.first;
      const double side = std::pow(volume * rows_per_cell / static_cast<double>(n),
                                   1.0 / static_cast<double>(extents.size()));
      if (std::isfinite(side)) cell_ = std::max(cell_, side);
    }
    for (const auto& e : extents) {
      dims_.push_back(e.second);
      origin_.push_back(features.col(e.second).minCoeff());
      ncells_.push_back(std::min<int64_t>(static_cast<int64_t>(e.first / cell_) + 1, kMaxCells));
    }
  }
  // Sort rows by cell key (then id) and record the non-empty cells.
  const size_t m = dims_.size();
  const auto cell_of = [&](Eigen::Index i, int64_t* c) {
    for (size_t k = 0; k < m; ++k) {
      const auto v = static_cast<int64_t>(std::floor((features(i, dims_[k]) - origin_[k]) / cell_));
      c[k] = std::min(std::max<int64_t>(v, 0), ncells_[k] - 1);
    }
  };
  order_.resize(static_cast<size_t>(n));
  // Counting sorts when their arrays stay small: one over the dense cell index c0 + n0 (c1 + n1 c2)
  // (which orders cells as their keys do) when the box has few cells, else one per coordinate
  // (c0, then c1, then c2: stable, so the last decides first). Rows enter in id order, so ties stay
  // by id: the order of the key sort below, without a key per row.
  const double limit = 2.0 * static_cast<double>(n) + 1024.0;
  double dense = 1.0;
  bool radix = true;
  for (size_t k = 0; k < m; ++k) {
    dense *= static_cast<double>(ncells_[k]);
    radix = radix && static_cast<double>(ncells_[k]) <= limit;
  }
  if (radix) {
    const bool one = dense <= limit;
    const size_t passes = one ? std::min<size_t>(m, 1) : m;
    const auto digit = [&](int32_t i, size_t pass) {
      int64_t c[kMaxDims] = {0, 0, 0};
      cell_of(i, c);
      if (!one) return static_cast<size_t>(c[pass]);
      int64_t index = 0;
      for (size_t k = m; k-- > 0;) index = index * ncells_[k] + c[k];
      return static_cast<size_t>(index);
    };
    std::vector<int32_t> from;
    std::vector<uint32_t> start;
    if (passes == 0) std::iota(order_.begin(), order_.end(), 0);
    for (size_t pass = 0; pass < passes; ++pass) {
      if (pass > 0) from.swap(order_), order_.resize(static_cast<size_t>(n));
      // pass 0 reads the rows in id order, the next ones the previous pass's order
      const auto row = [&](size_t j) { return pass == 0 ? static_cast<int32_t>(j) : from[j]; };
      start.assign((one ? static_cast<size_t>(dense) : static_cast<size_t>(ncells_[pass])) + 1, 0);
      for (size_t j = 0; j < order_.size(); ++j) ++start[digit(row(j), pass) + 1];
      for (size_t j = 1; j < start.size(); ++j) start[j] += start[j - 1];
      for (size_t j = 0; j < order_.size(); ++j) {
        const int32_t i = row(j);
        order_[start[digit(i, pass)]++] = i;
      }
    }
    // The non-empty cells (counted first so that the arrays are allocated once): from the counts
    // (start[j] is now the end of cell j) after the dense pass, else from the rows' keys.
    if (one && passes == 1) {
      size_t occupied = 0;
      for (size_t j = 0; j + 1 < start.size(); ++j) occupied += start[j] != (j ? start[j - 1] : 0);
      keys_.reserve(occupied);
      begin_.reserve(occupied + 1);
      for (size_t j = 0; j + 1 < start.size(); ++j) {
        const uint32_t first = j ? start[j - 1] : 0;
        if (start[j] == first) continue;
        int64_t c[kMaxDims] = {0, 0, 0};
        size_t rest = j;
        for (size_t k = 0; k < m; ++k) {
          c[k] = static_cast<int64_t>(rest % static_cast<size_t>(ncells_[k]));
          rest /= static_cast<size_t>(ncells_[k]);
        }
        keys_.push_back(key_of(c));
        begin_.push_back(first);
      }
    } else {
      const auto key_at = [&](size_t i) {
        int64_t c[kMaxDims] = {0, 0, 0};
        cell_of(order_[i], c);
        return key_of(c);
      };
      size_t occupied = 0;
      uint64_t last = 0;
      for (size_t i = 0; i < order_.size(); ++i) {
        const uint64_t key = key_at(i);
        occupied += i == 0 || key != last;
        last = key;
      }
      keys_.reserve(occupied);
      begin_.reserve(occupied + 1);
      for (size_t i = 0; i < order_.size(); ++i) {
        const uint64_t key = key_at(i);
        if (keys_.empty() || keys_.back() != key) {
          keys_.push_back(key);
          begin_.push_back(static_cast<uint32_t>(i));
        }
      }
    }
  } else {
    std::vector<uint64_t> row_key(static_cast<size_t>(n), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      int64_t c[kMaxDims] = {0, 0, 0};
      cell_of(i, c);
      row_key[static_cast<size_t>(i)] = key_of(c);
    }
    std::iota(order_.begin(), order_.end(), 0);
    std::stable_sort(order_.begin(), order_.end(), [&](int32_t a, int32_t b) {
      return row_key[static_cast<size_t>(a)] < row_key[static_cast<size_t>(b)];
    });
    for (size_t i = 0; i < order_.size(); ++i) {
      const uint64_t k = row_key[static_cast<size_t>(order_[i])];
      if (keys_.empty() || keys_.back() != k) {
        keys_.push_back(k);
        begin_.push_back(static_cast<uint32_t>(i));
      }
    }
  }
  begin_.push_back(static_cast<uint32_t>(order_.size()));
}

uint64_t StateGrid::key_of(const int64_t* c) const {
  uint64_t key = 0;
  for (size_t k = 0; k < dims_.size(); ++k)
    key |= static_cast<uint64_t>(c[k]) << (static_cast<unsigned>(k) * (kBitsPerDim + 1));
  return key;
}

void StateGrid::query(int32_t row, double radius, std::vector<int32_t>& out) const {
  const Matrix& x = *x_;
  const auto n = static_cast<int32_t>(x.rows());
  const auto d = static_cast<size_t>(x.cols());
  if (!std::isfinite(radius)) {
    for (int32_t u = 0; u < n; ++u) out.push_back(u);
    return;
  }
  const double r = std::max(radius, 0.0) * (1.0 + kRelativeSlack) + abs_eps_;
  const double r2 = r * r;
  const double* p = x.row(row).data();
  const auto within = [&](int32_t u) { return squared_distance(p, x.row(u).data(), d) <= r2; };
  int64_t lo[kMaxDims] = {0, 0, 0}, hi[kMaxDims] = {0, 0, 0};
  double cells = 1.0;
  for (size_t k = 0; k < dims_.size(); ++k) {
    const double v = x(row, dims_[k]) - origin_[k];
    const double a = std::floor((v - r) / cell_), b = std::floor((v + r) / cell_);
    lo[k] = a < 0.0 ? 0 : static_cast<int64_t>(std::min(a, static_cast<double>(ncells_[k] - 1)));
    hi[k] = b < 0.0 ? 0 : static_cast<int64_t>(std::min(b, static_cast<double>(ncells_[k] - 1)));
    cells *= static_cast<double>(hi[k] - lo[k] + 1);
  }
  if (cells > static_cast<double>(keys_.size())) {  // the box covers more cells than are occupied
    for (int32_t u = 0; u < n; ++u)
      if (within(u)) out.push_back(u);
    return;
  }
  int64_t c[kMaxDims] = {lo[0], lo[1], lo[2]};
  const size_t m = dims_.size();
  while (true) {
    const uint64_t key = key_of(c);
    const auto it = std::lower_bound(keys_.begin(), keys_.end(), key);
    if (it != keys_.end() && *it == key) {
      const auto i = static_cast<size_t>(it - keys_.begin());
      for (uint32_t j = begin_[i]; j < begin_[i + 1]; ++j)
        if (within(order_[j])) out.push_back(order_[j]);
    }
    size_t k = 0;  // odometer over the box
    while (k < m && c[k] == hi[k]) {
      c[k] = lo[k];
      ++k;
    }
    if (k >= m) break;
    ++c[k];
  }
}

size_t StateGrid::memory_bytes() const {
  return static_cast<size_t>(x_->size()) * sizeof(double) + index_bytes();
}

size_t StateGrid::index_bytes() const {
  return keys_.capacity() * sizeof(uint64_t) + begin_.capacity() * sizeof(uint32_t) +
         order_.capacity() * sizeof(int32_t);
}

// ---------------------------------------------------------------------------------------------
// StateLsh

const std::vector<std::pair<std::string, LshFamily>>& lsh_families() {
  static const std::vector<std::pair<std::string, LshFamily>> v = {
      {"auto", LshFamily::Auto},
      {"projection", LshFamily::Projection},
      {"minhash", LshFamily::MinHash}};
  return v;
}

LshFamily parse_lsh_family(const std::string& text, const std::string& key) {
  return parse_choice(key_choice_what(key), text, lsh_families());
}

int minhash_rows(int tables, double jaccard) {
  if (!(jaccard > 0.0 && jaccard <= 1.0) || tables < 1) return 1;
  int rows = 1;
  double power = jaccard;  // J^r, by multiplication (no libm call: the same on every platform)
  for (int r = 1; r <= 16; ++r, power *= jaccard) {
    double miss = 1.0;  // (1 - J^r)^L
    for (int t = 0; t < tables; ++t) miss *= 1.0 - power;
    if (1.0 - miss >= 0.995) rows = r;
  }
  return rows;
}

namespace {
constexpr size_t kMaxPairs = size_t{1} << 30;

// SplitMix64's output function (a bijection of 64-bit values): MinHash's hash of a column.
inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// An approximately standard normal draw from arithmetic only (Irwin-Hall: the sum of 12 uniforms,
// minus 6), so that the projections are the same on every platform (no libm call).
double normal_draw(Rng& rng) {
  double sum = 0.0;
  for (int i = 0; i < 12; ++i) sum += rng.uniform();
  return sum - 6.0;
}
}  // namespace

void StateLsh::size_tables(const LshParams& params) {
  n_ = static_cast<size_t>(x_->rows());
  tables_ = static_cast<size_t>(params.tables);
  if (n_ >= (size_t{1} << 31) || static_cast<double>(n_) * static_cast<double>(tables_) > 1e10)
    fail(ErrorCode::OutOfRange, "StateLsh: too many rows for the tables");
}

StateLsh::StateLsh(std::shared_ptr<const Matrix> features, double radius, const LshParams& params)
    : x_(std::move(features)), join_(params.join) {
  if (x_ == nullptr) fail(ErrorCode::InvalidArgument, "StateLsh: the features are null");
  if (!(std::isfinite(radius) && radius > 0.0))
    fail(ErrorCode::InvalidArgument, "StateLsh: the radius must be finite and > 0");
  const double w = params.width * radius;
  if (params.tables < 1 || params.projections < 1 || !(std::isfinite(w) && w > 0.0))
    fail(ErrorCode::InvalidArgument, "StateLsh: tables, projections and width must be > 0");
  size_tables(params);
  const Matrix& x = *x_;
  const auto d = static_cast<size_t>(x.cols());
  const size_t L = tables_;
  double max_abs = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) max_abs = std::max(max_abs, std::abs(x.data()[i]));
  abs_eps_ = 1e-12 * std::max(1.0, max_abs);
  radius_ = radius * (1.0 + kRelativeSlack) + abs_eps_;
  const double r2 = radius_ * radius_;
  const auto k = static_cast<size_t>(params.projections);
  // The projections, table after table (a then b), from the seed's stream.
  Rng rng(derive_seed(params.seed, 0x4c534850524f4aULL));  // "LSHPROJ"
  std::vector<double> a(L * k * d), b(L * k);
  for (size_t t = 0; t < L; ++t) {
    for (size_t j = 0; j < k * d; ++j) a[t * k * d + j] = normal_draw(rng);
    for (size_t j = 0; j < k; ++j) b[t * k + j] = rng.uniform() * w;
  }
  // Every row's 32-bit key in every table, row-major (keys[u * L + t]): bucket vectors whose keys
  // collide share a bucket (more candidates, never fewer).
  std::vector<uint32_t> keys(n_ * L);
  for (size_t i = 0; i < n_; ++i) {
    const double* row = x.row(static_cast<Eigen::Index>(i)).data();
    for (size_t t = 0; t < L; ++t) {
      const double* at = a.data() + t * k * d;
      const double* bt = b.data() + t * k;
      uint64_t key = 0x9e3779b97f4a7c15ULL;
      for (size_t j = 0; j < k; ++j) {
        double dot = bt[j];
        for (size_t c = 0; c < d; ++c) dot += at[j * d + c] * row[c];
        const double q = std::floor(dot / w);
        // Far-out buckets share a key: a merged bucket only adds candidates.
        const auto bucket = static_cast<int64_t>(std::max(-4e18, std::min(4e18, q)));
        key = (key ^ static_cast<uint64_t>(bucket)) * 0xbf58476d1ce4e5b9ULL;
        key ^= key >> 31;
      }
      keys[i * L + t] = static_cast<uint32_t>(key ^ (key >> 32));
    }
  }
  build_tables(keys, r2);
}

NonzeroSets::NonzeroSets(const Matrix& x) : words_(std::max<size_t>(1, (x.cols() + 63) / 64)) {
  const auto n = static_cast<size_t>(x.rows()), d = static_cast<size_t>(x.cols());
  bits_.assign(n * words_, 0);
  for (size_t i = 0; i < n; ++i) {
    const double* row = x.row(static_cast<Eigen::Index>(i)).data();
    for (size_t c = 0; c < d; ++c)
      if (row[c] != 0.0) bits_[i * words_ + c / 64] |= uint64_t{1} << (c % 64);
  }
}

StateLsh::StateLsh(std::shared_ptr<const Matrix> features, MinHashTag, double jaccard,
                   const LshParams& params, std::shared_ptr<const NonzeroSets> sets)
    : x_(std::move(features)), join_(params.join), minhash_(true), sets_(std::move(sets)) {
  if (x_ == nullptr || sets_ == nullptr)
    fail(ErrorCode::InvalidArgument, "StateLsh: the features or their sets are null");
  if (!(jaccard > 0.0 && jaccard <= 1.0))
    fail(ErrorCode::InvalidArgument, "StateLsh: the Jaccard bound must be in (0, 1]");
  if (params.tables < 1 || params.rows < 0)
    fail(ErrorCode::InvalidArgument, "StateLsh: tables must be > 0 and rows >= 0");
  size_tables(params);
  const size_t L = tables_;
  jaccard_ = jaccard;
  rows_ = params.rows > 0 ? params.rows : minhash_rows(params.tables, jaccard);
  const auto r = static_cast<size_t>(rows_);
  // One seed per hash function (table t, value j), from the seed's stream.
  Rng rng(derive_seed(params.seed, 0x4d494e48415348ULL));  // "MINHASH"
  std::vector<uint64_t> seeds(L * r);
  for (uint64_t& v : seeds) v = rng.next_u64();
  std::vector<uint32_t> keys(n_ * L);
  std::vector<uint64_t> columns;  // the row's non-zero columns (from its bit set), pre-mixed
  std::vector<uint64_t> minima(L * r);
  for (size_t i = 0; i < n_; ++i) {
    const uint64_t* bits = sets_->row(static_cast<int32_t>(i));
    columns.clear();
    for (size_t w = 0; w < sets_->words(); ++w)
      for (uint64_t b = bits[w]; b != 0; b &= b - 1)
        columns.push_back((w * 64 + static_cast<size_t>(__builtin_ctzll(b)) + 1) *
                          0x9e3779b97f4a7c15ULL);
    for (size_t h = 0; h < L * r; ++h) {
      uint64_t m = UINT64_MAX;  // an empty set: every minimum is the largest value
      for (const uint64_t c : columns) m = std::min(m, mix64(seeds[h] ^ c));
      minima[h] = m;
    }
    for (size_t t = 0; t < L; ++t) {
      uint64_t key = 0x9e3779b97f4a7c15ULL;
      for (size_t j = 0; j < r; ++j) {
        key = (key ^ minima[t * r + j]) * 0xbf58476d1ce4e5b9ULL;
        key ^= key >> 31;
      }
      keys[i * L + t] = static_cast<uint32_t>(key ^ (key >> 32));
    }
  }
  build_tables(keys, jaccard_);
}

void StateLsh::build_tables(const std::vector<uint32_t>& keys, double limit) {
  const Matrix& x = *x_;
  const auto d = static_cast<size_t>(x.cols());
  const size_t L = tables_;
  // Table by table: the rows sorted by key (a stable two-pass radix sort, 16 bits a pass; equal
  // keys stay by id). Queries keep the order, the buckets' offsets and each row's bucket. The join
  // copies the features in that order (a bucket's rows are contiguous) and keeps every pair of a
  // bucket within the radius if no earlier table put it in one bucket (so each pair once).
  std::vector<uint32_t> tkeys(n_), sorted_keys(n_);
  std::vector<int32_t> rows(n_), order(n_);
  std::vector<double> xb(join_ && !minhash_ ? n_ * d : 0);
  std::vector<uint32_t> kb(join_ ? n_ * (L - 1) : 0);
  std::vector<uint32_t> count(size_t{1} << 16);
  std::vector<std::pair<int32_t, int32_t>> pairs;
  if (!join_) {
    order_.resize(n_ * L);
    position_.resize(n_ * L);
    table_begin_.assign(1, 0);
  }
  for (size_t t = 0; t < L; ++t) {
    for (size_t i = 0; i < n_; ++i) tkeys[i] = keys[i * L + t];
    std::fill(count.begin(), count.end(), 0);
    for (size_t i = 0; i < n_; ++i) ++count[tkeys[i] & 0xffffu];
    uint32_t sum = 0;
    for (uint32_t& c : count) sum += std::exchange(c, sum);
    for (size_t i = 0; i < n_; ++i) {
      const uint32_t at = count[tkeys[i] & 0xffffu]++;
      rows[at] = static_cast<int32_t>(i);
      sorted_keys[at] = tkeys[i];
    }
    std::fill(count.begin(), count.end(), 0);
    for (size_t i = 0; i < n_; ++i) ++count[sorted_keys[i] >> 16];
    sum = 0;
    for (uint32_t& c : count) sum += std::exchange(c, sum);
    for (size_t i = 0; i < n_; ++i) {
      const uint32_t at = count[sorted_keys[i] >> 16]++;
      order[at] = rows[i];
      tkeys[at] = sorted_keys[i];  // now the keys in bucket order
    }
    if (!join_) {
      std::copy(order.begin(), order.end(), order_.begin() + static_cast<std::ptrdiff_t>(t * n_));
      uint32_t* position = position_.data() + t * n_;
      for (size_t i = 0; i < n_; ++i) {
        if (i == 0 || tkeys[i] != tkeys[i - 1]) buckets_.push_back(static_cast<uint32_t>(i));
        position[static_cast<size_t>(order[i])] =
            static_cast<uint32_t>(buckets_.size() - table_begin_.back() - 1);
      }
      buckets_.push_back(static_cast<uint32_t>(n_));
      table_begin_.push_back(buckets_.size());
      continue;
    }
    if (t == 0) order_ = order;
    // The features and the earlier tables' keys in bucket order (kb: t keys a row): the checks
    // below then read memory a bucket holds together instead of two random rows a pair.
    for (size_t i = 0; i < n_; ++i) {
      const auto u = static_cast<size_t>(order[i]);
      const double* src = x.row(static_cast<Eigen::Index>(u)).data();
      if (!minhash_)
        for (size_t c = 0; c < d; ++c) xb[i * d + c] = src[c];  // short: no memmove call
      for (size_t e = 0; e < t; ++e) kb[i * t + e] = keys[u * L + e];
    }
    for (size_t lo = 0; lo < n_;) {
      size_t hi = lo + 1;
      while (hi < n_ && tkeys[hi] == tkeys[lo]) ++hi;
      for (size_t i = lo; i + 1 < hi; ++i) {
        const double* p = minhash_ ? nullptr : xb.data() + i * d;
        for (size_t j = i + 1; j < hi; ++j) {
          if (minhash_ ? !(sets_->jaccard(order[i], order[j]) >= limit)
                       : !(squared_distance(p, xb.data() + j * d, d) <= limit))
            continue;
          const uint32_t* ku = kb.data() + i * t;
          const uint32_t* kv = kb.data() + j * t;
          size_t e = 0;
          while (e < t && ku[e] != kv[e]) ++e;
          if (e < t) continue;  // an earlier table had it
          if (pairs.size() >= kMaxPairs)
            fail(ErrorCode::OutOfRange,
                 "StateLsh: more than " + std::to_string(kMaxPairs) +
                     " state pairs within the radius (neighbourhoods too large to store)");
          pairs.emplace_back(order[i], order[j]);
        }
      }
      lo = hi;
    }
  }
  if (!join_) {
    buckets_.shrink_to_fit();
    return;
  }
  // Per row its candidates (both ends of every pair), the row itself first.
  begin_.assign(n_ + 1, 0);
  for (const auto& [u, v] : pairs) {
    ++begin_[static_cast<size_t>(u) + 1];
    ++begin_[static_cast<size_t>(v) + 1];
  }
  for (size_t i = 0; i < n_; ++i) begin_[i + 1] += begin_[i] + 1;
  cand_.resize(begin_[n_]);
  std::vector<size_t> fill(begin_.begin(), begin_.end() - 1);
  for (size_t i = 0; i < n_; ++i) cand_[fill[i]++] = static_cast<int32_t>(i);
  for (const auto& [u, v] : pairs) {
    cand_[fill[static_cast<size_t>(u)]++] = v;
    cand_[fill[static_cast<size_t>(v)]++] = u;
  }
}

bool StateLsh::covers(double bound) const {
  if (minhash_) return bound >= jaccard_;
  return std::max(bound, 0.0) * (1.0 + kRelativeSlack) + abs_eps_ <= radius_;
}

void StateLsh::query(int32_t row, double radius, std::vector<int32_t>& out) const {
  LshScratch scratch;
  query(row, radius, out, scratch);
}

void StateLsh::query(int32_t row, double radius, std::vector<int32_t>& out,
                     LshScratch& scratch) const {
  if (!covers(radius))
    fail(ErrorCode::InvalidArgument,
         minhash_ ? "StateLsh: the Jaccard bound is below the one the pairs were found at"
                  : "StateLsh: the radius exceeds the one the pairs were found at");
  check_id(row, static_cast<int64_t>(n_), "row");
  const Matrix& x = *x_;
  const double r = minhash_ ? radius : std::max(radius, 0.0) * (1.0 + kRelativeSlack) + abs_eps_;
  const double limit = minhash_ ? radius : r * r;
  const double own = minhash_ ? jaccard_ : radius_;
  const auto d = static_cast<size_t>(x.cols());
  const double* p = x.row(row).data();
  if (join_) {
    const int32_t* from = cand_.data() + begin_[static_cast<size_t>(row)];
    const int32_t* to = cand_.data() + begin_[static_cast<size_t>(row) + 1];
    if (r == own) {  // the pairs' own radius (or bound): no filter
      out.insert(out.end(), from, to);
      return;
    }
    for (const int32_t* it = from; it != to; ++it)
      if (minhash_ ? sets_->jaccard(row, *it) >= limit
                   : squared_distance(p, x.row(*it).data(), d) <= limit)
        out.push_back(*it);
    return;
  }
  std::vector<uint32_t>& mark = scratch.mark;
  if (mark.size() != n_) {
    mark.assign(n_, 0);
    scratch.epoch = 0;
  }
  if (++scratch.epoch == 0) {  // wrapped: clear the marks
    std::fill(mark.begin(), mark.end(), 0);
    scratch.epoch = 1;
  }
  const uint32_t epoch = scratch.epoch;
  // The buckets' rows first (sequential reads), then one pass over them that asks for the marks
  // and features of the rows a few places ahead: the random reads overlap instead of waiting one
  // after the other (most of the time of a query at 10^6 rows).
  std::vector<int32_t>& rows = scratch.rows;
  rows.clear();
  for (size_t t = 0; t < tables_; ++t) {
    const int32_t* order = order_.data() + t * n_;
    const uint32_t* begin = buckets_.data() + table_begin_[t];
    const uint32_t bucket = position_[t * n_ + static_cast<size_t>(row)];
    rows.insert(rows.end(), order + begin[bucket], order + begin[bucket + 1]);
  }
  constexpr size_t kAhead = 12;
  const size_t m = rows.size();
  // What the filter reads of a row: its features, or its bit set (MinHash).
  const size_t lines =
      minhash_ ? (sets_->words() * sizeof(uint64_t) + 63) / 64 : (d * sizeof(double) + 63) / 64;
  for (size_t i = 0; i < m; ++i) {
    if (i + kAhead < m) {
      const auto ahead = static_cast<size_t>(rows[i + kAhead]);
      __builtin_prefetch(mark.data() + ahead);
      const char* at = minhash_
                           ? reinterpret_cast<const char*>(sets_->row(static_cast<int32_t>(ahead)))
                           : reinterpret_cast<const char*>(x.data() + ahead * d);
      for (size_t l = 0; l < lines && l < 4; ++l) __builtin_prefetch(at + 64 * l);
    }
    const int32_t u = rows[i];
    if (mark[static_cast<size_t>(u)] == epoch) continue;
    mark[static_cast<size_t>(u)] = epoch;
    if (minhash_ ? sets_->jaccard(row, u) >= limit
                 : squared_distance(p, x.row(u).data(), d) <= limit)
      out.push_back(u);
  }
}

size_t StateLsh::index_bytes() const {
  return order_.capacity() * sizeof(int32_t) + position_.capacity() * sizeof(uint32_t) +
         buckets_.capacity() * sizeof(uint32_t) + table_begin_.capacity() * sizeof(size_t) +
         cand_.capacity() * sizeof(int32_t) + begin_.capacity() * sizeof(size_t);
}

// ---------------------------------------------------------------------------------------------
// PairNeighbourhoods

namespace {
void check_sizes(const Matrix& xs, const Matrix& ms, const void* f) {
  if (xs.rows() < 1) fail(ErrorCode::InvalidArgument, "neighbourhoods need at least one state");
  if (ms.rows() < 1) fail(ErrorCode::InvalidArgument, "neighbourhoods need at least one action");
  if (f == nullptr) fail(ErrorCode::InvalidArgument, "neighbourhoods need a similarity function");
  if (static_cast<int64_t>(xs.rows()) * ms.rows() > std::numeric_limits<int32_t>::max())
    fail(ErrorCode::OutOfRange, "|S| * |A| must fit in 31 bits for similarity neighbourhoods");
}

PairView make_view(const Matrix& xs, const Matrix& ms, int32_t s, int32_t b) {
  return {xs.row(s).data(), static_cast<size_t>(xs.cols()), ms.row(b).data(),
          static_cast<size_t>(ms.cols())};
}

constexpr size_t kEntryBytes = sizeof(int32_t) + sizeof(double);
}  // namespace

PairNeighbourhoods::PairNeighbourhoods(const Matrix& state_features, const Matrix& action_features,
                                       std::shared_ptr<const Similarity> similarity,
                                       NeighbourMode mode, double lowest, size_t cache_bytes,
                                       NeighbourIndex index, const Lattice* lattice,
                                       const LshParams& lsh)
    : ms_(action_features), f_(std::move(similarity)), mode_(mode), budget_(cache_bytes) {
  check_sizes(state_features, ms_, f_.get());
  xs_ = std::make_shared<const Matrix>(state_features);
  na_ = static_cast<int32_t>(ms_.rows());
  if (na_ > 1) na_magic_ = UINT64_MAX / static_cast<uint64_t>(na_) + 1;
  if (mode_ == NeighbourMode::Index) {
    if (f_->has_radius()) {
      const double r = f_->radius(lowest);
      // Cells smaller than the rows' spacing would only make the index bigger (results do not
      // depend on the cell: a search keeps the exact ball, and lists are sorted by value and id).
      if (std::isfinite(r) && r >= 0.0) grid_ = std::make_unique<StateGrid>(xs_, r, 4.0);
    }
    if (grid_ == nullptr && f_->has_jaccard_bound())
      sets_ = std::make_shared<const NonzeroSets>(*xs_);
    if (index == NeighbourIndex::Lsh) {
      build_lsh(lowest, lsh);
    } else if (index != NeighbourIndex::Exact) {
      stencil_note_ = lattice != nullptr ? try_stencil(*lattice, lowest)
                                         : "the environment declares no lattice";
      if (!stencil_ && index == NeighbourIndex::Stencil)
        fail(ErrorCode::InvalidArgument,
             "configuration key 'neighbours.index' = 'stencil': no stencil neighbourhood (" +
                 stencil_note_ + "); 'auto' falls back to lists");
    }
    const size_t rows = stencil_ ? border_states_ : static_cast<size_t>(xs_->rows());
    const size_t pairs = rows * static_cast<size_t>(ms_.rows());
    headers_.allocate(pairs);  // 0: ~kNone, not cached
    levels_.allocate(pairs);   // 0.0 bits
  }
}

void PairNeighbourhoods::build_lsh(double lowest, const LshParams& p) {
  const auto refuse = [](const std::string& why) {
    fail(ErrorCode::InvalidArgument, "configuration key 'neighbours.index' = 'lsh': " + why);
  };
  const auto bad = [](const char* key, const std::string& why) {
    fail(ErrorCode::InvalidArgument, std::string("configuration key '") + key + "': " + why);
  };
  if (p.tables < 1) bad("neighbours.lsh.tables", "must be >= 1");
  if (p.projections < 1) bad("neighbours.lsh.projections", "must be >= 1");
  if (!(std::isfinite(p.width) && p.width > 0.0)) bad("neighbours.lsh.width", "must be > 0");
  if (!(p.min_recall >= 0.0 && p.min_recall <= 1.0))
    bad("neighbours.lsh.min_recall", "must be in [0, 1]");
  if (p.sample < 0) bad("neighbours.lsh.sample", "must be >= 0");
  if (p.sample == 0 && p.min_recall > 0.0)
    bad("neighbours.lsh.sample",
        "0 measures no recall, so neighbours.lsh.min_recall must be 0 (it is " +
            std::to_string(p.min_recall) + ")");
  if (p.rows < 0) bad("neighbours.lsh.rows", "must be >= 0 (0: chosen from the tables)");
  const double r = f_->has_radius() ? f_->radius(lowest) : std::numeric_limits<double>::infinity();
  const bool radius = f_->has_radius() && std::isfinite(r);
  const bool jaccard = f_->has_jaccard_bound();
  LshFamily family = p.family;
  if (family == LshFamily::Auto)
    family = radius || !jaccard ? LshFamily::Projection : LshFamily::MinHash;
  std::ostringstream os;
  os.precision(6);
  if (family == LshFamily::Projection) {
    if (!radius)
      refuse("the similarity '" + f_->name() +
             "' declares no finite radius bound at the lowest level (random projections need "
             "one: gaussian and inverse_distance have it) and no Jaccard bound (MinHash needs "
             "one: jaccard with parts=state has it); use neighbours.index = exact");
    if (!(r > 0.0))
      refuse("the similarity's radius bound at the lowest level is 0 (only identical states)");
    lsh_ = std::make_unique<StateLsh>(xs_, r, p);
    os << "lsh: " << p.tables << " tables of " << p.projections << " projections, width " << p.width
       << " R, seed " << p.seed;
  } else {
    if (!jaccard)
      refuse("neighbours.lsh.family = minhash: the similarity '" + f_->name() +
             "' declares no Jaccard bound (jaccard with parts=state has one; plugin ABI 1.1)");
    const double j = f_->jaccard_bound(lowest);
    if (!(j > 0.0))
      refuse(
          "the similarity's Jaccard bound at the lowest level is 0 (every pair of states may "
          "be neighbours, so no candidate can be left out)");
    if (sets_ == nullptr) sets_ = std::make_shared<const NonzeroSets>(*xs_);
    lsh_ = std::make_unique<StateLsh>(xs_, StateLsh::MinHashTag{}, j, p, sets_);
    os << "lsh: minhash, " << p.tables << " tables of " << lsh_->rows_per_key()
       << " values (Jaccard >= " << j << "), seed " << p.seed;
  }
  if (p.sample > 0) {
    // The exact lists (the grid) and the hashed ones of a fixed sample of pairs.
    Rng rng(derive_seed(p.seed, 0x4c5348524543ULL));  // "LSHREC"
    const uint64_t pairs = static_cast<uint64_t>(num_states()) * static_cast<uint64_t>(na_);
    std::vector<int32_t> ids;
    std::vector<double> sims;
    uint64_t exact = 0, found = 0;
    for (int i = 0; i < p.sample; ++i) {
      const auto pair = static_cast<int32_t>(rng.bounded(pairs));
      std::unique_ptr<StateLsh> hashed = std::move(lsh_);
      states_row_ = -1;
      search(pair, lowest, ids, sims);
      exact += ids.size();
      lsh_ = std::move(hashed);
      states_row_ = -1;
      search(pair, lowest, ids, sims);
      found += ids.size();
    }
    states_row_ = -1;
    lsh_recall_ = exact == 0 ? 1.0 : static_cast<double>(found) / static_cast<double>(exact);
    os << ", recall " << lsh_recall_ << " on " << p.sample << " sample pairs (" << found << " of "
       << exact << " neighbours)";
    if (lsh_recall_ < p.min_recall) {
      std::ostringstream why;
      why.precision(6);
      why << "measured recall " << lsh_recall_ << " (" << found << " of " << exact
          << " neighbours of " << p.sample
          << " sample pairs) is below neighbours.lsh.min_recall = " << p.min_recall
          << (lsh_->minhash() ? " (more neighbours.lsh.tables or fewer neighbours.lsh.rows "
                                "raise it; min_recall = 0 accepts any)"
                              : " (more neighbours.lsh.tables, a wider neighbours.lsh.width or "
                                "fewer neighbours.lsh.projections raise it; min_recall = 0 "
                                "accepts any)");
      lsh_.reset();
      refuse(why.str());
    }
  }
  lsh_note_ = os.str();
}

size_t PairNeighbourhoods::header_index(int32_t pair) const {
  if (!stencil_) return static_cast<size_t>(pair);
  const int32_t s = state_of(pair);
  const int32_t slot = slot_[static_cast<size_t>(s)];
  if (slot < 0) return SIZE_MAX;
  return static_cast<size_t>(slot) * static_cast<size_t>(na_) + static_cast<size_t>(pair - s * na_);
}

namespace {

// The coordinates of `cell` in a lattice of `shape` (the first dimension most significant).
void cell_coords(int64_t cell, const std::vector<int32_t>& shape, int64_t* c) {
  for (size_t k = shape.size(); k-- > 0;) {
    c[k] = cell % shape[k];
    cell /= shape[k];
  }
}

}  // namespace

std::string PairNeighbourhoods::try_stencil(const Lattice& lattice, double lowest) {
  const std::vector<int32_t>& shape = lattice.shape;
  const size_t d = shape.size();
  const int64_t ns = xs_->rows();
  const int32_t na = na_;
  if (d == 0) return "the lattice has no dimension";
  // Without a radius bound every search scans all pairs: the verification alone would cost
  // about 60 |A| scans.
  if (grid_ == nullptr)
    return "the similarity declares no finite radius bound at the lowest level (the sample "
           "searches would scan every pair)";
  int64_t ncells = 1;
  for (const int32_t n : shape) {
    if (n < 1) return "the lattice has a dimension of " + std::to_string(n) + " cells";
    ncells *= n;
    if (ncells > std::numeric_limits<int32_t>::max()) return "the lattice has more than 2^31 cells";
  }
  const bool holes = !lattice.cells.empty();
  if (holes ? static_cast<int64_t>(lattice.cells.size()) != ns : ncells != ns)
    return "the lattice gives " +
           std::to_string(holes ? static_cast<int64_t>(lattice.cells.size()) : ncells) +
           " states' cells for " + std::to_string(ns) + " states";
  std::vector<int64_t> stride(d, 1);
  for (size_t k = d - 1; k-- > 0;) stride[k] = stride[k + 1] * shape[k + 1];
  // Lattices with holes: the state of each cell (-1: none) and, along the last dimension, the run
  // of cells ending at each one that hold states with consecutive ids.
  std::vector<int32_t> cell_state, run;
  if (holes) {
    cell_state.assign(static_cast<size_t>(ncells), -1);
    for (int64_t s = 0; s < ns; ++s) {
      const int32_t cell = lattice.cells[static_cast<size_t>(s)];
      if (cell < 0 || cell >= ncells || cell_state[static_cast<size_t>(cell)] >= 0)
        return "state " + std::to_string(s) + " has cell " + std::to_string(cell) +
               " (outside the lattice or another state's)";
      cell_state[static_cast<size_t>(cell)] = static_cast<int32_t>(s);
    }
    run.assign(static_cast<size_t>(ncells), 0);
    const int64_t last = shape[d - 1];
    for (int64_t cell = 0; cell < ncells; ++cell) {
      const int32_t u = cell_state[static_cast<size_t>(cell)];
      if (u < 0) continue;
      const bool extends = cell % last != 0 && cell_state[static_cast<size_t>(cell - 1)] == u - 1;
      run[static_cast<size_t>(cell)] = extends ? run[static_cast<size_t>(cell - 1)] + 1 : 1;
    }
  }
  const auto cell_of = [&](int64_t s) -> int64_t {
    return holes ? lattice.cells[static_cast<size_t>(s)] : s;
  };
  const auto state_at = [&](int64_t cell) -> int64_t {
    return holes ? cell_state[static_cast<size_t>(cell)] : cell;
  };

  // The box of a state: lo_k + 1 cells before it and hi_k + 1 after along dimension k. `ref` holds
  // the reference's id offsets of its rows (the box's lines along the last dimension).
  std::vector<int64_t> lo(d, 0), hi(d, 0);
  std::vector<int64_t> ref;
  int64_t ref_state = -1;
  const auto row_count = [&] {
    int64_t rows = 1;
    for (size_t k = 0; k + 1 < d; ++k) rows *= lo[k] + hi[k] + 3;
    return rows;
  };
  // Calls fn(first cell of row r) for every row of the box of cell `c` (coordinates cc).
  const auto for_rows = [&](const int64_t* cc, const auto& fn) {
    std::vector<int64_t> at(d, 0);
    for (size_t k = 0; k + 1 < d; ++k) at[k] = cc[k] - lo[k] - 1;
    at[d - 1] = cc[d - 1] - lo[d - 1] - 1;
    const int64_t rows = row_count();
    for (int64_t r = 0; r < rows; ++r) {
      int64_t cell = 0;
      for (size_t k = 0; k < d; ++k) cell += at[k] * stride[k];
      if (!fn(r, cell)) return false;
      for (size_t k = d - 1; k-- > 0;) {  // odometer over the leading dimensions
        if (++at[k] <= cc[k] + hi[k] + 1) break;
        at[k] = cc[k] - lo[k] - 1;
      }
    }
    return true;
  };
  // Whether the box of state s lies in the lattice and (holes) is the reference's, translated.
  std::vector<int64_t> cc(d);
  const auto interior = [&](int64_t s) {
    cell_coords(cell_of(s), shape, cc.data());
    for (size_t k = 0; k < d; ++k)
      if (cc[k] - lo[k] - 1 < 0 || cc[k] + hi[k] + 1 >= shape[k]) return false;
    if (!holes) return true;
    const int64_t w = lo[d - 1] + hi[d - 1] + 3;
    return for_rows(cc.data(), [&](int64_t r, int64_t first) {
      const int64_t end = first + w - 1;
      return run[static_cast<size_t>(end)] >= w &&
             state_at(first) - s == ref[static_cast<size_t>(r)];
    });
  };

  std::vector<int32_t> ids;
  std::vector<double> sims;
  std::vector<std::vector<int32_t>> offs(static_cast<size_t>(na));
  std::vector<std::vector<double>> vals(static_cast<size_t>(na));
  // The reference: the centre cell's state, else the first of some random states whose box is
  // full.
  Rng rng(0x5354454e43494cULL);
  std::vector<int64_t> c0(d);
  for (int attempt = 0; attempt < 64 && ref_state < 0; ++attempt) {
    int64_t s = -1;
    if (attempt == 0) {
      int64_t cell = 0;
      for (size_t k = 0; k < d; ++k) cell += (shape[k] / 2) * stride[k];
      s = state_at(cell);
    } else {
      s = static_cast<int64_t>(rng.bounded(static_cast<uint64_t>(ns)));
    }
    if (s < 0) continue;
    cell_coords(cell_of(s), shape, c0.data());
    std::fill(lo.begin(), lo.end(), 0);
    std::fill(hi.begin(), hi.end(), 0);
    for (int32_t b = 0; b < na; ++b) {
      const int32_t pair = static_cast<int32_t>(s) * na + b;
      search(pair, lowest, ids, sims);
      offs[static_cast<size_t>(b)].resize(ids.size());
      vals[static_cast<size_t>(b)] = sims;
      std::vector<int64_t> cu(d);
      for (size_t i = 0; i < ids.size(); ++i) {
        offs[static_cast<size_t>(b)][i] = ids[i] - pair;
        cell_coords(cell_of(ids[i] / na), shape, cu.data());
        for (size_t k = 0; k < d; ++k) {
          lo[k] = std::max(lo[k], c0[k] - cu[k]);
          hi[k] = std::max(hi[k], cu[k] - c0[k]);
        }
      }
    }
    bool inside = true;
    for (size_t k = 0; k < d; ++k)
      inside = inside && c0[k] - lo[k] - 1 >= 0 && c0[k] + hi[k] + 1 < shape[k];
    if (!inside) continue;
    if (holes) {  // every cell of the box holds a state, ids consecutive along rows
      const int64_t w = lo[d - 1] + hi[d - 1] + 3;
      ref.clear();
      const bool full = for_rows(c0.data(), [&](int64_t, int64_t first) {
        if (run[static_cast<size_t>(first + w - 1)] < w) return false;
        ref.push_back(state_at(first) - s);
        return true;
      });
      if (!full) continue;
    }
    ref_state = s;
  }
  if (ref_state < 0)
    return "no state whose neighbourhood (plus one cell) fits a full box of the lattice";

  // The samples: the corners of the interior box, states on its faces, random interior states.
  std::vector<int64_t> ilo(d), ihi(d);
  for (size_t k = 0; k < d; ++k) {
    ilo[k] = lo[k] + 1;
    ihi[k] = shape[k] - 2 - hi[k];
  }
  std::vector<int64_t> samples;
  const auto cell_at = [&](const std::vector<int64_t>& c) {
    int64_t cell = 0;
    for (size_t k = 0; k < d; ++k) cell += c[k] * stride[k];
    return cell;
  };
  const auto draw = [&](size_t fixed_dim, int side) {
    std::vector<int64_t> c(d);
    for (size_t k = 0; k < d; ++k)
      c[k] = ilo[k] + static_cast<int64_t>(rng.bounded(static_cast<uint64_t>(ihi[k] - ilo[k] + 1)));
    if (fixed_dim < d) c[fixed_dim] = side == 0 ? ilo[fixed_dim] : ihi[fixed_dim];
    return cell_at(c);
  };
  for (size_t corner = 0; corner < (size_t{1} << std::min<size_t>(d, 4)); ++corner) {
    std::vector<int64_t> c(d);
    for (size_t k = 0; k < d; ++k) c[k] = (k < 4 && (corner >> k & 1)) ? ihi[k] : ilo[k];
    samples.push_back(cell_at(c));
  }
  for (size_t k = 0; k < d; ++k)
    for (int side = 0; side < 2; ++side)
      for (int i = 0; i < 4; ++i) samples.push_back(draw(k, side));
  for (int i = 0; i < 32; ++i) samples.push_back(draw(d, 0));
  // The slots: interior states read the template, the others their own lists.
  slot_.assign(static_cast<size_t>(ns), -1);
  size_t border = 0;
  std::vector<int64_t> first_interior;  // a few, for when the samples miss (lattices with holes)
  for (int64_t s = 0; s < ns; ++s) {
    if (!interior(s))
      slot_[static_cast<size_t>(s)] = static_cast<int32_t>(border++);
    else if (first_interior.size() < 16 && s != ref_state)
      first_interior.push_back(s);
  }
  const auto verify = [&](int64_t s) {
    for (int32_t b = 0; b < na; ++b) {
      const int32_t pair = static_cast<int32_t>(s) * na + b;
      search(pair, lowest, ids, sims);
      const std::vector<int32_t>& o = offs[static_cast<size_t>(b)];
      bool same = ids.size() == o.size();
      for (size_t i = 0; same && i < ids.size(); ++i) same = ids[i] - pair == o[i];
      same = same && (sims.empty() || std::memcmp(sims.data(), vals[static_cast<size_t>(b)].data(),
                                                  sims.size() * sizeof(double)) == 0);
      if (!same) {
        std::ostringstream os;
        os << "the similarity is not translation-invariant on the lattice: the neighbourhood of "
              "(state "
           << s << ", action " << b << ") is not that of (state " << ref_state << ", action " << b
           << ") translated";
        return os.str();
      }
    }
    return std::string();
  };
  size_t checked = 0;
  for (const int64_t cell : samples) {
    const int64_t s = state_at(cell);
    if (s < 0 || s == ref_state || slot_[static_cast<size_t>(s)] >= 0) continue;
    ++checked;
    const std::string why = verify(s);
    if (!why.empty()) {
      slot_.clear();
      return why;
    }
  }
  if (checked < 16) {  // the samples missed the interior (holes): the first interior states too
    for (const int64_t s : first_interior) {
      ++checked;
      const std::string why = verify(s);
      if (!why.empty()) {
        slot_.clear();
        return why;
      }
    }
  }
  slot_.shrink_to_fit();
  tmpl_begin_.assign(1, 0);
  for (int32_t b = 0; b < na; ++b) {
    tmpl_offs_.insert(tmpl_offs_.end(), offs[static_cast<size_t>(b)].begin(),
                      offs[static_cast<size_t>(b)].end());
    tmpl_sims_.insert(tmpl_sims_.end(), vals[static_cast<size_t>(b)].begin(),
                      vals[static_cast<size_t>(b)].end());
    tmpl_begin_.push_back(static_cast<uint32_t>(tmpl_offs_.size()));
  }
  tmpl_level_ = lowest;
  border_states_ = border;
  stencil_ = true;
  std::ostringstream os;
  os << "stencil: " << static_cast<size_t>(ns) - border << " interior states, " << border
     << " border states, " << tmpl_offs_.size() << " template entries, " << checked
     << " sample states verified";
  return os.str();
}

PairView PairNeighbourhoods::view(int32_t pair) const {
  const int32_t na = num_actions();
  return make_view(*xs_, ms_, pair / na, pair % na);
}

const std::vector<PairView>& PairNeighbourhoods::all_views() {
  if (all_views_.empty()) {
    const int32_t ns = num_states(), na = num_actions();
    all_views_.reserve(static_cast<size_t>(ns) * static_cast<size_t>(na));
    for (int32_t u = 0; u < ns; ++u)
      for (int32_t b = 0; b < na; ++b) all_views_.push_back(make_view(*xs_, ms_, u, b));
  }
  return all_views_;
}

void PairNeighbourhoods::finish(int32_t pair, double level, std::vector<int32_t>& ids,
                                std::vector<double>& sims) {
  // batch_ids_ / values_ hold the evaluated candidates (pair itself excluded).
  sorted_.clear();
  for (size_t i = 0; i < batch_ids_.size(); ++i)
    if (values_[i] >= level) sorted_.push_back({values_[i], batch_ids_[i]});
  (void)pair;
  std::sort(sorted_.begin(), sorted_.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  ids.resize(sorted_.size());
  sims.resize(sorted_.size());
  for (size_t i = 0; i < sorted_.size(); ++i) {
    sims[i] = sorted_[i].first;
    ids[i] = sorted_[i].second;
  }
}

void PairNeighbourhoods::evaluate_candidates(int32_t pair) {
  values_.resize(batch_.size());
  if (!batch_.empty()) {
    const PairView p = view(pair);
    f_->evaluate(p, batch_.data(), batch_.size(), values_.data());
    evaluations_ += batch_.size();
    check_similarity_values(*f_, pair, batch_ids_.data(), values_.data(), batch_.size(),
                            num_actions());
  }
}

void PairNeighbourhoods::scan(int32_t pair, double level, std::vector<int32_t>& ids,
                              std::vector<double>& sims) {
  check_id(pair, int64_t{num_states()} * num_actions(), "pair");
  const std::vector<PairView>& views = all_views();
  const size_t n = views.size();
  values_.resize(n);
  f_->evaluate(view(pair), views.data(), n, values_.data());
  evaluations_ += n;
  check_similarity_values(*f_, pair, nullptr, values_.data(), n, num_actions());
  // Drop the pair itself, keeping the candidate order.
  batch_ids_.resize(n - 1);
  size_t k = 0;
  for (size_t i = 0; i < n; ++i) {
    if (static_cast<int32_t>(i) == pair) continue;
    batch_ids_[k] = static_cast<int32_t>(i);
    values_[k] = values_[i];
    ++k;
  }
  values_.resize(n - 1);
  finish(pair, level, ids, sims);
}

void PairNeighbourhoods::search(int32_t pair, double level, std::vector<int32_t>& ids,
                                std::vector<double>& sims) {
  check_id(pair, int64_t{num_states()} * num_actions(), "pair");
  // Candidate states by the Jaccard bound (hashed ones when MinHash covers it), else by the
  // radius bound (the grid, or the projections' candidates); without a usable bound, a scan.
  const bool jaccard = uses_jaccard();
  double bound = std::numeric_limits<double>::infinity();
  if (jaccard)
    bound = f_->jaccard_bound(level);
  else if (grid_ != nullptr)
    bound = f_->radius(level);
  if (jaccard ? !(bound > 0.0) : grid_ == nullptr || !std::isfinite(bound) || !(bound >= 0.0)) {
    scan(pair, level, ids, sims);
    return;
  }
  candidates(pair, bound, jaccard);
  evaluate_candidates(pair);
  finish(pair, level, ids, sims);
}

void PairNeighbourhoods::candidates(int32_t pair, double bound, bool jaccard) {
  const int32_t na = num_actions();
  const int32_t s = pair / na;
  if (s != states_row_ || !(bound == states_radius_)) {  // the pairs of one state share the query
    states_row_ = -1;
    states_.clear();
    if (lsh_ != nullptr && lsh_->minhash() == jaccard && lsh_->covers(bound)) {
      lsh_->query(s, bound, states_, lsh_scratch_);
    } else if (jaccard) {
      for (int32_t u = 0; u < num_states(); ++u)
        if (sets_->jaccard(s, u) >= bound) states_.push_back(u);
    } else {
      grid_->query(s, bound, states_);
    }
    states_row_ = s;
    states_radius_ = bound;
  }
  const size_t n = states_.size() * static_cast<size_t>(na);
  batch_.resize(n);
  batch_ids_.resize(n);
  const auto ds = static_cast<size_t>(xs_->cols()), da = static_cast<size_t>(ms_.cols());
  size_t k = 0;
  for (const int32_t u : states_) {
    const double* x = xs_->row(u).data();
    for (int32_t b = 0; b < na; ++b) {
      const int32_t q = u * na + b;
      if (q == pair) continue;
      batch_[k] = {x, ds, ms_.row(b).data(), da};
      batch_ids_[k] = q;
      ++k;
    }
  }
  batch_.resize(k);
  batch_ids_.resize(k);
}

namespace {
constexpr size_t kInternBytes = 40;  // about one unordered_multimap node and bucket

uint64_t mix(uint64_t h, uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h * 0xbf58476d1ce4e5b9ULL;
}
}  // namespace

bool PairNeighbourhoods::store(int32_t pair, size_t header, double level) {
  // out_ids_ holds the offsets, out_sims_ the similarities of the list to store.
  const size_t n = out_ids_.size();
  if (n >= (size_t{1} << 24)) return false;
  uint64_t key = mix(0, n);
  for (size_t i = 0; i < n; ++i) {
    uint64_t bits;
    std::memcpy(&bits, &out_sims_[i], sizeof bits);
    key = mix(mix(key, static_cast<uint32_t>(out_ids_[i])), bits);
  }
  uint64_t begin = kNone;
  const auto range = intern_.equal_range(key);
  for (auto it = range.first; it != range.second && begin == kNone; ++it) {
    const uint64_t b = it->second;
    if (offs_.size() - b >= n && std::equal(out_ids_.begin(), out_ids_.end(), offs_.begin() + b) &&
        (n == 0 || std::memcmp(out_sims_.data(), sims_.data() + b, n * sizeof(double)) == 0))
      begin = b;
  }
  if (begin == kNone) {
    const size_t used = offs_.size() * kEntryBytes + (distinct_lists_ + 1) * kInternBytes;
    if (used + n * kEntryBytes > budget_ || offs_.size() + n >= (uint64_t{1} << 40)) return false;
    if (offs_.size() + n > offs_.capacity()) {  // grow by doubling, never past the budget
      const size_t limit = (budget_ - (distinct_lists_ + 1) * kInternBytes) / kEntryBytes;
      const size_t cap = std::min(std::max(2 * offs_.capacity(), offs_.size() + n), limit);
      offs_.reserve(cap);
      sims_.reserve(cap);
    }
    begin = offs_.size();
    offs_.insert(offs_.end(), out_ids_.begin(), out_ids_.end());
    sims_.insert(sims_.end(), out_sims_.begin(), out_sims_.end());
    intern_.emplace(key, begin);
    ++distinct_lists_;
  }
  (void)pair;
  headers_[header] = ~(begin << 24 | n);
  float stored = static_cast<float>(level);  // rounded up: never below the level built at
  if (static_cast<double>(stored) < level)
    stored = std::nextafter(stored, std::numeric_limits<float>::infinity());
  levels_[header] = stored;
  max_level_ = std::max(max_level_, level);
  ++cached_pairs_;
  return true;
}

NeighbourList PairNeighbourhoods::get_uncached(int32_t pair, double level) {
  if (mode_ == NeighbourMode::Brute) {
    scan(pair, level, out_ids_, out_sims_);
    for (auto& id : out_ids_) id -= pair;
    return {out_ids_.data(), out_sims_.data(), out_ids_.size(), pair};
  }
  const size_t p = header_index(pair);
  const uint64_t h = p == SIZE_MAX ? 0 : ~headers_[p];  // an interior pair is never stored
  search(pair, level, out_ids_, out_sims_);
  for (auto& id : out_ids_) id -= pair;
  if (h == kNone && store(pair, p, level)) {
    const uint64_t begin = ~headers_[p] >> 24;
    return {offs_.data() + begin, sims_.data() + begin, out_ids_.size(), pair};
  }
  return {out_ids_.data(), out_sims_.data(), out_ids_.size(), pair};
}

void PairNeighbourhoods::build_all(double level) {
  if (mode_ != NeighbourMode::Index) return;
  const int32_t n = num_states() * num_actions();
  if (lsh_ != nullptr) {  // state by state in an order that keeps the candidates in the caches
    const int32_t* order = lsh_->locality_order();
    for (int32_t i = 0; i < num_states(); ++i)
      for (int32_t b = 0; b < na_; ++b) {
        const int32_t p = order[i] * na_ + b;
        get(p, level);
        if (headers_[static_cast<size_t>(p)] == ~kNone) return;  // the budget is exhausted
      }
    return;
  }
  for (int32_t p = 0; p < n; ++p) {
    const size_t h = header_index(p);
    if (h == SIZE_MAX) continue;  // interior: the stencil's
    get(p, level);
    if (headers_[h] == ~kNone) break;  // the budget is exhausted
  }
}

size_t PairNeighbourhoods::memory_bytes() const {
  return offs_.capacity() * sizeof(int32_t) + sims_.capacity() * sizeof(double) +
         distinct_lists_ * kInternBytes + headers_.size * sizeof(uint64_t) +
         levels_.size * sizeof(float) + slot_.capacity() * sizeof(int32_t) +
         tmpl_offs_.capacity() * sizeof(int32_t) + tmpl_sims_.capacity() * sizeof(double) +
         static_cast<size_t>(xs_->size() + ms_.size()) * sizeof(double) +
         (grid_ ? grid_->index_bytes() : 0) + (lsh_ ? lsh_->index_bytes() : 0) +
         (sets_ != nullptr ? sets_->bytes() : 0) + lsh_scratch_.bytes();
}

// ---------------------------------------------------------------------------------------------
// SimilarityRows

// The table of rows shared by the SimilarityRows of one similarity instance, features and budget.
// It does not own the similarity (each SimilarityRows computes with its own reference to it), so
// that it can be kept while the instance lives, and dropped once it does not.
//
// Rows are written under `build` and published with a release store of their pointer (dense or
// packed, one of them, once); the blocks a packed row uses are written, and `blocks` raised with a
// release store, before it. A reader that acquires a row pointer therefore sees the row and the
// blocks it uses; block storage past `blocks` (tentative blocks of a row being packed) is never
// read by others. Chunks are allocated in order and never move.
struct SimilarityRows::Shared {
  static constexpr size_t kChunk = 256;  // blocks per chunk
  Matrix xs, ms;                         // the key, with `owner` and `budget`
  std::weak_ptr<const Similarity> owner;
  size_t budget = 0;
  size_t pairs = 0, actions = 0;
  std::unique_ptr<std::atomic<const double*>[]> dense;
  std::unique_ptr<std::atomic<const uint16_t*>[]> packed;
  std::unique_ptr<std::unique_ptr<double[]>[]> chunks;  // kMaxBlocks / kChunk
  std::unordered_multimap<uint64_t, uint32_t> intern;   // block hash -> index; under `build`
  std::mutex build;                                     // one row is built at a time
  std::atomic<size_t> blocks{0};                        // published blocks; written under `build`
  std::atomic<size_t> cached_rows{0}, packed_rows{0}, bytes{0};  // written under `build`
  double* block(size_t k) const { return chunks[k / kChunk].get() + (k % kChunk) * actions; }
  // Bytes of `n` blocks: their chunks and intern entries.
  size_t block_bytes(size_t n) const {
    return (n + kChunk - 1) / kChunk * kChunk * actions * sizeof(double) + n * kInternBytes;
  }
  ~Shared() {
    for (size_t p = 0; p < pairs; ++p) {
      delete[] dense[p].load(std::memory_order_relaxed);
      delete[] packed[p].load(std::memory_order_relaxed);
    }
  }
};

namespace {

bool same_bits(const Matrix& a, const Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
}

}  // namespace

// The process's tables: kept while their similarity instance lives (so that runs one after the
// other, as well as at the same time, share them), dropped when a SimilarityRows is created or
// destroyed after it has gone.
std::mutex& SimilarityRows::registry_mutex() {
  static std::mutex mutex;
  return mutex;
}

std::vector<std::shared_ptr<SimilarityRows::Shared>>& SimilarityRows::registry() {
  static std::vector<std::shared_ptr<Shared>> tables;
  return tables;
}

void SimilarityRows::prune_registry() {
  auto& tables = registry();
  for (size_t i = 0; i < tables.size();) {
    if (tables[i]->owner.expired()) {
      tables[i] = std::move(tables.back());
      tables.pop_back();
    } else {
      ++i;
    }
  }
}

SimilarityRows::SimilarityRows(const Matrix& state_features, const Matrix& action_features,
                               std::shared_ptr<const Similarity> similarity, NeighbourMode mode,
                               size_t cache_bytes)
    : xs_(state_features),
      ms_(action_features),
      f_(std::move(similarity)),
      mode_(mode),
      budget_(cache_bytes) {
  check_sizes(xs_, ms_, f_.get());
  const auto ns = static_cast<int32_t>(xs_.rows()), na = static_cast<int32_t>(ms_.rows());
  views_.reserve(static_cast<size_t>(ns) * static_cast<size_t>(na));
  for (int32_t u = 0; u < ns; ++u)
    for (int32_t b = 0; b < na; ++b) views_.push_back(make_view(xs_, ms_, u, b));
  scratch_.resize(views_.size());
  if (mode_ != NeighbourMode::Index) return;
  const std::lock_guard<std::mutex> lock(registry_mutex());
  prune_registry();
  for (const std::shared_ptr<Shared>& t : registry()) {
    if (t->owner.lock() == f_ && t->budget == budget_ && same_bits(t->xs, xs_) &&
        same_bits(t->ms, ms_)) {
      shared_ = t;
      return;
    }
  }
  auto t = std::make_shared<Shared>();
  t->xs = xs_;
  t->ms = ms_;
  t->owner = f_;
  t->budget = budget_;
  t->pairs = views_.size();
  t->actions = static_cast<size_t>(na);
  t->dense.reset(new std::atomic<const double*>[views_.size()]);
  t->packed.reset(new std::atomic<const uint16_t*>[views_.size()]);
  for (size_t p = 0; p < views_.size(); ++p) {
    t->dense[p].store(nullptr, std::memory_order_relaxed);
    t->packed[p].store(nullptr, std::memory_order_relaxed);
  }
  t->chunks.reset(new std::unique_ptr<double[]>[kMaxBlocks / Shared::kChunk]);
  registry().push_back(t);
  shared_ = std::move(t);
}

SimilarityRows::~SimilarityRows() {
  if (!shared_) return;
  shared_.reset();
  f_.reset();  // when this was the instance's last owner, its table goes now
  const std::lock_guard<std::mutex> lock(registry_mutex());
  prune_registry();
}

void SimilarityRows::compute(int32_t pair, double* out) {
  check_id(pair, static_cast<int64_t>(views_.size()), "pair");
  const size_t n = views_.size();
  f_->evaluate(views_[static_cast<size_t>(pair)], views_.data(), n, out);
  check_similarity_values(*f_, pair, nullptr, out, n, static_cast<int32_t>(ms_.rows()));
  out[pair] = 1.0;  // sigma(p, p) = 1 (docs/algorithms.md)
}

namespace {

uint64_t block_hash(const double* v, size_t n) {
  uint64_t key = mix(0, n);
  for (size_t i = 0; i < n; ++i) {
    uint64_t bits;
    std::memcpy(&bits, &v[i], sizeof bits);
    key = mix(key, bits);
  }
  return key;
}

}  // namespace

// The row of `pair`, built and cached if not yet (packed when that pays, see the header, else as
// doubles) within the budget; false when it is not cached: then `out` is the row computed in
// scratch_.
bool SimilarityRows::build(size_t pair, Row& out) {
  Shared& t = *shared_;
  const std::lock_guard<std::mutex> lock(t.build);
  out = {t.dense[pair].load(std::memory_order_acquire),
         t.packed[pair].load(std::memory_order_acquire)};
  if (out.values != nullptr || out.blocks != nullptr) return true;  // built by another agent
  compute(static_cast<int32_t>(pair), scratch_.data());
  out = {scratch_.data(), nullptr};
  return store(pair, out);
}

// Caches the row computed in scratch_ (see build); under the table's lock.
bool SimilarityRows::store(size_t pair, Row& out) {
  Shared& t = *shared_;
  const size_t na = t.actions, ns = views_.size() / na;
  const size_t dense_bytes = views_.size() * sizeof(double);
  const size_t used = t.bytes.load(std::memory_order_relaxed);
  if (used + ns * sizeof(uint16_t) > t.budget) return false;  // no room for any row
  // Intern the blocks, tentatively: blocks from `before` on are not published yet. The packed rows
  // and their blocks may take at most one dense row more than those rows as doubles.
  const size_t before = t.blocks.load(std::memory_order_relaxed);
  const size_t block_entry = na * sizeof(double) + kInternBytes;
  const size_t packed_rows = t.packed_rows.load(std::memory_order_relaxed);
  const size_t allowed = (packed_rows + 2) * dense_bytes;
  const size_t packed_bytes = (packed_rows + 1) * ns * sizeof(uint16_t) + before * block_entry;
  size_t count = before;
  // Drops the tentative blocks (and their chunks past the published ones).
  const auto roll_back = [&] {
    for (size_t k = before; k < count; ++k) {
      const uint64_t h = block_hash(t.block(k), na);
      for (auto [it, end] = t.intern.equal_range(h); it != end; ++it) {
        if (it->second == k) {
          t.intern.erase(it);
          break;
        }
      }
    }
    for (size_t c = (before + Shared::kChunk - 1) / Shared::kChunk;
         c < kMaxBlocks / Shared::kChunk && t.chunks[c]; ++c)
      t.chunks[c].reset();
  };
  bool fits = true;
  std::unique_ptr<uint16_t[]> packed;
  try {
    indices_.resize(ns);
    for (size_t u = 0; u < ns && fits; ++u) {
      const double* v = scratch_.data() + u * na;
      const uint64_t h = block_hash(v, na);
      size_t k = count;
      for (auto [it, end] = t.intern.equal_range(h); it != end; ++it) {
        if (std::memcmp(t.block(it->second), v, na * sizeof(double)) == 0) {
          k = it->second;
          break;
        }
      }
      if (k == count) {  // a new block
        const size_t grown =
            ns * sizeof(uint16_t) + t.block_bytes(count + 1) - t.block_bytes(before);
        if (count == kMaxBlocks || packed_bytes + (count + 1 - before) * block_entry > allowed ||
            used + grown > t.budget) {
          fits = false;
          break;
        }
        std::unique_ptr<double[]>& chunk = t.chunks[count / Shared::kChunk];
        if (!chunk) chunk.reset(new double[Shared::kChunk * na]);
        std::memcpy(t.block(count), v, na * sizeof(double));
        t.intern.emplace(h, static_cast<uint32_t>(count));
        ++count;
      }
      indices_[u] = static_cast<uint16_t>(k);
    }
    if (fits) packed.reset(new uint16_t[ns]);
  } catch (...) {  // out of memory: the table as it was
    roll_back();
    throw;
  }
  if (fits) {
    std::memcpy(packed.get(), indices_.data(), ns * sizeof(uint16_t));
    t.bytes.store(used + ns * sizeof(uint16_t) + t.block_bytes(count) - t.block_bytes(before),
                  std::memory_order_relaxed);
    t.blocks.store(count, std::memory_order_release);
    out = {nullptr, packed.get()};
    t.packed[pair].store(packed.release(), std::memory_order_release);
    t.packed_rows.fetch_add(1, std::memory_order_relaxed);
    t.cached_rows.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  roll_back();
  if (used + dense_bytes > t.budget) return false;
  std::unique_ptr<double[]> row(new double[views_.size()]);
  std::memcpy(row.get(), scratch_.data(), dense_bytes);
  t.bytes.store(used + dense_bytes, std::memory_order_relaxed);
  out = {row.get(), nullptr};
  t.dense[pair].store(row.release(), std::memory_order_release);
  t.cached_rows.fetch_add(1, std::memory_order_relaxed);
  return true;
}

SimilarityRows::Row SimilarityRows::row(int32_t pair) {
  if (mode_ == NeighbourMode::Brute) {
    compute(pair, scratch_.data());
    return {scratch_.data(), nullptr};
  }
  check_id(pair, static_cast<int64_t>(views_.size()), "pair");
  Shared& t = *shared_;
  const auto p = static_cast<size_t>(pair);
  Row r{nullptr, t.packed[p].load(std::memory_order_acquire)};
  if (r.blocks != nullptr) return r;
  r.values = t.dense[p].load(std::memory_order_acquire);
  if (r.values == nullptr) build(p, r);
  return r;
}

const double* SimilarityRows::block(size_t k) const {
  return shared_->block(k);
}

const double* SimilarityRows::get(int32_t pair) {
  const Row r = row(pair);
  if (r.values != nullptr) return r.values;
  const size_t na = static_cast<size_t>(ms_.rows()), ns = views_.size() / na;
  for (size_t u = 0; u < ns; ++u)
    std::memcpy(scratch_.data() + u * na, block(r.blocks[u]), na * sizeof(double));
  return scratch_.data();
}

const double* SimilarityRows::scaled_blocks(double factor) {
  const size_t n = shared_ ? shared_->blocks.load(std::memory_order_acquire) : 0;
  const size_t na = static_cast<size_t>(ms_.rows());
  if (!(factor == scale_) || std::signbit(factor) != std::signbit(scale_)) {
    scale_ = factor;
    scaled_count_ = 0;
  }
  if (scaled_count_ < n) {
    scaled_.resize(n * na);
    for (size_t k = scaled_count_; k < n; ++k) {
      const double* v = block(k);
      for (size_t b = 0; b < na; ++b) scaled_[k * na + b] = factor * v[b];
    }
    scaled_count_ = n;
  }
  return scaled_.data();
}

void SimilarityRows::build_all() {
  if (mode_ != NeighbourMode::Index) return;
  const size_t smallest = views_.size() / static_cast<size_t>(ms_.rows()) * sizeof(uint16_t);
  Row r;
  for (size_t p = 0; p < views_.size() && table_bytes() + smallest <= budget_; ++p)
    if (!build(p, r)) return;
}

size_t SimilarityRows::cached_rows() const {
  return shared_ ? shared_->cached_rows.load(std::memory_order_relaxed) : 0;
}

size_t SimilarityRows::packed_rows() const {
  return shared_ ? shared_->packed_rows.load(std::memory_order_relaxed) : 0;
}

size_t SimilarityRows::distinct_blocks() const {
  return shared_ ? shared_->blocks.load(std::memory_order_relaxed) : 0;
}

size_t SimilarityRows::table_bytes() const {
  return shared_ ? shared_->bytes.load(std::memory_order_relaxed) : 0;
}

size_t SimilarityRows::memory_bytes() const {
  const size_t shared_bytes = shared_ ? table_bytes() + views_.size() * 2 * sizeof(void*) : 0;
  return shared_bytes + views_.capacity() * sizeof(PairView) +
         scratch_.capacity() * sizeof(double) + indices_.capacity() * sizeof(uint16_t) +
         scaled_.capacity() * sizeof(double);
}

}  // namespace xsq
