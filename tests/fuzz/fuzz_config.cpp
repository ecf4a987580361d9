// libFuzzer target: configuration values from text (Config::set_from_string, set_assignment).
// The first byte picks a registered key (so that every type and range is reached), the rest is
// the text. Either the value is accepted and reads back as a value of the key's type, or it is
// refused with an xsq::Error (never another exception or a crash).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "xsq/core/config.hpp"
#include "xsq/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const auto& schema = xsq::config_schema();
  const std::string key = schema[data[0] % schema.size()].key;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  xsq::Config cfg;
  try {
    cfg.set_from_string(key, text);
    (void)cfg.get(key);
  } catch (const xsq::Error&) {
  }
  try {
    cfg.set_assignment(text);
  } catch (const xsq::Error&) {
  }
  return 0;
}
