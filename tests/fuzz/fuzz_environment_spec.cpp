// libFuzzer target: the environment specification parser (parse_environment_spec, the text
// "name" or "name:param=value,param=value" of the experiment tools and checkpoints). Either the
// text is refused with an xsq::Error (never another exception or a crash), or it gives a
// specification whose canonical text (environment_spec_text) parses back to the same
// specification, and to the same text again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  xsq::EnvironmentSpec spec;
  try {
    spec = xsq::parse_environment_spec(text);
  } catch (const xsq::Error&) {
    return 0;
  }
  const std::string canonical = xsq::environment_spec_text(spec);
  xsq::EnvironmentSpec again;
  try {
    again = xsq::parse_environment_spec(canonical);
  } catch (const xsq::Error&) {
    std::abort();  // the canonical text of an accepted specification must be accepted
  }
  if (again.name != spec.name || again.values != spec.values) std::abort();
  if (xsq::environment_spec_text(again) != canonical) std::abort();
  return 0;
}
