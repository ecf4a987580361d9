// Exact similarity neighbourhoods of state-action pairs (docs/algorithms.md and
// docs/similarity.md), for XSQ-Learning, QSLearning and QL-Smooth Observation.
//
// Pair ids: pair (s, b) has id s * |A| + b, the row-major index of the Q-table.
//
// The neighbourhood of a pair p at level L is the list of every OTHER pair q with f(p, q) >= L,
// with f(p, q), sorted by descending similarity and, among equal similarities, by ascending pair id
// (so it is deterministic). A step at threshold delta >= L walks the prefix with f >= delta.
//
// How a neighbourhood is found (NeighbourMode):
// - Index: candidates come from a radius search over the state features when the similarity
//   declares a radius bound R(L) (f >= L implies ||x(s) - x(u)|| <= R(L)); every action of every
//   candidate state is then evaluated with the exact similarity, in one batch call, and kept when
//   f >= L. Without a bound (or when R(L) is not finite) every pair is evaluated in one batch call.
//   The result is cached (below).
// - Brute: every call scans all |S||A| pairs through one batch call and sorts; nothing is cached.
//   This is the reference the index is tested against.
// Both modes compute each f(p, q) by the same similarity on the same features, and the contract of
// section 3 (determinism, a value independent of its batch) makes the values bit-identical, so an
// index neighbourhood equals the brute-force one exactly. The radius used is inflated by a relative
// 1e-9 (plus 1e-12 of the largest coordinate) so that rounding in the plugin's bound or in the
// distance computation cannot drop a pair; extra candidates are removed by the exact filter.
//
// The radius search is a uniform grid hash over (up to) the three state-feature coordinates of
// largest extent, with cells of side R(lowest level); a query visits the cells overlapping the
// query box (a superset, since |x_i - u_i| <= ||x - u||), then keeps the states within the
// inflated radius in all coordinates. No dependency; exact for any dimension.
//
// Stencil (index mode, neighbours.index = stencil or auto, with the environment's Lattice): when
// the similarity depends only on the offset between two cells and on the two actions, the lists of
// every interior state are the same (same pair offsets, same similarities), so one template per
// action serves them all and only the border states keep lists of their own. At construction the
// lists of a reference state (the centre cell, or a state whose box is full) give the template and
// its extent (lo_k, hi_k cells along dimension k); a state is interior when its box of the
// template's extent plus one cell on each side lies in the lattice and (a lattice with holes)
// holds a state on every cell with the reference's id offsets. The template is then verified,
// bit for bit, against the exact lists of sample interior states (the corners of the interior box,
// states on its faces next to the border, random ones: about 60, from a fixed seed); any
// difference (a similarity that is not translation-invariant, or feature differences that round
// differently from cell to cell) makes the stencil unavailable: `stencil` is then an error, `auto`
// keeps the lists. A step of an interior pair reads the template of its action (the same entries
// in the same order as its list: the same arithmetic, the same numbers); a border pair goes
// through the cache below, whose headers exist for the border pairs only. Memory: 4 bytes per
// state (its border slot, or interior) and 12 per template entry, instead of 12 bytes of headers
// per pair; the verification trusts its sample (documented in docs/performance.md).
//
// LSH (index mode, neighbours.index = lsh; docs/performance.md): approximate neighbourhoods for
// feature spaces where the grid hash cannot prune (it projects on three coordinates). Candidate
// states come from L hash tables (StateLsh: E2LSH, Datar, Immorlica, Indyk and Mirrokni 2004),
// each keyed by k bucketed random projections floor((a . x + b) / w) of the state features, with
// w = width * R(lowest) and a, b drawn from the project's Rng seeded by neighbours.lsh.seed: a
// state's candidates are the states sharing a bucket with it in at least one table. They then go
// through the same inflated-radius filter, the same exact similarity (one batch call) and the same
// sort as the exact index, so a list is the exact list minus the pairs of the states missed, with
// the same values in the same order. At construction the lists of a fixed sample of pairs (ids
// from the seed) are computed both ways; recall = found pairs / exact pairs with f >= lowest over
// the sample; below neighbours.lsh.min_recall (unless 0) the construction throws
// Error(InvalidArgument) naming the key, the recall and the limit. StateLsh finds the candidates
// within R(lowest) in one of two ways with the same result: with a lazy build (neighbours.build =
// lazy) a state's when it is first searched (its bucket in every table, each row once: a run pays
// only for the states it visits; memory 12 bytes per state per table at most, and 4 per state for
// the marks), with an eager build every state's at construction (a join bucket by bucket; memory 4
// bytes per candidate state found and 12 per state). A search at a lower level (a larger radius)
// goes to the grid (exact).
// Random projections need a finite radius bound at the lowest level (gaussian, inverse_distance).
// MinHash (neighbours.lsh.family minhash, or auto without a radius bound) needs a Jaccard bound
// J(level) (Similarity::jaccard_bound; jaccard with parts=state): the tables key each state's set
// of non-zero features (StateLsh's MinHash constructor), candidates pass J(lowest) by their bit
// sets (NonzeroSets), and the rest is as above. Without a radius bound but with a Jaccard bound,
// the exact index's candidates are the states whose sets pass J(level) (every state compared by
// its bit set), not every pair.
//
// Cache (index mode): a neighbourhood is built on the first visit of its pair (lazily), or for all
// pairs up front (build_all), and kept while the cache holds less than its byte budget
// (neighbours.cache_mb). Lists are stored relative to their pair (offsets q - p) and interned:
// pairs whose lists have the same offsets and bit-identical similarities share one stored copy (on
// a regular map with exactly representable feature differences, e.g. `cells` features, nearly every
// interior pair of an action shares one list). Memory: 12 bytes per stored neighbour (int32 offset
// + double similarity) plus about 40 bytes per distinct list for the intern table, within the
// budget; plus 12 bytes per pair of headers allocated zero-filled at construction (|S||A| * 12
// bytes: 8 read on every step, 4 (the level the list was built at, a float rounded up) only when
// building or asked below a level already built; a page becomes resident when a pair on it is
// first cached), plus one copy of the state and action features (8 * (|S| d_s + |A| d_a) bytes,
// shared with the grid) and the grid's index (4 bytes per state and 12 per non-empty cell). A list
// of 2^24 entries or more is never cached. Past the budget, neighbourhoods of pairs
// not cached are recomputed through the index on every visit (same values, slower). A cached list
// built at level L serves requests at every level >= L; a request below L is recomputed (not
// cached again).
//
// Errors: a similarity value that is NaN, infinite or outside [0, 1] is Error(Numeric) naming the
// similarity and the two pairs; errors of the similarity itself pass through. A failed build
// leaves the cache as it was. Not thread-safe: one object is used by one thread at a time (the
// agent that owns it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "xsq/core/environment.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/memory.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

enum class NeighbourMode { Index, Brute };
// neighbours.index: exact (lists per pair), stencil (a lattice's template, refused when it does
// not verify), auto (the stencil when it verifies, else lists).
// lsh (approximate candidates from locality-sensitive hashing, recall measured at creation).
enum class NeighbourIndex { Exact, Stencil, Auto, Lsh };
// The values of neighbours.mode: "index", "brute".
const std::vector<std::pair<std::string, NeighbourMode>>& neighbour_modes();
// Parses "index" / "brute"; Error(InvalidArgument) naming `key` and the choices.
NeighbourMode parse_neighbour_mode(const std::string& text, const std::string& key);
// The values of neighbours.index: "exact", "auto", "stencil", "lsh".
const std::vector<std::pair<std::string, NeighbourIndex>>& neighbour_indexes();
// Parses them; Error(InvalidArgument) naming `key` and the choices.
NeighbourIndex parse_neighbour_index(const std::string& text, const std::string& key);

// The Euclidean norm ||a - b|| over n coordinates: QL-Smooth's distance in the core (the library's
// choice for the norms of docs/algorithms.md; summed in coordinate order, then one sqrt).
double euclidean_distance(const double* a, const double* b, size_t n);

// Radius queries over the rows of a feature matrix (see the file comment). Holds the features
// (8 * |S| * d_s bytes: a copy, or shared with its owner) besides about 4 bytes per row and 12 per
// non-empty cell of index.
class StateGrid {
 public:
  // `cell` is the side of a grid cell (the radius queries will mostly use); it is raised where
  // needed to keep at most 2^20 cells per coordinate. A non-finite or non-positive cell makes a
  // single cell. The first form copies the features, the second shares them (not null) and, when
  // rows_per_cell > 0, raises the cell so that the box of the projected coordinates holds at most
  // about |S| / rows_per_cell cells (queries return the same rows whatever the cell).
  StateGrid(const Matrix& features, double cell);
  StateGrid(std::shared_ptr<const Matrix> features, double cell, double rows_per_cell = 0.0);
  // Appends to `out` (which is not cleared) every row u with ||x(u) - x(query)|| <= radius
  // (inflated as in the file comment), the query row itself included, in no particular order. A
  // radius that is not finite returns every row.
  void query(int32_t row, double radius, std::vector<int32_t>& out) const;
  // Bytes held: the features (counted even when shared) and the index; index_bytes(): the index.
  size_t memory_bytes() const;
  size_t index_bytes() const;

 private:
  std::shared_ptr<const Matrix> x_;  // owned or shared, so that the grid may move with its owner
  std::vector<int> dims_;            // projected coordinates, at most 3
  std::vector<double> origin_;       // per projected coordinate: its minimum
  std::vector<int64_t> ncells_;
  double cell_ = 0.0;
  double abs_eps_ = 0.0;
  std::vector<uint64_t> keys_;   // sorted, one per non-empty cell
  std::vector<uint32_t> begin_;  // keys_.size() + 1 offsets into order_
  std::vector<int32_t> order_;   // rows sorted by cell key, then id
  uint64_t key_of(const int64_t* c) const;
};

// neighbours.lsh.family: which hash family finds the candidates. auto: projections when the
// similarity has a finite radius bound at the lowest level, else MinHash when it has a Jaccard
// bound (Similarity::jaccard_bound), else none (refused).
enum class LshFamily { Auto, Projection, MinHash };
// The values of neighbours.lsh.family: "auto", "projection", "minhash".
const std::vector<std::pair<std::string, LshFamily>>& lsh_families();
LshFamily parse_lsh_family(const std::string& text, const std::string& key);

// The neighbours.lsh.* parameters (their defaults).
struct LshParams {
  LshFamily family = LshFamily::Auto;
  int tables = 40;           // L hash tables
  int projections = 10;      // k bucketed projections per table key (family projection)
  int rows = 0;              // r MinHash values per table key (family minhash; 0: minhash_rows)
  double width = 4.0;        // bucket width w as a multiple of R(lowest)
  uint64_t seed = 1;         // the projections' stream
  double min_recall = 0.99;  // refused below this measured recall (0: never)
  int sample = 256;          // pairs whose exact and approximate lists are compared
  // Not a neighbours.lsh key: true with neighbours.build = eager (every state's candidates found
  // at construction, StateLsh's join), false with lazy (per-state queries).
  bool join = false;
};

// The sets of non-zero features of a feature matrix's rows, as bits (one a column, 64 columns a
// word: 8 bytes a row per 64 columns): Jaccard indexes by popcounts, the same values as
// nonzero_jaccard of the rows (the same two integers divided).
class NonzeroSets {
 public:
  explicit NonzeroSets(const Matrix& features);
  double jaccard(int32_t u, int32_t v) const {
    const uint64_t* a = bits_.data() + static_cast<size_t>(u) * words_;
    const uint64_t* b = bits_.data() + static_cast<size_t>(v) * words_;
    uint64_t inter = 0, uni = 0;
    for (size_t w = 0; w < words_; ++w) {
      inter += static_cast<uint64_t>(__builtin_popcountll(a[w] & b[w]));
      uni += static_cast<uint64_t>(__builtin_popcountll(a[w] | b[w]));
    }
    return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
  }
  // The set bits of row u (its non-zero columns), words() words.
  const uint64_t* row(int32_t u) const { return bits_.data() + static_cast<size_t>(u) * words_; }
  size_t words() const { return words_; }
  size_t bytes() const { return bits_.capacity() * sizeof(uint64_t); }

 private:
  std::vector<uint64_t> bits_;
  size_t words_ = 1;
};

// MinHash's automatic rows per key for `tables` tables and the lowest Jaccard bound `jaccard` in
// (0, 1]: the largest r <= 16 with 1 - (1 - J^r)^L >= 0.995 (a pair at the bound shares a key in
// some table with that chance), at least 1.
int minhash_rows(int tables, double jaccard);

// A StateLsh query's scratch (marks of the rows already seen): one per thread that queries, so
// that a StateLsh itself is read-only after construction.
struct LshScratch {
  std::vector<uint32_t> mark;  // per row: the last query that saw it
  uint32_t epoch = 0;
  std::vector<int32_t> rows;  // the query's bucket rows
  size_t bytes() const { return (mark.capacity() + rows.capacity()) * sizeof(uint32_t); }
};

// Candidate rows from L tables of E2LSH buckets (see the file comment). Two ways to find them,
// with the same candidate set (a row sharing a bucket with the query row in some table and within
// the radius, the same arithmetic for the distance):
// - queries (params.join false, for lazy builds): per table the rows sorted by bucket, the buckets'
//   offsets and each row's bucket; a query reads the row's bucket in every table and keeps each
//   row once (marks in the caller's LshScratch). Holds at most 12 bytes per row per table.
// - a join (params.join true, for eager builds) at construction: table by table, the rows sorted by
//   bucket with their features copied in that order, every pair of rows in one bucket within the
//   radius is kept unless an earlier table had them in one bucket too (so each pair once, no marks
//   needed), and the pairs become a list per row. Holds 4 bytes per candidate (both ends of a
//   pair), 8 per row and 4 per row (the first table's order); while constructing, 4 bytes per row
//   per table (the keys), 8 d per row and 8 per pair found.
// Shares the features. Read-only after construction (const queries may run on several threads,
// each with its own LshScratch).
class StateLsh {
 public:
  // `radius` (finite, > 0) sets the bucket width w = width * radius and the largest radius served
  // (inflated as the grid's).
  StateLsh(std::shared_ptr<const Matrix> features, double radius, const LshParams& params);
  // MinHash (Broder 1997; bands of r values as in Leskovec, Rajaraman and Ullman, Mining of
  // Massive Datasets, 3.4): a row's set is Z(x) = { i : x_i != 0 }; table t's key combines the r
  // minima over Z of r hash functions of the column index (splitmix64 of a seeded value, so the
  // same on every platform; all empty sets share every key); a candidate shares a key in some
  // table and has nonzero_jaccard >= `jaccard` (in (0, 1]) with the query row, which sets the
  // lowest bound served. `rows` = params.rows, or minhash_rows(tables, jaccard) when 0.
  // `sets` (not null) are the features' NonzeroSets, which the hashes and the filter read: shared
  // with the caller's exact prefilter, and counted by the caller, not by index_bytes().
  struct MinHashTag {};
  StateLsh(std::shared_ptr<const Matrix> features, MinHashTag, double jaccard,
           const LshParams& params, std::shared_ptr<const NonzeroSets> sets);
  // Whether query() can serve `bound`: a radius at most the construction's (projections), a
  // Jaccard bound at least the construction's (MinHash).
  bool covers(double bound) const;
  bool minhash() const { return minhash_; }
  int rows_per_key() const { return rows_; }
  // Appends to `out` (not cleared) every row sharing a bucket with `row` in some table and within
  // `radius` of it (inflated as the grid's; MinHash: with a Jaccard index >= `radius`, the bound),
  // the row itself included, each once, in no particular order. Error(InvalidArgument) unless
  // covers(radius), Error(OutOfRange) naming a row outside [0, rows). The form without a scratch
  // allocates one (marks for every row).
  void query(int32_t row, double radius, std::vector<int32_t>& out, LshScratch& scratch) const;
  void query(int32_t row, double radius, std::vector<int32_t>& out) const;
  bool join() const { return join_; }
  size_t index_bytes() const;
  // The rows in the first table's bucket order (neighbouring rows mostly close in feature space:
  // an eager build visits them in this order, so consecutive queries share their candidates).
  const int32_t* locality_order() const { return order_.data(); }

 private:
  std::shared_ptr<const Matrix> x_;
  size_t n_ = 0;
  size_t tables_ = 0;
  bool join_ = false;
  bool minhash_ = false;
  int rows_ = 0;          // MinHash values per key
  double jaccard_ = 1.0;  // MinHash: the lowest bound served (the join's pairs were kept at it)
  std::shared_ptr<const NonzeroSets> sets_;  // MinHash: the rows' sets, for the keys and filter
  // Sets n_ and tables_ from the features and params.tables, refusing sizes the tables cannot hold.
  void size_tables(const LshParams& params);
  // Sorts the rows by their keys table by table and builds the queries' buckets or the join.
  void build_tables(const std::vector<uint32_t>& keys, double limit);
  double abs_eps_ = 0.0;
  double radius_ = 0.0;         // the inflated radius served (the join's pairs were kept at it)
  std::vector<int32_t> order_;  // rows sorted by bucket, then id: queries per table, join table 0
  // queries
  std::vector<uint32_t> position_;   // per table (n_ each): the bucket index of each row
  std::vector<uint32_t> buckets_;    // per table: offsets of its buckets into its order_ slice
  std::vector<size_t> table_begin_;  // tables_ + 1 offsets into buckets_
  // join
  std::vector<size_t> begin_;  // n_ + 1 offsets into cand_
  std::vector<int32_t> cand_;  // per row: itself, then its candidates
};

// A borrowed view of one neighbourhood: valid until the next call on the object that returned it.
// Entry i is pair base + offsets[i] with similarity sims[i] (descending).
struct NeighbourList {
  const int32_t* offsets = nullptr;  // pair id minus base
  const double* sims = nullptr;
  size_t size = 0;
  int32_t base = 0;  // the pair whose neighbourhood this is
  int32_t id(size_t i) const { return base + offsets[i]; }
};

class PairNeighbourhoods {
 public:
  // Copies the features. `lowest` is the lowest level that will be asked (it sets the grid cell);
  // cache_bytes bounds the arena. Throws Error(InvalidArgument) when the feature matrices are empty
  // or `similarity` is null. With `index` stencil or auto (index mode) and a `lattice` (borrowed
  // during the call), builds and verifies the stencil (file comment): `stencil` throws
  // Error(InvalidArgument) naming neighbours.index and the reason when it is unavailable (no
  // lattice, a lattice that does not match the states, a similarity without a finite radius
  // bound, no interior state, a failed verification),
  // `auto` keeps lists then (stencil_note() says why).
  PairNeighbourhoods(const Matrix& state_features, const Matrix& action_features,
                     std::shared_ptr<const Similarity> similarity, NeighbourMode mode,
                     double lowest, size_t cache_bytes,
                     NeighbourIndex index = NeighbourIndex::Exact, const Lattice* lattice = nullptr,
                     const LshParams& lsh = LshParams());
  // With `index` lsh: the recall measured at construction (1 when the sample holds no pair above
  // the lowest level; -1 without lsh or without a sample) and a summary (parameters, recall).
  double lsh_recall() const { return lsh_recall_; }
  const std::string& lsh_note() const { return lsh_note_; }
  bool lsh() const { return lsh_ != nullptr; }
  // With `index` lsh: whether StateLsh joined every pair at construction (LshParams::join).
  bool lsh_join() const { return lsh_ != nullptr && lsh_->join(); }

  // The neighbourhood of `pair` at `level` (index: cached or computed; brute: scanned). A cached
  // list is prefetched when its first similarity is >= `walk` (the caller will walk it).
  NeighbourList get(int32_t pair, double level, double walk = 0.0) {
    check_id(pair, int64_t{num_states()} * num_actions(), "pair");
    return get_valid(pair, level, walk);
  }
  // get() of a pair id known to be in range (an agent's step computes it from checked ids).
  NeighbourList get_valid(int32_t pair, double level, double walk = 0.0) {
    // Inline: the cached list at a level it serves, the case of nearly every step.
    if (mode_ == NeighbourMode::Index) {
      auto p = static_cast<size_t>(pair);
      if (stencil_) {
        const int32_t s = state_of(pair);
        const int32_t b = pair - s * na_;
        const int32_t slot = slot_[static_cast<size_t>(s)];
        if (slot < 0) {  // interior: the template of action b
          if (!(level >= tmpl_level_)) return get_uncached(pair, level);
          const uint32_t begin = tmpl_begin_[static_cast<size_t>(b)];
          const uint32_t count = tmpl_begin_[static_cast<size_t>(b) + 1] - begin;
          return {tmpl_offs_.data() + begin, tmpl_sims_.data() + begin, count, pair};
        }
        p = static_cast<size_t>(slot) * static_cast<size_t>(na_) + static_cast<size_t>(b);
      }
      const uint64_t h = ~headers_[p];
      if (h != kNone && (level >= max_level_ || levels_[p] <= level)) {
        const uint64_t begin = h >> 24;
        const auto count = static_cast<uint32_t>(h & ((uint64_t{1} << 24) - 1));
        const int32_t* offs = offs_.data() + begin;
        const double* sims = sims_.data() + begin;
        // Ask for the whole list at once (it is walked right after the caller's other loads),
        // unless the walk stops at its first entry.
        if (count > 0 && sims[0] >= walk) {
          for (uint32_t i = 0; i < count; i += 16) __builtin_prefetch(offs + i);
          for (uint32_t i = 0; i < count; i += 8) __builtin_prefetch(sims + i);
        }
        return {offs, sims, count, pair};
      }
    }
    return get_uncached(pair, level);
  }
  // Builds and caches the neighbourhood of every pair at `level` while the budget allows (index
  // mode; brute mode does nothing).
  void build_all(double level);

  // The reference: scans all pairs (one batch call); results in ids/sims, sorted.
  void scan(int32_t pair, double level, std::vector<int32_t>& ids, std::vector<double>& sims);
  // Through the index (radius search when there is a bound; else, with a Jaccard bound, the states
  // whose non-zero sets pass it; else a scan; with lsh the hashed candidates), not cached.
  void search(int32_t pair, double level, std::vector<int32_t>& ids, std::vector<double>& sims);

  // The cache's per-pair headers (index mode; null in brute mode): a step may prefetch those of
  // the pairs it will probably look up next.
  // Null with a stencil (the headers are the border pairs' only).
  const uint64_t* header_data() const { return stencil_ ? nullptr : headers_.data.get(); }
  // Whether the stencil serves the interior states; why not (or a summary of it).
  bool stencil() const { return stencil_; }
  const std::string& stencil_note() const { return stencil_note_; }
  // With a stencil: states served by lists of their own, template entries (all actions).
  size_t border_states() const { return border_states_; }
  size_t template_entries() const { return tmpl_offs_.size(); }
  NeighbourMode mode() const { return mode_; }
  // True when searches use the radius bound.
  bool uses_radius() const { return grid_ != nullptr; }
  // True when searches use the Jaccard bound (it has one, and no radius bound or MinHash LSH).
  bool uses_jaccard() const {
    return sets_ != nullptr && (grid_ == nullptr || (lsh_ != nullptr && lsh_->minhash()));
  }
  int32_t num_states() const { return static_cast<int32_t>(xs_->rows()); }
  int32_t num_actions() const { return static_cast<int32_t>(ms_.rows()); }
  size_t cached_pairs() const { return cached_pairs_; }
  // Entries stored (shared lists once) and lists stored.
  size_t cached_entries() const { return offs_.size(); }
  size_t distinct_lists() const { return distinct_lists_; }
  // Bytes held: arena, intern table, headers (allocated, zeroed pages are only made resident
  // when written), the feature copies and the grid's index.
  size_t memory_bytes() const;
  // Similarity evaluations done so far (by searches and scans).
  uint64_t evaluations() const { return evaluations_; }

 private:
  // get() of a list not cached at `level` (index mode: searched, then cached when it may be) or
  // of brute mode (scanned).
  NeighbourList get_uncached(int32_t pair, double level);
  void finish(int32_t pair, double level, std::vector<int32_t>& ids, std::vector<double>& sims);
  void evaluate_candidates(int32_t pair);
  // Builds the stencil over `lattice` at `lowest`; the reason when it is unavailable, else empty.
  std::string try_stencil(const Lattice& lattice, double lowest);
  // pair / |A| by a multiplication (Lemire, Kaser and Kurz, "Faster remainder by direct
  // computation", 2019: exact for every 32-bit dividend and divisor > 1).
  int32_t state_of(int32_t pair) const {
    if (na_ == 1) return pair;
    return static_cast<int32_t>(
        (static_cast<__uint128_t>(na_magic_) * static_cast<uint32_t>(pair)) >> 64);
  }
  // The header of `pair` (its own, or its border slot's); SIZE_MAX for an interior pair.
  size_t header_index(int32_t pair) const;
  const std::vector<PairView>& all_views();
  PairView view(int32_t pair) const;

  // Zero-filled by calloc, so that the pages of a large table are made resident only when first
  // written (an agent on 10^6 states is created without touching its 128 MB of headers).
  template <class T>
  struct ZeroedArray {
    static_assert(std::is_trivially_copyable<T>::value, "calloc'd elements must be trivial");
    struct Free {
      void operator()(T* p) const { std::free(p); }
    };
    std::unique_ptr<T[], Free> data;
    size_t size = 0;
    void allocate(size_t n) {
      data.reset(static_cast<T*>(std::calloc(n, sizeof(T))));
      if (data == nullptr && n > 0) throw std::bad_alloc();
      advise_huge_pages(data.get(), n * sizeof(T));  // calloc'd pages are not written yet
      size = n;
    }
    T& operator[](size_t i) const { return data[i]; }
  };

  std::shared_ptr<const Matrix> xs_;  // shared with the grid
  Matrix ms_;
  std::shared_ptr<const Similarity> f_;
  NeighbourMode mode_;
  size_t budget_;
  std::unique_ptr<StateGrid> grid_;
  std::unique_ptr<StateLsh> lsh_;  // neighbours.index = lsh: the searches' candidates
  // With a Jaccard bound and no radius search: the states' non-zero sets, which the exact
  // prefilter (and MinHash's filter) compares.
  std::shared_ptr<const NonzeroSets> sets_;
  double lsh_recall_ = -1.0;
  std::string lsh_note_;
  void build_lsh(double lowest, const LshParams& params);
  // The candidate states of state s at `bound` (a radius, or a Jaccard bound with `jaccard`) into
  // states_ (kept for the actions of one state), then the batch of their pairs but `pair`.
  void candidates(int32_t pair, double bound, bool jaccard);
  // cache: per pair one 8-byte header, stored complemented: ~(begin (40 bits) | count (24 bits)),
  // 0 (kNone once complemented) when not cached; the level each list was built at (0.0 until it
  // is) is read only when a request is below max_level_ (never, when the levels asked do not
  // decrease, as an agent's do).
  static constexpr uint64_t kNone = ~uint64_t{0};
  ZeroedArray<uint64_t> headers_;
  ZeroedArray<float> levels_;  // rounded up: a list serves a request only at or above its level
  double max_level_ = -1.0;
  std::vector<int32_t> offs_;
  std::vector<double> sims_;
  std::unordered_multimap<uint64_t, uint64_t> intern_;  // content hash -> begin
  size_t cached_pairs_ = 0;
  size_t distinct_lists_ = 0;
  bool store(int32_t pair, size_t header, double level);
  // stencil
  bool stencil_ = false;
  std::string stencil_note_;
  int32_t na_ = 1;
  uint64_t na_magic_ = 0;             // ceil(2^64 / |A|) (|A| > 1)
  std::vector<int32_t> slot_;         // per state: -1 interior, else its border slot
  std::vector<int32_t> tmpl_offs_;    // per action b, from tmpl_begin_[b]: pair offsets
  std::vector<double> tmpl_sims_;     // and similarities (the reference state's lists)
  std::vector<uint32_t> tmpl_begin_;  // |A| + 1
  double tmpl_level_ = 0.0;
  size_t border_states_ = 0;
  // scratch
  std::vector<PairView> all_views_;
  std::vector<PairView> batch_;
  std::vector<int32_t> batch_ids_;
  std::vector<double> values_;
  std::vector<int32_t> states_;  // the grid's answer for states_row_ at states_radius_
  LshScratch lsh_scratch_;       // this object's (one thread's) StateLsh queries
  int32_t states_row_ = -1;
  double states_radius_ = 0.0;
  std::vector<std::pair<double, int32_t>> sorted_;
  std::vector<int32_t> out_ids_;
  std::vector<double> out_sims_;
  uint64_t evaluations_ = 0;
};

// QSLearning's dense rows: for a pair p, f(p, q) for every pair q (|S||A| values, with the entry
// of p itself exactly 1). Index mode caches a row per visited pair while the cache holds less than
// cache_bytes; brute mode recomputes on every call. Values are checked as in PairNeighbourhoods; a
// failed computation leaves the cache as it was.
//
// Packed rows: a row is the |S| blocks of |A| values of the pairs (u, 0..|A|-1). On a grid few
// blocks differ (they depend on the distance from s to u; scenario 3: 3,336 distinct blocks in the
// whole table, at most 246 in a row), so the table interns each distinct block once (exactly: by
// bit pattern) and stores a row as |S| uint16 block indices (702 bytes for scenario 3 instead of
// 22 KB). A row is stored packed while the packed rows with all the blocks (|A| doubles and an
// intern entry of about 40 bytes each) take at most one dense row more than those rows as doubles,
// and the table has room for its new blocks (at most kMaxBlocks); else as |S||A| doubles (so a
// similarity whose values barely repeat wastes at most one row's bytes). Both forms hold the same
// values bit for bit. The bytes counted against the budget (table_bytes()) are the rows as stored,
// the blocks (in chunks of 256) and their intern entries. An agent also keeps its own copy of the
// blocks scaled by alpha (scaled_blocks()).
//
// Index mode's cache is one read-only table shared by every SimilarityRows of the process built
// with the same similarity object (the same shared_ptr target), bit-identical features and the same
// budget: the runs of an experiment (which share one similarity per name and parameters) and
// their threads build each row once. A row is published atomically once complete (after the blocks
// it uses); the values are those any agent would compute (the similarity contract: deterministic,
// independent of the batch), so sharing changes no result. The table lives as long as an agent
// using it and as long as its similarity instance (so that runs one after the other share it too);
// it is freed when an agent using it, or a later SimilarityRows, finds the instance gone.
class SimilarityRows {
 public:
  // Blocks a table holds at most (uint16 indices).
  static constexpr size_t kMaxBlocks = size_t{1} << 16;
  // One row as stored: `values` (|S||A| doubles) or `blocks` (per state u, the index of the block
  // of the pairs (u, b), whose values are block(index) and, scaled, scaled_blocks()); the other is
  // null. Borrowed: valid until the next call (a cached row: as long as the object).
  struct Row {
    const double* values = nullptr;
    const uint16_t* blocks = nullptr;
  };

  SimilarityRows(const Matrix& state_features, const Matrix& action_features,
                 std::shared_ptr<const Similarity> similarity, NeighbourMode mode,
                 size_t cache_bytes);
  ~SimilarityRows();
  SimilarityRows(const SimilarityRows&) = default;
  SimilarityRows& operator=(const SimilarityRows&) = default;
  // The row of `pair` as |S||A| doubles (a packed row is unpacked). Borrowed: valid until the next
  // call.
  const double* get(int32_t pair);
  // The row of `pair` as stored (computed into doubles when not cached).
  Row row(int32_t pair);
  // The |A| values of block k, for k below a block index of a row this object returned.
  const double* block(size_t k) const;
  // factor * v for every value v of every block of the table (block k at [k |A|, (k + 1) |A|)),
  // one multiplication each, covering every block index of the rows returned so far. Kept by this
  // object: extended as the table grows, recomputed when the factor changes. Borrowed: valid
  // until the next call.
  const double* scaled_blocks(double factor);
  void compute(int32_t pair, double* out);
  void build_all();
  size_t num_pairs() const { return views_.size(); }
  // Rows cached in the (shared) table, of which packed.
  size_t cached_rows() const;
  size_t packed_rows() const;
  // Distinct blocks in the shared table.
  size_t distinct_blocks() const;
  // Bytes of the shared table counted against the budget (see above).
  size_t table_bytes() const;
  // Bytes held: the shared table, its two row pointers per pair, and this object's own (pair views,
  // scratch row, scaled blocks).
  size_t memory_bytes() const;

 private:
  Matrix xs_, ms_;
  std::shared_ptr<const Similarity> f_;
  NeighbourMode mode_;
  size_t budget_;
  std::vector<PairView> views_;
  std::vector<double> scratch_;
  std::vector<uint16_t> indices_;  // scratch for packing
  std::vector<double> scaled_;
  size_t scaled_count_ = 0;  // blocks in scaled_
  double scale_ = 0.0;
  struct Shared;
  std::shared_ptr<Shared> shared_;  // index mode
  bool build(size_t pair, Row& out);
  bool store(size_t pair, Row& out);
  static std::mutex& registry_mutex();
  static std::vector<std::shared_ptr<Shared>>& registry();
  static void prune_registry();  // under registry_mutex()
};

// Throws Error(Numeric) unless every values[i] is in [0, 1] (so not NaN), naming the similarity
// and the two pairs: `pair` and others[i] (others == nullptr: pair id i), as (state, action) of a
// table with num_actions columns.
void check_similarity_values(const Similarity& f, int32_t pair, const int32_t* others,
                             const double* values, size_t n, int32_t num_actions);

}  // namespace xsq
