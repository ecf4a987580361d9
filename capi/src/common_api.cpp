#include <string>

#include "capi_internal.hpp"

namespace {
thread_local std::string last_error_message;
// What the caller's failing callback said (xsq_*_set_callback_error), on its thread.
thread_local std::string callback_error_message;

// The numbers of xsq_status and xsq::ErrorCode are one and the same.
using xsq::ErrorCode;
static_assert(XSQ_OK == static_cast<int>(ErrorCode::Ok));
static_assert(XSQ_ERR_NULL_ARGUMENT == static_cast<int>(ErrorCode::NullArgument));
static_assert(XSQ_ERR_INVALID_ARGUMENT == static_cast<int>(ErrorCode::InvalidArgument));
static_assert(XSQ_ERR_OUT_OF_RANGE == static_cast<int>(ErrorCode::OutOfRange));
static_assert(XSQ_ERR_UNKNOWN_KEY == static_cast<int>(ErrorCode::UnknownKey));
static_assert(XSQ_ERR_WRONG_TYPE == static_cast<int>(ErrorCode::WrongType));
static_assert(XSQ_ERR_PARSE == static_cast<int>(ErrorCode::Parse));
static_assert(XSQ_ERR_IO == static_cast<int>(ErrorCode::Io));
static_assert(XSQ_ERR_BUFFER_TOO_SMALL == static_cast<int>(ErrorCode::BufferTooSmall));
static_assert(XSQ_ERR_CALLBACK == static_cast<int>(ErrorCode::Callback));
static_assert(XSQ_ERR_NUMERIC == static_cast<int>(ErrorCode::Numeric));
static_assert(XSQ_ERR_UNKNOWN_NAME == static_cast<int>(ErrorCode::UnknownName));
static_assert(XSQ_ERR_OUT_OF_MEMORY == static_cast<int>(ErrorCode::OutOfMemory));
static_assert(XSQ_ERR_INTERNAL == static_cast<int>(ErrorCode::Internal));
static_assert(XSQ_ERR_PLUGIN_NOT_LOADABLE == static_cast<int>(ErrorCode::PluginNotLoadable));
static_assert(XSQ_ERR_PLUGIN_NO_ENTRY == static_cast<int>(ErrorCode::PluginNoEntry));
static_assert(XSQ_ERR_PLUGIN_ABI_MISMATCH == static_cast<int>(ErrorCode::PluginAbiMismatch));
static_assert(XSQ_ERR_PLUGIN_STRUCT_SIZE == static_cast<int>(ErrorCode::PluginStructSize));
static_assert(XSQ_ERR_PLUGIN_MISSING_FUNCTION ==
              static_cast<int>(ErrorCode::PluginMissingFunction));
static_assert(XSQ_ERR_PLUGIN_INVALID_NAME == static_cast<int>(ErrorCode::PluginInvalidName));
static_assert(XSQ_ERR_PLUGIN_DUPLICATE == static_cast<int>(ErrorCode::PluginDuplicate));
static_assert(XSQ_ERR_PLUGIN_CREATE == static_cast<int>(ErrorCode::PluginCreate));
static_assert(XSQ_ERR_PLUGIN_CONTRACT == static_cast<int>(ErrorCode::PluginContract));
static_assert(XSQ_ERR_STATE == static_cast<int>(ErrorCode::State));
static_assert(XSQ_ERR_CANCELLED == static_cast<int>(ErrorCode::Cancelled));
}  // namespace

namespace xsq::capi {

xsq_status set_error(xsq_status status, const std::string& message) {
  try {
    last_error_message = message;
  } catch (...) {
    // Out of memory while recording the message: keep the status.
  }
  return status;
}

xsq_status ok() {
  last_error_message.clear();
  return XSQ_OK;
}

void throw_null(const char* argument) {
  fail(ErrorCode::NullArgument, std::string("argument '") + argument + "' is NULL");
}

void clear_callback_error() {
  callback_error_message.clear();
}

void set_callback_error(const char* message) {
  try {
    callback_error_message = message != nullptr ? message : "";
  } catch (...) {
    // Out of memory while copying the message: the call still fails, without a message.
  }
}

std::string take_callback_error() {
  std::string m = std::move(callback_error_message);
  callback_error_message.clear();
  return m;
}

}  // namespace xsq::capi

extern "C" {

XSQ_API const char* xsq_last_error(void) {
  return last_error_message.c_str();
}

XSQ_API const char* xsq_status_string(xsq_status status) {
  switch (status) {
    case XSQ_OK:
      return "ok";
    case XSQ_ERR_NULL_ARGUMENT:
      return "a required argument is NULL";
    case XSQ_ERR_INVALID_ARGUMENT:
      return "invalid argument";
    case XSQ_ERR_OUT_OF_RANGE:
      return "out of range";
    case XSQ_ERR_UNKNOWN_KEY:
      return "unknown configuration key";
    case XSQ_ERR_WRONG_TYPE:
      return "wrong value type";
    case XSQ_ERR_PARSE:
      return "parse error";
    case XSQ_ERR_IO:
      return "input/output error";
    case XSQ_ERR_BUFFER_TOO_SMALL:
      return "buffer too small";
    case XSQ_ERR_CALLBACK:
      return "callback failed";
    case XSQ_ERR_NUMERIC:
      return "invalid number";
    case XSQ_ERR_UNKNOWN_NAME:
      return "unknown name";
    case XSQ_ERR_OUT_OF_MEMORY:
      return "out of memory";
    case XSQ_ERR_INTERNAL:
      return "internal error";
    case XSQ_ERR_PLUGIN_NOT_LOADABLE:
      return "plugin not loadable";
    case XSQ_ERR_PLUGIN_NO_ENTRY:
      return "plugin has no entry symbol";
    case XSQ_ERR_PLUGIN_ABI_MISMATCH:
      return "plugin ABI mismatch";
    case XSQ_ERR_PLUGIN_STRUCT_SIZE:
      return "plugin descriptor too small";
    case XSQ_ERR_PLUGIN_MISSING_FUNCTION:
      return "plugin misses a required function";
    case XSQ_ERR_PLUGIN_INVALID_NAME:
      return "invalid plugin name";
    case XSQ_ERR_PLUGIN_DUPLICATE:
      return "duplicate plugin name";
    case XSQ_ERR_PLUGIN_CREATE:
      return "plugin instance creation failed";
    case XSQ_ERR_PLUGIN_CONTRACT:
      return "plugin broke the similarity contract";
    case XSQ_ERR_STATE:
      return "call out of order";
    case XSQ_ERR_CANCELLED:
      return "cancelled";
  }
  return "unknown status";
}

XSQ_API int32_t xsq_version_number(void) {
  return XSQ_VERSION_NUMBER;
}
XSQ_API const char* xsq_version_string(void) {
  return XSQ_VERSION_STRING;
}
XSQ_API int32_t xsq_abi_version(void) {
  return XSQ_ABI_VERSION;
}

}  // extern "C"
