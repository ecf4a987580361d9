// Internal to the C ABI: the exception firewall, the thread-local last error, argument checks.
// Every extern "C" entry point that can fail is written as
//
//   XSQ_API xsq_status xsq_thing_verb(xsq_thing* thing, int32_t n, double* out) {
//     XSQ_TRY("xsq_thing_verb") {
//       XSQ_CHECK_NOT_NULL(thing);
//       XSQ_CHECK_NOT_NULL(out);
//       ...
//       return xsq::capi::ok();
//     }
//     XSQ_CATCH
//   }
//
// XSQ_CATCH maps xsq::Error to its code, std::bad_alloc to XSQ_ERR_OUT_OF_MEMORY, anything else to
// XSQ_ERR_INTERNAL, and records "<function>: <message>" as the thread's last error.
#pragma once

#include <new>
#include <string>

#include "xsq/core/error.hpp"
#include "xsq/xsq.h"

namespace xsq::capi {

// Records the last error of this thread and returns `status`.
xsq_status set_error(xsq_status status, const std::string& message);
// Clears the last error and returns XSQ_OK.
xsq_status ok();
inline xsq_status to_status(ErrorCode code) {
  return static_cast<xsq_status>(code);
}

// A handle or pointer argument that must not be NULL.
[[noreturn]] void throw_null(const char* argument);

// The message a failing callback of the caller's (a similarity's or an environment's) recorded
// with xsq_similarity_set_callback_error / xsq_env_set_callback_error, on its thread: cleared
// before each callback, taken (and cleared) after a failed one; "" when none was given.
void clear_callback_error();
void set_callback_error(const char* message);
std::string take_callback_error();

}  // namespace xsq::capi

#define XSQ_TRY(function_name)                    \
  const char* xsq_capi_function_ = function_name; \
  try

#define XSQ_CATCH                                                                                \
  catch (const ::xsq::Error& e) {                                                                \
    return ::xsq::capi::set_error(::xsq::capi::to_status(e.code()),                              \
                                  std::string(xsq_capi_function_) + ": " + e.what());            \
  }                                                                                              \
  catch (const std::bad_alloc&) {                                                                \
    return ::xsq::capi::set_error(XSQ_ERR_OUT_OF_MEMORY,                                         \
                                  std::string(xsq_capi_function_) + ": out of memory");          \
  }                                                                                              \
  catch (const std::exception& e) {                                                              \
    return ::xsq::capi::set_error(                                                               \
        XSQ_ERR_INTERNAL, std::string(xsq_capi_function_) + ": internal error: " + e.what());    \
  }                                                                                              \
  catch (...) {                                                                                  \
    return ::xsq::capi::set_error(XSQ_ERR_INTERNAL,                                              \
                                  std::string(xsq_capi_function_) + ": unknown internal error"); \
  }

// Fails with XSQ_ERR_NULL_ARGUMENT and "<function>: argument '<name>' is NULL".
#define XSQ_CHECK_NOT_NULL(arg)                          \
  do {                                                   \
    if ((arg) == nullptr) ::xsq::capi::throw_null(#arg); \
  } while (0)

#include <cstring>

namespace xsq::capi {

// Copies n values into a caller-allocated buffer (length query when buffer is NULL and len 0).
template <typename T>
void copy_out(const T* src, size_t n, T* buffer, size_t buffer_len, size_t* out_len) {
  if (buffer == nullptr && buffer_len != 0) throw_null("buffer");
  if (out_len != nullptr) *out_len = n;
  if (buffer == nullptr) return;
  if (buffer_len < n)
    fail(ErrorCode::BufferTooSmall, "buffer holds " + std::to_string(buffer_len) + " but " +
                                        std::to_string(n) + " are needed (buffer_len)");
  if (n > 0) std::memcpy(buffer, src, n * sizeof(T));
}

// Copies a string with its NUL; *out_len gets its length without the NUL.
inline void copy_string(const std::string& s, char* buffer, size_t buffer_len, size_t* out_len) {
  if (buffer == nullptr && buffer_len != 0) throw_null("buffer");
  if (out_len != nullptr) *out_len = s.size();
  if (buffer == nullptr) return;
  if (buffer_len < s.size() + 1)
    fail(ErrorCode::BufferTooSmall, "buffer holds " + std::to_string(buffer_len) + " bytes but " +
                                        std::to_string(s.size() + 1) + " are needed (buffer_len)");
  std::memcpy(buffer, s.c_str(), s.size() + 1);
}

}  // namespace xsq::capi
