// What the similarity-based algorithms share: the similarity function a configuration names and
// the options of their neighbourhood searches (the similarity.* and neighbours.* keys).
#include <string>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/propagation.hpp"

namespace xsq {

namespace {
const std::vector<std::pair<std::string, bool>>& build_choices() {
  static const std::vector<std::pair<std::string, bool>> table = {{"lazy", false}, {"eager", true}};
  return table;
}
}  // namespace

bool parse_neighbour_build(const std::string& text) {
  return parse_choice(key_choice_what("neighbours.build"), text, build_choices());
}

size_t cache_mb_to_bytes(double mb) {
  return static_cast<size_t>(mb * 1048576.0);
}

NeighbourOptions neighbour_options_from_config(const Config& cfg) {
  NeighbourOptions o;
  o.mode = parse_neighbour_mode(cfg.get_string("neighbours.mode"), "neighbours.mode");
  o.cache_bytes = cache_mb_to_bytes(cfg.checked_double("neighbours.cache_mb"));
  o.eager = parse_neighbour_build(cfg.get_string("neighbours.build"));
  return o;
}

namespace {
LshParams lsh_params_from(const std::string& family, int64_t rows, int64_t tables,
                          int64_t projections, double width, int64_t seed, double min_recall,
                          int64_t sample) {
  LshParams p;
  p.family = parse_lsh_family(family, "neighbours.lsh.family");
  p.rows = static_cast<int>(rows);
  p.tables = static_cast<int>(tables);
  p.projections = static_cast<int>(projections);
  p.width = width;
  p.seed = static_cast<uint64_t>(seed);
  p.min_recall = min_recall;
  p.sample = static_cast<int>(sample);
  return p;
}
}  // namespace

LshParams lsh_params_defaults() {
  return lsh_params_from(
      key_default_string("neighbours.lsh.family"), key_default_int("neighbours.lsh.rows"),
      key_default_int("neighbours.lsh.tables"), key_default_int("neighbours.lsh.projections"),
      key_default_double("neighbours.lsh.width"), key_default_int("neighbours.lsh.seed"),
      key_default_double("neighbours.lsh.min_recall"), key_default_int("neighbours.lsh.sample"));
}

NeighbourOptions xsq_neighbour_options(const AgentContext& c) {
  NeighbourOptions o = neighbour_options_from_config(c.cfg);
  o.index = parse_neighbour_index(c.cfg.get_string("neighbours.index"), "neighbours.index");
  o.lsh = lsh_params_from(
      c.cfg.get_string("neighbours.lsh.family"), c.cfg.checked_int("neighbours.lsh.rows"),
      c.cfg.checked_int("neighbours.lsh.tables"), c.cfg.checked_int("neighbours.lsh.projections"),
      c.cfg.checked_double("neighbours.lsh.width"), c.cfg.checked_int("neighbours.lsh.seed"),
      c.cfg.checked_double("neighbours.lsh.min_recall"),
      c.cfg.checked_int("neighbours.lsh.sample"));
  if (o.index != NeighbourIndex::Exact) {
    std::optional<Lattice> l = c.env.lattice();
    if (l) o.lattice = std::make_shared<const Lattice>(std::move(*l));
  }
  return o;
}

void append_parameters(const NeighbourOptions& o, std::vector<std::pair<std::string, Value>>& out) {
  out.emplace_back("neighbours.mode", std::string(choice_name(neighbour_modes(), o.mode)));
  out.emplace_back("neighbours.cache_mb", static_cast<double>(o.cache_bytes) / 1048576.0);
  out.emplace_back("neighbours.build", std::string(choice_name(build_choices(), o.eager)));
}

void append_lsh_parameters(const LshParams& p, std::vector<std::pair<std::string, Value>>& out) {
  out.emplace_back("neighbours.lsh.tables", static_cast<int64_t>(p.tables));
  out.emplace_back("neighbours.lsh.projections", static_cast<int64_t>(p.projections));
  out.emplace_back("neighbours.lsh.width", p.width);
  out.emplace_back("neighbours.lsh.seed", static_cast<int64_t>(p.seed));
  out.emplace_back("neighbours.lsh.min_recall", p.min_recall);
  out.emplace_back("neighbours.lsh.sample", static_cast<int64_t>(p.sample));
  out.emplace_back("neighbours.lsh.family", std::string(choice_name(lsh_families(), p.family)));
  out.emplace_back("neighbours.lsh.rows", static_cast<int64_t>(p.rows));
}

std::shared_ptr<const Similarity> similarity_from_config(const std::string& algorithm,
                                                         const Config& cfg,
                                                         const SimilarityFactory& similarities) {
  const std::string name = cfg.get_string("similarity");
  const std::string params = cfg.get_string("similarity.params");
  if (!similarities)
    fail(ErrorCode::UnknownName, "algorithm '" + algorithm +
                                     "' needs a similarity function, but no similarity plugins "
                                     "are available (configuration key 'similarity' = '" +
                                     name + "')");
  std::shared_ptr<Similarity> f;
  try {
    f = similarities(name, params);
  } catch (const Error& e) {
    fail(e.code(), "configuration key 'similarity' = '" + name + "' (similarity.params '" + params +
                       "'): " + e.what());
  }
  if (!f)
    fail(ErrorCode::UnknownName,
         "configuration key 'similarity': no similarity function '" + name + "'");
  return f;
}

// Read by QSLearning and XSQ-Learning (similarity.*) and by the agents that search neighbourhoods
// (neighbours.*: QL-Smooth Observation, QSLearning, XSQ-Learning).
XSQ_REGISTER_KEYS(
    400,
    {
        {"similarity", ValueType::String, std::string("inverse_distance"),
         "similarity plugin name"},
        {"similarity.params", ValueType::String, std::string(""),
         "plugin parameters, key=value;key=value"},
        {"neighbours.mode", ValueType::String, std::string("index"),
         "index (radius search where the plugin has a bound) or brute (scan every pair)",
         std::nullopt, choice_names(neighbour_modes())},
        {"neighbours.cache_mb", ValueType::Double, 256.0,
         "memory bound of an agent's neighbourhood cache in MiB, in [0, 1048576]; past it, "
         "neighbourhoods are recomputed on each visit",
         Range::closed(0, 1048576)},
        {"neighbours.index", ValueType::String, std::string("exact"),
         "XSQ's neighbourhood index: exact (a list per pair), stencil (one template for the "
         "interior states of the environment's lattice, verified at creation; an error when it "
         "does not hold), auto (stencil when it verifies, else exact; same numbers) or lsh "
         "(approximate: candidates from locality-sensitive hashing, recall measured at creation)",
         std::nullopt, choice_names(neighbour_indexes())},
        {"neighbours.lsh.tables", ValueType::Int, int64_t{40},
         "lsh: hash tables L (more: higher recall, more memory and build time), in [1, 1024]",
         Range::closed(1, 1024)},
        {"neighbours.lsh.projections", ValueType::Int, int64_t{10},
         "lsh: bucketed random projections k per table key (more: fewer candidates, lower "
         "recall), in [1, 64]",
         Range::closed(1, 64)},
        {"neighbours.lsh.width", ValueType::Double, 4.0,
         "lsh: bucket width as a multiple of the radius bound R(lowest threshold), > 0 (wider: "
         "higher recall, more candidates)",
         Range::above(0)},
        {"neighbours.lsh.seed", ValueType::Int, int64_t{1},
         "lsh: seed of the projections and of the recall sample (the same seed gives the same "
         "lists)",
         Range::at_least(0)},
        {"neighbours.lsh.min_recall", ValueType::Double, 0.99,
         "lsh: creation fails when the recall measured on the sample is below this, in [0, 1] "
         "(0: never)",
         Range::closed(0, 1)},
        {"neighbours.lsh.sample", ValueType::Int, int64_t{256},
         "lsh: pairs whose exact and hashed neighbourhoods are compared at creation, in [0, "
         "100000] (0: no measurement; needs min_recall = 0)",
         Range::closed(0, 100000)},
        {"neighbours.lsh.family", ValueType::String, std::string("auto"),
         "lsh: the hash family: projection (random projections, for a similarity with a radius "
         "bound: gaussian, inverse_distance), minhash (for one with a Jaccard bound: jaccard "
         "with parts=state) or auto (projection when there is a finite radius bound, else "
         "minhash)",
         std::nullopt, choice_names(lsh_families())},
        {"neighbours.lsh.rows", ValueType::Int, int64_t{0},
         "lsh minhash: MinHash values r per table key, in [0, 64] (0: the largest r <= 16 with "
         "which a pair at the lowest Jaccard bound shares a key with chance >= 0.995)",
         Range::closed(0, 64)},
        {"neighbours.build", ValueType::String, std::string("lazy"),
         "lazy (a neighbourhood is built on its pair's first visit) or eager (all at creation)",
         std::nullopt, choice_names(build_choices())},
    })

}  // namespace xsq
