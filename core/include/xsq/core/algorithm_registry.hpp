// The registry of algorithms. Each algorithm is one source file (core/src/algorithms/) that
// declares, next to its code, everything the library knows about it: its name, its display name,
// a one-line doc, the section it is listed in, whether it needs the next action, its keys (type,
// default, range or choices, doc), its factory and, optionally, its fused training loop;
// make_agent(), agent_algorithms(), the C ABI's algorithm list, the runner and docs/keys.md read it
// from here. The model is OpenSpiel's REGISTER_SPIEL_GAME(kGameType, Factory), the parameter
// specification inside the game type.
//
//   XSQ_REGISTER_ALGORITHM({
//       /*name=*/"q",
//       /*display_name=*/"Q-Learning",
//       /*doc=*/"Watkins' Q-learning: Q(s,a) += alpha * (y - Q(s,a))",
//       /*section=*/AlgorithmSection::Paper,
//       /*needs_next_action=*/false,
//       /*keys=*/{},
//       /*shared_keys=*/{},
//       /*factory=*/[](const AgentContext& c) -> std::unique_ptr<Agent> { ... },
//       /*train_tables=*/&QLearning::train_tables,  // optional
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
#include "xsq/core/table_loop.hpp"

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

// Where an algorithm is listed (agent_algorithms(), --list-algorithms, the runner's default
// --algorithms, the C ABI's list, docs/keys.md): by section, then by name. Its keys are listed in
// the same order (algorithm_key_rank).
enum class AlgorithmSection {
  Paper,        // the paper's comparison: q, qlsmooth_act, qlsmooth_obs, qs, xsq
  TdRules,      // the other one-step TD rules: double_q, expected_sarsa, sarsa
  XsqVariants,  // XSQ's propagation on those rules: xsq_double_q, xsq_expected_sarsa, xsq_sarsa
  Added,        // an algorithm added to the library: after the shipped ones
};

// The rank of the key groups of a section (config.hpp: 200-399), its algorithms' own keys and the
// keys two of them share (algorithms/smooth_keys.cpp); within a rank, groups by their first key.
constexpr int algorithm_key_rank(AlgorithmSection section) {
  return 200 + 50 * static_cast<int>(section);
}

struct AlgorithmSpec {
  std::string name;          // [a-z0-9_]+, what make_agent and the runner take ("xsq")
  std::string display_name;  // the paper's name ("XSQ-Learning")
  std::string doc;           // one line
  AlgorithmSection section;  // where it is listed
  // True for an on-policy rule: Transition::next_action must be given (unless terminated), and
  // train() chooses a' before the update and takes it as the next step's action (SARSA order).
  // The agents the factory makes say the same (Agent::needs_next_action; make_agent checks).
  bool needs_next_action;
  // The keys only this algorithm reads, registered as a key group at its section's rank.
  std::vector<KeySpec> keys;
  // The keys it reads that another file declares (shared with other algorithms: smooth.beta,
  // similarity, neighbours.*), besides the common ones every agent reads.
  std::vector<std::string> shared_keys;
  AgentFactory factory;
  // Optional: train()'s loop over a deterministic model's tables fused with the algorithm's update
  // (table_loop.hpp), taken when it accepts the agent; without it the loop calls Agent::apply.
  TableTrainer train_tables = nullptr;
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

// Every registered algorithm, by section, then by name. Throws Error(Internal) naming a name
// registered twice.
const std::vector<AlgorithmSpec>& algorithms();
// nullptr when no algorithm has that name.
const AlgorithmSpec* find_algorithm(const std::string& name);
// The display name of a registered algorithm; other names are returned as they are.
std::string algorithm_display_name(const std::string& name);

}  // namespace xsq
