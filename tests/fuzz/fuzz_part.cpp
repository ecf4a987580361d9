// libFuzzer target: the part file reader of `xsq-experiment merge` (read_part). The input is
// written to a scratch file and read; an odd first byte first replaces the last line by the right
// "end fnv1a64" checksum of what precedes it (and the description's "spec-fnv1a64" by the right
// one), so that the fuzzer reaches the structure and count checks behind the checksums. Either a
// part is read, with counts within the limits, or it is refused with an xsq::Error (never another
// exception, a crash, a hang or an allocation the limits do not allow).
#include <unistd.h>

#include <cinttypes>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/experiment/outputs.hpp"

namespace {

std::string hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
  return buf;
}

// The description's checksum and the final one made right (what a crafted part would do).
std::string with_checksums(std::string text) {
  const size_t end = text.rfind("end fnv1a64 ");
  if (end != std::string::npos) text.erase(end);
  if (!text.empty() && text.back() != '\n') text += '\n';
  const size_t sum = text.find("spec-fnv1a64 ");
  if (sum != std::string::npos) {
    // The spec lines: from the first "spec " line to the checksum line.
    const size_t first = text.find("\nspec ");
    if (first != std::string::npos && first < sum) {
      std::string spec_text;
      size_t pos = first + 1;
      while (pos < sum) {
        const size_t nl = text.find('\n', pos);
        spec_text += text.substr(pos + 5, nl - pos - 5) + "\n";
        pos = nl + 1;
      }
      const size_t line_end = text.find('\n', sum);
      text.replace(sum, line_end - sum, "spec-fnv1a64 " + hex(xsq::fnv1a64(spec_text)));
    }
  }
  return text + "end fnv1a64 " + hex(xsq::fnv1a64(text)) + "\n";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) text = with_checksums(text);
  static const std::string path =
      std::string(P_tmpdir) + "/xsq-fuzz-part-" + std::to_string(getpid()) + ".xsqpart";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
  }
  try {
    const xsq::Part part = xsq::read_part(path);
    if (part.count == 0 || part.count > xsq::kMaxShards || part.shard == 0 ||
        part.shard > part.count)
      std::abort();
  } catch (const xsq::Error&) {
  }
  return 0;
}
