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

NeighbourOptions xsq_neighbour_options(const AgentContext& c) {
  NeighbourOptions o = neighbour_options_from_config(c.cfg);
  o.index = parse_neighbour_index(c.cfg.get_string("neighbours.index"), "neighbours.index");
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
         "does not hold) or auto (stencil when it verifies, else exact); same numbers",
         std::nullopt, choice_names(neighbour_indexes())},
        {"neighbours.build", ValueType::String, std::string("lazy"),
         "lazy (a neighbourhood is built on its pair's first visit) or eager (all at creation)",
         std::nullopt, choice_names(build_choices())},
    })

}  // namespace xsq
