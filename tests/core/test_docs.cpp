// docs/keys.md is the reference of every configuration key, rendered from the schema
// (config_schema()) and the algorithm registry. This test renders it again and fails when the
// committed file differs; XSQ_UPDATE_DOCS=1 rewrites the file instead.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/choice.hpp"
#include "xsq/core/config.hpp"

using namespace xsq;

namespace {

const char* type_name(ValueType t) {
  switch (t) {
    case ValueType::Int:
      return "integer";
    case ValueType::Double:
      return "number";
    case ValueType::String:
      return "string";
    case ValueType::Bool:
      return "boolean";
  }
  return "?";
}

// Table cells: a '|' would end the cell.
std::string cell(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

std::string accepted(const KeySpec& k) {
  if (k.range) return k.range->describe();
  if (!k.choices.empty()) return "one of: " + join_names(k.choices);
  return "any";
}

std::string keys_markdown() {
  std::ostringstream o;
  o << "# Configuration keys\n\n"
       "Every key the library reads, in the order of `xsq-experiment --list-keys`. Set one with\n"
       "`--set KEY=VALUE` (xsq-experiment), `xsq_config_set_*` (C), `Config::set` (C++) or\n"
       "`Config.set` (Python). An unknown key, a value of the wrong type, a number outside its\n"
       "range and a string not among its choices are errors that name the key.\n\n"
       "This file is generated from the key declarations (`XSQ_REGISTER_KEYS`,\n"
       "`XSQ_REGISTER_ALGORITHM`): do not edit it by hand. After changing a key, run\n"
       "`XSQ_UPDATE_DOCS=1 xsq_core_tests --gtest_filter=Docs.*` and commit the result; the test\n"
       "`Docs.KeysReferenceIsCurrent` fails while it is out of date.\n\n"
       "## Keys\n\n"
       "| key | type | default | accepted | meaning |\n"
       "|---|---|---|---|---|\n";
  for (const KeySpec& k : config_schema()) {
    const std::string d = value_to_string(k.default_value);
    o << "| `" << k.key << "` | " << type_name(k.type) << " | "
      << (d.empty() ? std::string("(empty)") : "`" + cell(d) + "`") << " | " << cell(accepted(k))
      << " | " << cell(k.doc) << " |\n";
  }
  o << "\n## Deprecated spellings\n\n"
       "Accepted everywhere a key is, for the key they stand for; the first use in a process "
       "prints\na one-line note (`xsq: note: ...` on stderr).\n\n"
       "| spelling | use |\n"
       "|---|---|\n";
  for (const auto& [old_key, key] : key_aliases())
    o << "| `" << old_key << "` | `" << key << "` |\n";
  o << "\n## Algorithms\n\n"
       "Every agent reads `alpha`, `gamma` and the `epsilon.*` keys; `seed` seeds the C ABI "
       "agent's own\nstream (`xsq_agent_act`). An algorithm's other keys:\n\n"
       "| algorithm | name in the paper | keys | on-policy | rule |\n"
       "|---|---|---|---|---|\n";
  for (const AlgorithmSpec& a : algorithms()) {
    std::string keys;
    for (const auto& k : a.keys) keys += (keys.empty() ? "`" : ", `") + k.key + "`";
    for (const auto& k : a.shared_keys) keys += (keys.empty() ? "`" : ", `") + k + "`";
    o << "| `" << a.name << "` | " << cell(a.display_name) << " | "
      << (keys.empty() ? "(none)" : keys) << " | " << (a.needs_next_action ? "yes" : "no") << " | "
      << cell(a.doc) << " |\n";
  }
  return o.str();
}

TEST(Docs, KeysReferenceIsCurrent) {
  const std::string path = std::string(XSQ_DOCS_DIR) + "/keys.md";
  const std::string want = keys_markdown();
  const char* update = std::getenv("XSQ_UPDATE_DOCS");
  if (update != nullptr && std::string(update) == "1") {
    std::ofstream(path, std::ios::binary) << want;
    GTEST_SKIP() << "rewrote " << path;
  }
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in.good()) << path << " is missing: run XSQ_UPDATE_DOCS=1 xsq_core_tests "
                         << "--gtest_filter=Docs.* and commit it";
  std::ostringstream have;
  have << in.rdbuf();
  if (have.str() == want) return;
  // The first line that differs, as a hint.
  std::istringstream a(have.str()), b(want);
  std::string la, lb;
  int line = 0;
  while (true) {
    ++line;
    const bool ga = static_cast<bool>(std::getline(a, la));
    const bool gb = static_cast<bool>(std::getline(b, lb));
    if (!ga && !gb) break;
    if (!ga || !gb || la != lb) {
      ADD_FAILURE() << path << " is out of date (the schema changed). First difference, line "
                    << line << ":\n  committed: " << (ga ? la : "(end of file)")
                    << "\n  generated: " << (gb ? lb : "(end of file)")
                    << "\nRun XSQ_UPDATE_DOCS=1 xsq_core_tests --gtest_filter=Docs.* and commit "
                       "docs/keys.md.";
      return;
    }
  }
  ADD_FAILURE() << path << " differs from the generated text (line endings?)";
}

}  // namespace
