// The algorithm registry (algorithm_registry.hpp): names, display names and order; the unknown-name
// message; every algorithm built from a default Config uses each of its keys' documented defaults,
// and uses a key's value when one is set (so a default is written once and really read); the
// structs that mirror keys start at the keys' defaults; the transition's next action (validation,
// ignored by the off-policy algorithms, and the SARSA order of train() for an agent that needs it).
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "test_agents_doubles.hpp"
#include "test_util.hpp"
#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/propagation.hpp"
#include "xsq/core/training.hpp"

using namespace xsq;
using xsq::test::error_of;

namespace {

TEST(AlgorithmRegistry, NamesDisplayNamesAndOrder) {
  // The paper's names of the shipped algorithms (MakeAgent.EveryAlgorithmByName pins the list).
  const std::map<std::string, std::string> paper = {{"q", "Q-Learning"},
                                                    {"qlsmooth_obs", "QL-SmoothObservations"},
                                                    {"qlsmooth_act", "QL-SmoothActions"},
                                                    {"qs", "QS-Learning"},
                                                    {"xsq", "XSQ-Learning"}};
  ASSERT_EQ(algorithms().size(), agent_algorithms().size());
  size_t shipped = 0;
  for (size_t i = 0; i < algorithms().size(); ++i) {
    const AlgorithmSpec& a = algorithms()[i];
    if (paper.count(a.name) != 0) {
      EXPECT_EQ(a.display_name, paper.at(a.name));
      EXPECT_FALSE(a.needs_next_action) << a.name;  // every shipped algorithm is off-policy
      ++shipped;
    }
    EXPECT_EQ(algorithm_display_name(a.name), a.display_name);
    EXPECT_EQ(find_algorithm(a.name), &a);
    EXPECT_EQ(agent_algorithms()[i], a.name);
    EXPECT_FALSE(a.doc.empty()) << a.name;
    EXPECT_FALSE(a.display_name.empty()) << a.name;
    EXPECT_TRUE(static_cast<bool>(a.factory)) << a.name;
    if (i > 0) {  // by section, then by name
      const AlgorithmSpec& before = algorithms()[i - 1];
      EXPECT_TRUE(before.section < a.section ||
                  (before.section == a.section && before.name < a.name))
          << before.name << " is listed before " << a.name;
    }
    for (const auto& k : a.keys) EXPECT_NE(find_key(k.key), nullptr) << k.key;
    for (const auto& k : a.shared_keys) EXPECT_NE(find_key(k), nullptr) << a.name << ": " << k;
  }
  EXPECT_EQ(shipped, paper.size());
  EXPECT_EQ(find_algorithm("no_such_algorithm"), nullptr);
  EXPECT_EQ(algorithm_display_name("no_such_algorithm"), "no_such_algorithm");
}

TEST(AlgorithmRegistry, UnknownNameListsTheAlgorithms) {
  const GridWorld w = GridWorld::scenario(1);
  EXPECT_EQ(error_of([&] { make_agent("no_such_algorithm", w, Config()); }, ErrorCode::UnknownName),
            "unknown algorithm 'no_such_algorithm' (expected one of: " +
                join_names(agent_algorithms()) + ")");
  ASSERT_GE(agent_algorithms().size(), 5u);
  EXPECT_EQ(join_names(std::vector<std::string>(agent_algorithms().begin(),
                                                agent_algorithms().begin() + 5)),
            "q, qlsmooth_act, qlsmooth_obs, qs, xsq");
}

TEST(AlgorithmRegistry, ShippedAlgorithmsAreListedBySectionThenName) {
  // The paper's five (in the paper's order, which is by name), the other one-step TD rules, their
  // XSQ variants; an added algorithm (section Added) comes after them.
  std::vector<std::string> shipped;
  for (const AlgorithmSpec& a : algorithms())
    if (a.section != AlgorithmSection::Added) shipped.push_back(a.name);
  EXPECT_EQ(join_names(shipped),
            "q, qlsmooth_act, qlsmooth_obs, qs, xsq, double_q, expected_sarsa, sarsa, "
            "xsq_double_q, xsq_expected_sarsa, xsq_sarsa");
  // Their keys in the same order: the paper's (the shared smooth.beta first), then the others'.
  std::vector<std::string> keys;
  for (const KeySpec& k : config_schema())
    if (k.key.rfind("smooth.", 0) == 0 || k.key == "xsq.threshold") keys.push_back(k.key);
  EXPECT_EQ(join_names(keys), "smooth.beta, smooth.delta_a, smooth.delta_s, xsq.threshold");
}

// ---------------------------------------------------------------------------------------------
// One source for every default

// The similarity a factory was asked for.
struct Requested {
  std::string name = "(none)";
  std::string params = "(none)";
};

SimilarityFactory recording_factory(Requested& r) {
  return [&r](const std::string& name, const std::string& params) -> std::shared_ptr<Similarity> {
    r.name = name;
    r.params = params;
    return std::make_shared<xsq_test::InverseDistance>();
  };
}

// The keys make_agent reads for every algorithm (the common group but `seed`, which the C ABI's
// agent handle reads for its own stream).
const std::vector<std::string>& common_keys() {
  static const std::vector<std::string> keys = {"alpha",         "gamma",       "epsilon.schedule",
                                                "epsilon.start", "epsilon.end", "epsilon.steps"};
  return keys;
}

std::vector<std::string> keys_of(const AlgorithmSpec& spec) {
  std::vector<std::string> keys = common_keys();
  for (const auto& k : spec.keys) keys.push_back(k.key);
  for (const auto& k : spec.shared_keys) keys.push_back(k);
  return keys;
}

// The value the agent uses for `key`: from Agent::parameters(), or, for the similarity keys, what
// the factory was asked for. nullopt when the agent does not report the key, or reports it twice
// with different values.
std::optional<Value> effective(const Agent& a, const Requested& r, const std::string& key) {
  if (key == "similarity") return Value(r.name);
  if (key == "similarity.params") return Value(r.params);
  std::optional<Value> v;
  for (const auto& kv : a.parameters()) {
    if (kv.first != key) continue;
    if (v && !(*v == kv.second)) return std::nullopt;
    v = kv.second;
  }
  return v;
}

TEST(AlgorithmDefaults, EveryKeyOfEveryAlgorithmUsesItsDocumentedDefault) {
  const GridWorld w = GridWorld::scenario(1);
  for (const AlgorithmSpec& spec : algorithms()) {
    Requested r;
    const auto agent = make_agent(spec.name, w, Config(), recording_factory(r));
    EXPECT_EQ(agent->algorithm(), spec.name);
    for (const std::string& key : keys_of(spec)) {
      const std::optional<Value> v = effective(*agent, r, key);
      ASSERT_TRUE(v.has_value()) << spec.name << " reads '" << key
                                 << "' but its parameters() do not report it (once)";
      EXPECT_TRUE(*v == find_key(key)->default_value)
          << spec.name << ": '" << key << "' is documented as "
          << value_to_string(find_key(key)->default_value) << " but the agent uses "
          << value_to_string(*v);
    }
  }
}

// A valid value of `spec` other than its default (nullopt when none is found).
std::optional<Value> other_value(const KeySpec& spec) {
  std::vector<Value> candidates;
  switch (spec.type) {
    case ValueType::Double: {
      const double d = std::get<double>(spec.default_value);
      candidates = {d * 0.5, d * 0.9, d + 1.0, 0.5, 1.0};
      break;
    }
    case ValueType::Int: {
      const int64_t i = std::get<int64_t>(spec.default_value);
      candidates = {i / 2, i + 1};
      break;
    }
    case ValueType::String:
      for (const auto& c : spec.choices) candidates.emplace_back(c);
      candidates.emplace_back(std::string(spec.key == "similarity.params" ? "x=1" : "other"));
      break;
    case ValueType::Bool:
      candidates = {!std::get<bool>(spec.default_value)};
      break;
  }
  for (const Value& v : candidates) {
    if (v == spec.default_value) continue;
    try {
      check_value(spec, v);
      return v;
    } catch (const Error&) {
    }
  }
  return std::nullopt;
}

TEST(AlgorithmDefaults, EveryKeyOfEveryAlgorithmIsRead) {
  // With only the struct defaults to go by, a factory that forgot a key would still pass the test
  // above: set each key to another value and see it arrive.
  const GridWorld w = GridWorld::scenario(1);
  for (const AlgorithmSpec& spec : algorithms()) {
    for (const std::string& key : keys_of(spec)) {
      const std::optional<Value> v = other_value(*find_key(key));
      ASSERT_TRUE(v.has_value()) << key;
      Config c;
      c.set(key, *v);
      Requested r;
      const auto agent = make_agent(spec.name, w, c, recording_factory(r));
      const std::optional<Value> got = effective(*agent, r, key);
      ASSERT_TRUE(got.has_value()) << spec.name << " " << key;
      EXPECT_TRUE(*got == *v) << spec.name << ": '" << key << "' set to " << value_to_string(*v)
                              << " but the agent uses " << value_to_string(*got);
    }
  }
}

TEST(AlgorithmDefaults, EveryAgentKeyIsReadBySomeAlgorithm) {
  std::set<std::string> read(common_keys().begin(), common_keys().end());
  read.insert("seed");  // the C ABI's agent stream (xsq_agent_act)
  for (const AlgorithmSpec& spec : algorithms())
    for (const auto& k : keys_of(spec)) read.insert(k);
  for (const KeySpec& k : config_schema()) {
    if (k.key.rfind("env.", 0) == 0 || k.key.rfind("train.", 0) == 0) continue;
    EXPECT_EQ(read.count(k.key), 1u) << "no algorithm declares that it reads '" << k.key << "'";
  }
}

TEST(AlgorithmDefaults, StructsStartAtTheKeysDefaults) {
  const Config defaults;
  const EpsilonSchedule e, ec = epsilon_from_config(defaults);
  EXPECT_EQ(e.kind, ec.kind);
  EXPECT_EQ(e.start, ec.start);
  EXPECT_EQ(e.end, ec.end);
  EXPECT_EQ(e.steps, ec.steps);
  const XsqParams p, pc = xsq_params_from_config(defaults);
  EXPECT_EQ(p.clip, pc.clip);
  EXPECT_EQ(p.iota, pc.iota);
  EXPECT_EQ(p.propagation, pc.propagation);
  const ThresholdParams& t = p.threshold;
  const ThresholdParams& tc = pc.threshold;
  EXPECT_EQ(t.kind, tc.kind);
  EXPECT_EQ(t.delta0, tc.delta0);
  EXPECT_EQ(t.delta_end, tc.delta_end);
  EXPECT_EQ(t.steps, tc.steps);
  EXPECT_EQ(t.half_life, tc.half_life);
  EXPECT_EQ(t.k, tc.k);
  EXPECT_EQ(t.delta_floor, tc.delta_floor);
  EXPECT_EQ(t.delta_min, tc.delta_min);
  EXPECT_EQ(t.fast, tc.fast);
  EXPECT_EQ(t.slow, tc.slow);
  EXPECT_EQ(t.iota, tc.iota);
  const NeighbourOptions o, oc = neighbour_options_from_config(defaults);
  EXPECT_EQ(o.mode, oc.mode);
  EXPECT_EQ(o.cache_bytes, oc.cache_bytes);
  EXPECT_EQ(o.eager, oc.eager);
}

TEST(AlgorithmKeys, ChoicesUseTheUniformMessage) {
  const GridWorld w = GridWorld::scenario(1);
  Requested r;
  const auto check = [&](const std::string& algorithm, const std::string& assignment,
                         const std::string& want) {
    // Refused where it is set; the config keeps its default, so the agent is made.
    Config c;
    EXPECT_EQ(error_of([&] { c.set_assignment(assignment); }, ErrorCode::InvalidArgument), want);
    EXPECT_TRUE(c.explicit_values().empty());
    EXPECT_NO_THROW(make_agent(algorithm, w, c, recording_factory(r)));
  };
  check("q", "epsilon.schedule=cosine",
        "unknown value of configuration key 'epsilon.schedule': 'cosine' (expected one of: "
        "linear, constant)");
  check("xsq", "xsq.threshold=cosine",
        "unknown value of configuration key 'xsq.threshold': 'cosine' (expected one of: "
        "constant, linear, exponential, knn, td, visits)");
  check("xsq", "xsq.propagation=both",
        "unknown value of configuration key 'xsq.propagation': 'both' (expected one of: target, "
        "td)");
  check("qs", "neighbours.mode=kdtree",
        "unknown value of configuration key 'neighbours.mode': 'kdtree' (expected one of: index, "
        "brute)");
  check("qlsmooth_obs", "neighbours.build=sometimes",
        "unknown value of configuration key 'neighbours.build': 'sometimes' (expected one of: "
        "lazy, eager)");
  Config c;
  EXPECT_EQ(error_of([&] { c.set("alpha", 0.0); }, ErrorCode::OutOfRange),
            "configuration key 'alpha' must be in (0, 1]");
}

// ---------------------------------------------------------------------------------------------
// The next action

TEST(NextAction, IsValidatedAndIgnoredByOffPolicyAlgorithms) {
  const GridWorld w = GridWorld::scenario(1);
  Requested r;
  for (const AlgorithmSpec& spec : algorithms()) {
    if (spec.needs_next_action) continue;  // on-policy: needs it (test_td_agents.cpp)
    auto plain = make_agent(spec.name, w, Config(), recording_factory(r));
    auto with_next = make_agent(spec.name, w, Config(), recording_factory(r));
    Rng rng(7);
    for (int i = 0; i < 200; ++i) {
      const auto s = static_cast<int32_t>(rng.bounded(38));
      const auto a = static_cast<int32_t>(rng.bounded(8));
      const auto s2 = static_cast<int32_t>(rng.bounded(38));
      const double reward = rng.uniform() - 0.5;
      const bool done = i % 17 == 0;
      plain->update({s, a, reward, s2, done});
      Transition t{s, a, reward, s2, done};
      t.next_action = done ? -1 : static_cast<int32_t>(rng.bounded(8));
      t.next_greedy = i % 2 == 0;
      with_next->update(t);
    }
    EXPECT_EQ(plain->q(), with_next->q()) << spec.name;
    Transition bad{0, 0, 0.0, 1, false};
    bad.next_action = 8;
    EXPECT_EQ(error_of([&] { with_next->update(bad); }, ErrorCode::OutOfRange),
              "next_action 8 outside [0, 8)");
    bad.next_action = -2;
    error_of([&] { with_next->update(bad); }, ErrorCode::OutOfRange);
    EXPECT_EQ(with_next->steps(), 200);
  }
}

// An on-policy test double: records its transitions and applies no update.
class Recorder final : public Agent {
 public:
  using Agent::Agent;
  std::string algorithm() const override { return "test_recorder"; }
  bool needs_next_action() const override { return on_policy; }
  bool on_policy = true;
  std::vector<Transition> seen;

 protected:
  void apply(const Transition& t) override { seen.push_back(t); }
};

TEST(NextAction, TrainChoosesItBeforeTheUpdateAndTakesIt) {
  GridWorld w = GridWorld::scenario(1);
  EpsilonSchedule e;
  e.kind = EpsilonSchedule::Kind::Constant;
  e.start = 1.0;  // every action at random: many different actions, truncations at 200 steps
  Recorder agent(w.num_states(), w.num_actions(), 0.1, 0.99, e);
  TrainOptions o;
  o.steps = 3000;
  o.eval_every = 0;
  train(agent, w, o);
  ASSERT_EQ(agent.seen.size(), 3000u);
  int continued = 0, ended = 0, truncated = 0;
  int32_t in_episode = 0;  // steps of the current episode
  for (size_t i = 0; i + 1 < agent.seen.size(); ++i) {
    const Transition& t = agent.seen[i];
    const Transition& next = agent.seen[i + 1];
    ++in_episode;
    if (t.terminated) {
      EXPECT_EQ(t.next_action, -1);
      ++ended;
      in_episode = 0;
      continue;
    }
    ASSERT_GE(t.next_action, 0);
    EXPECT_TRUE(t.next_greedy);         // the table stays zero: every action is greedy
    if (in_episode == w.max_steps()) {  // truncated: a' served the bootstrap only
      ++truncated;
      in_episode = 0;
      continue;
    }
    EXPECT_EQ(next.state, t.next_state) << i;
    EXPECT_EQ(next.action, t.next_action) << i;
    ++continued;
  }
  EXPECT_GT(continued, 2000);
  EXPECT_GT(ended, 0);
  EXPECT_GT(truncated, 0);

  // Off-policy: no next action.
  GridWorld w2 = GridWorld::scenario(1);
  Recorder off(w2.num_states(), w2.num_actions(), 0.1, 0.99, e);
  off.on_policy = false;
  train(off, w2, o);
  for (const Transition& t : off.seen) EXPECT_EQ(t.next_action, -1);
  // An on-policy agent refuses a non-terminal transition without it.
  EXPECT_NE(error_of(
                [&] {
                  agent.update({0, 0, 0.0, 1, false});
                },
                ErrorCode::InvalidArgument)
                .find("next_action"),
            std::string::npos);
  agent.update({0, 0, 0.0, 1, true});  // terminal: nothing to bootstrap from
}

}  // namespace
