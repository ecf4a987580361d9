// FNV-1a, 64 bits: the library's one content checksum (the runner's part files, the plugin
// probe's cache key). Not a cryptographic hash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace xsq {

// Incremental: feed the bytes in any number of pieces; value() is the hash of all of them.
class Fnv1a64 {
 public:
  void update(const char* data, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      h_ ^= static_cast<unsigned char>(data[i]);
      h_ *= 1099511628211ULL;
    }
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = 14695981039346656037ULL;
};

// The hash of `text`.
inline uint64_t fnv1a64(const std::string& text) {
  Fnv1a64 h;
  h.update(text.data(), text.size());
  return h.value();
}

}  // namespace xsq
