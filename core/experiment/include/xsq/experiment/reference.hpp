// The reference of every configuration key (keys.md), rendered from the schema (config_schema()),
// the deprecated spellings (key_aliases()) and the algorithm registry of the library it is built
// with: the build writes it (`xsq-experiment --keys-reference`, target xsq_keys_reference) into
// docs/keys.md of the build folder, so it is never out of date.
#pragma once

#include <string>

namespace xsq {

// Markdown: a table of every key (type, default, accepted values, meaning), one of the deprecated
// spellings and one of the algorithms with their keys.
std::string keys_reference_markdown();

}  // namespace xsq
