// The reference of every configuration key (keys.md), rendered by the build from the schema, the
// deprecated spellings and the algorithm registry (xsq/experiment/reference.hpp): every key, alias
// and algorithm of the library is in it, once, with its declared type, default and meaning.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "xsq/core/algorithm_registry.hpp"
#include "xsq/core/config.hpp"
#include "xsq/experiment/reference.hpp"

using namespace xsq;

namespace {

size_t count_of(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

// The lines of the table that starts at `heading`, up to the next heading.
std::string section(const std::string& text, const std::string& heading) {
  const size_t a = text.find(heading);
  if (a == std::string::npos) return std::string();
  const size_t b = text.find("\n## ", a + heading.size());
  return text.substr(a, b == std::string::npos ? std::string::npos : b - a);
}

TEST(Docs, KeysReferenceListsEveryKeyAliasAndAlgorithm) {
  const std::string md = keys_reference_markdown();
  ASSERT_EQ(md.rfind("# Configuration keys\n", 0), 0u);
  const std::string keys = section(md, "## Keys\n");
  size_t rows = 0;
  for (const KeySpec& k : config_schema()) {
    const std::string d = value_to_string(k.default_value);
    const std::string row = "| `" + k.key + "` | ";
    EXPECT_EQ(count_of(keys, row), 1u) << k.key;
    const size_t at = keys.find(row);
    ASSERT_NE(at, std::string::npos) << k.key;
    const std::string line = keys.substr(at, keys.find('\n', at) - at);
    EXPECT_NE(line.find(d.empty() ? std::string("(empty)") : "`" + d + "`"), std::string::npos)
        << line;
    EXPECT_NE(line.find(k.doc.substr(0, k.doc.find('|'))), std::string::npos) << line;
    ++rows;
  }
  EXPECT_EQ(count_of(keys, "\n| `"), rows);  // no other row
  // The keys in the schema's order.
  size_t last = 0;
  for (const KeySpec& k : config_schema()) {
    const size_t at = keys.find("| `" + k.key + "` | ");
    EXPECT_GT(at, last) << k.key;
    last = at;
  }
  const std::string aliases = section(md, "## Deprecated spellings\n");
  ASSERT_FALSE(key_aliases().empty());
  for (const auto& [old_key, key] : key_aliases())
    EXPECT_EQ(count_of(aliases, "| `" + old_key + "` | `" + key + "` |\n"), 1u) << old_key;
  const std::string algos = section(md, "## Algorithms\n");
  for (const AlgorithmSpec& a : algorithms()) {
    EXPECT_EQ(count_of(algos, "| `" + a.name + "` | "), 1u) << a.name;
    for (const auto& k : a.keys) EXPECT_NE(algos.find("`" + k.key + "`"), std::string::npos);
  }
}

}  // namespace
