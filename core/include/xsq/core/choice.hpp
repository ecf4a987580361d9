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

// The value paired with `text` in `choices`, else fail_unknown_choice(code, what, text, names).
template <typename T>
T parse_choice(const std::string& what, const std::string& text,
               const std::vector<std::pair<std::string, T>>& choices,
               ErrorCode code = ErrorCode::InvalidArgument) {
  for (const auto& c : choices)
    if (c.first == text) return c.second;
  std::vector<std::string> names;
  names.reserve(choices.size());
  for (const auto& c : choices) names.push_back(c.first);
  fail_unknown_choice(code, what, text, names);
}

}  // namespace xsq
