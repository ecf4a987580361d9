// libFuzzer target: the xsq-mdp file parser (parse_mdp). Any input either parses into an MDP
// whose probabilities are valid, or is refused with Error(Parse) (never another error, a crash
// or a leak); a parsed MDP writes out and parses back to the same text.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/core/mdp_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const xsq::TabularMdp mdp = xsq::parse_mdp(text, "<fuzz>", 1 << 20);
    const std::string written = xsq::write_mdp_string(mdp);
    const xsq::TabularMdp again = xsq::parse_mdp(written, "<round trip>");
    if (xsq::write_mdp_string(again) != written) std::abort();
  } catch (const xsq::Error& e) {
    if (e.code() != xsq::ErrorCode::Parse) std::abort();
  }
  return 0;
}
