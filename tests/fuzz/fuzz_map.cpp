// libFuzzer target: the grid-world map parser (GridMap::parse). Any input either parses into a
// map that prints back and parses to the same map, or is refused with Error(Parse).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  xsq::GridMap map;
  try {
    map = xsq::GridMap::parse(text, "<fuzz>");
  } catch (const xsq::Error& e) {
    if (e.code() != xsq::ErrorCode::Parse) std::abort();
    return 0;
  }
  // A parsed map round-trips.
  const xsq::GridMap again = xsq::GridMap::parse(map.to_string(), "<round trip>");
  if (again.rows != map.rows || again.cols != map.cols || again.cells != map.cells ||
      again.start_row != map.start_row || again.start_col != map.start_col)
    std::abort();
  return 0;
}
