#include "xsq/core/choice.hpp"

namespace xsq {

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

void fail_unknown_choice(ErrorCode code, const std::string& what, const std::string& value,
                         const std::vector<std::string>& names) {
  fail(code, "unknown " + what + " '" + value + "' (expected one of: " + join_names(names) + ")");
}

}  // namespace xsq
