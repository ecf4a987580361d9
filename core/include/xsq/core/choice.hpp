// Names chosen from a fixed list (an algorithm, an environment, a threshold policy, a feature
// reading): one parser and one wording for every such list, "unknown X 'v' (expected one of: a,
// b, c)".
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "xsq/core/error.hpp"

namespace xsq {

// "a, b, c".
std::string join_names(const std::vector<std::string>& names);

// Throws Error(code) "unknown <what> '<value>' (expected one of: <names>)".
[[noreturn]] void fail_unknown_choice(ErrorCode code, const std::string& what,
                                      const std::string& value,
                                      const std::vector<std::string>& names);

// The names of a choice table, in its order (a key's KeySpec::choices, say).
template <typename T>
std::vector<std::string> choice_names(const std::vector<std::pair<std::string, T>>& choices) {
  std::vector<std::string> names;
  names.reserve(choices.size());
  for (const auto& c : choices) names.push_back(c.first);
  return names;
}

// The value paired with `text` in `choices`, else fail_unknown_choice(code, what, text, names).
template <typename T>
T parse_choice(const std::string& what, const std::string& text,
               const std::vector<std::pair<std::string, T>>& choices,
               ErrorCode code = ErrorCode::InvalidArgument) {
  for (const auto& c : choices)
    if (c.first == text) return c.second;
  fail_unknown_choice(code, what, text, choice_names(choices));
}

// The name paired with `value` in `choices` ("?" when none is).
template <typename T>
const char* choice_name(const std::vector<std::pair<std::string, T>>& choices, T value) {
  for (const auto& c : choices)
    if (c.second == value) return c.first.c_str();
  return "?";
}

// What parse_choice names for a configuration key, matching check_value's wording:
// "unknown value of configuration key 'K': 'v' (expected one of: a, b)".
inline std::string key_choice_what(const std::string& key) {
  return "value of configuration key '" + key + "':";
}

}  // namespace xsq
