// Error types of the core. Every failure of the core is an xsq::Error carrying a code; the C ABI
// maps the code one to one onto xsq_status (the numbers are the same and pinned there).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace xsq {

enum class ErrorCode : int {
  Ok = 0,
  NullArgument = 1,
  InvalidArgument = 2,
  OutOfRange = 3,
  UnknownKey = 4,
  WrongType = 5,
  Parse = 6,
  Io = 7,
  BufferTooSmall = 8,
  Callback = 9,
  Numeric = 10,
  UnknownName = 11,
  OutOfMemory = 12,
  Internal = 13,
  PluginNotLoadable = 14,
  PluginNoEntry = 15,
  PluginAbiMismatch = 16,
  PluginStructSize = 17,
  PluginMissingFunction = 18,
  PluginInvalidName = 19,
  PluginDuplicate = 20,
  PluginCreate = 21,
  PluginContract = 22,
  State = 23,
  Cancelled = 24,
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const noexcept { return code_; }

 private:
  ErrorCode code_;
};

[[noreturn]] inline void fail(ErrorCode code, const std::string& message) {
  throw Error(code, message);
}

// Throws Error(OutOfRange) "<what> <id> outside [0, <count>)". Out of line and cold, so that
// check_id stays a compare and a branch where it is inlined into a step.
[[noreturn]] [[gnu::cold]] void fail_id(int64_t id, int64_t count, const char* what);

// Error(OutOfRange) "<what> <id> outside [0, <count>)" unless 0 <= id < count.
inline void check_id(int64_t id, int64_t count, const char* what) {
  if (__builtin_expect(id < 0 || id >= count, 0)) fail_id(id, count, what);
}

}  // namespace xsq
