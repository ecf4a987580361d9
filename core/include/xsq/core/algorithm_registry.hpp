// The registry of algorithms. Each algorithm is one source file (core/src/algorithms/) that
// declares, next to its code, everything the library knows about it: its name, its display name,
// a one-line doc, its documentation rank, its keys (type, default, range or choices, doc), whether
// it needs the next action, and its factory; make_agent(), agent_algorithms(), the C ABI's
// algorithm list, the runner and docs/keys.md read it from here. The model is OpenSpiel's
// REGISTER_SPIEL_GAME(kGameType, Factory), the parameter specification inside the game type.
//
//   XSQ_REGISTER_ALGORITHM({
//       /*name=*/"q",
//       /*display_name=*/"Q-Learning",
//       /*doc=*/"Watkins' Q-learning: Q(s,a) += alpha * (y - Q(s,a))",
//       /*rank=*/200,
//       /*needs_next_action=*/false,
//       /*keys=*/{},
//       /*shared_keys=*/{},
//       /*factory=*/[](const AgentContext& c) -> std::unique_ptr<Agent> { ... },
//   })
//
// docs/adding-an-algorithm.md walks through a complete example.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/similarity.hpp"

namespace xsq {

// What a factory is given: the environment and configuration, and the agents' common keys already
// read and validated by make_agent (alpha, gamma, epsilon.*).
struct AgentContext {
  const std::string& algorithm;
  const Environment& env;
  const Config& cfg;
  const SimilarityFactory& similarities;
  double alpha;
  double gamma;
  EpsilonSchedule epsilon;
  // Resolves the `similarity` and `similarity.params` keys through `similarities`; errors name the
  // key (and the algorithm, when no similarity plugin is available) and keep their code.
  std::shared_ptr<const Similarity> similarity() const;
};

using AgentFactory = std::function<std::unique_ptr<Agent>(const AgentContext&)>;

struct AlgorithmSpec {
  std::string name;          // [a-z0-9_]+, what make_agent and the runner take ("xsq")
  std::string display_name;  // the paper's name ("XSQ-Learning")
  std::string doc;           // one line
  // Documentation order of the algorithms and of their key groups (config.hpp: 200-399).
  int rank;
  // True for an on-policy rule: Transition::next_action must be given (unless terminated), and
  // train() chooses a' before the update and takes it as the next step's action (SARSA order).
  bool needs_next_action;
  // The keys only this algorithm reads, registered as a key group at `rank`.
  std::vector<KeySpec> keys;
  // The keys it reads that another file declares (shared with other algorithms: smooth.beta,
  // similarity, neighbours.*), besides the common ones every agent reads.
  std::vector<std::string> shared_keys;
  AgentFactory factory;
};

// Registers an algorithm and its key group; call it before main (XSQ_REGISTER_ALGORITHM does).
// Returns true.
bool register_algorithm(AlgorithmSpec spec);

// XSQ_REGISTER_ALGORITHM({AlgorithmSpec fields...}): registers at static initialisation. The core
// is linked whole (xsq::core), so a file holding only its algorithm is never dropped.
#define XSQ_REGISTER_ALGORITHM(...)                                             \
  namespace {                                                                   \
  [[maybe_unused]] const bool XSQ_CONCAT(xsq_algorithm_registered_, __LINE__) = \
      ::xsq::register_algorithm(::xsq::AlgorithmSpec __VA_ARGS__);              \
  }

// Every registered algorithm, by rank (then name). Throws Error(Internal) naming a name registered
// twice.
const std::vector<AlgorithmSpec>& algorithms();
// nullptr when no algorithm has that name.
const AlgorithmSpec* find_algorithm(const std::string& name);
// The display name of a registered algorithm; other names are returned as they are.
std::string algorithm_display_name(const std::string& name);

}  // namespace xsq
