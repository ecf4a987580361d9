#include "xsq/core/algorithm_registry.hpp"

#include <algorithm>
#include <cstdlib>
#include <set>

#include "xsq/core/choice.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/propagation.hpp"

namespace xsq {

namespace {
std::vector<AlgorithmSpec>& registered() {
  static std::vector<AlgorithmSpec> specs;
  return specs;
}
bool registry_built = false;
}  // namespace

bool register_algorithm(AlgorithmSpec spec) {
  if (registry_built) std::abort();  // a registration after main started: a programming error
  if (!spec.keys.empty()) register_key_group(KeyGroup{algorithm_key_rank(spec.section), spec.keys});
  registered().push_back(std::move(spec));
  return true;
}

const std::vector<AlgorithmSpec>& algorithms() {
  static const std::vector<AlgorithmSpec> sorted = [] {
    registry_built = true;
    std::vector<AlgorithmSpec> v = registered();
    std::sort(v.begin(), v.end(), [](const AlgorithmSpec& a, const AlgorithmSpec& b) {
      return a.section != b.section ? a.section < b.section : a.name < b.name;
    });
    std::set<std::string> seen;
    for (const auto& a : v)
      if (!seen.insert(a.name).second)
        fail(ErrorCode::Internal, "algorithm '" + a.name + "' is registered twice");
    return v;
  }();
  return sorted;
}

const AlgorithmSpec* find_algorithm(const std::string& name) {
  for (const auto& a : algorithms())
    if (a.name == name) return &a;
  return nullptr;
}

std::string algorithm_display_name(const std::string& name) {
  const AlgorithmSpec* a = find_algorithm(name);
  return a != nullptr ? a->display_name : name;
}

const std::vector<std::string>& agent_algorithms() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& a : algorithms()) v.push_back(a.name);
    return v;
  }();
  return names;
}

std::shared_ptr<const Similarity> AgentContext::similarity() const {
  return similarity_from_config(algorithm, cfg, similarities);
}

std::unique_ptr<Agent> make_agent(const std::string& algorithm, const Environment& env,
                                  const Config& cfg, const SimilarityFactory& similarities) {
  const AlgorithmSpec* spec = find_algorithm(algorithm);
  if (spec == nullptr)
    fail_unknown_choice(ErrorCode::UnknownName, "algorithm", algorithm, agent_algorithms());
  const double alpha = cfg.checked_double("alpha");
  const double gamma = cfg.checked_double("gamma");
  const AgentContext context{
      spec->name, env, cfg, similarities, alpha, gamma, epsilon_from_config(cfg)};
  std::unique_ptr<Agent> agent = spec->factory(context);
  if (agent->needs_next_action() != spec->needs_next_action)
    fail(ErrorCode::Internal,
         "algorithm '" + spec->name + "' is registered with needs_next_action " +
             (spec->needs_next_action ? "true" : "false") + " but its agent says otherwise");
  return agent;
}

}  // namespace xsq
