#include "xsq/core/error.hpp"

namespace xsq {

void fail_id(int64_t id, int64_t count, const char* what) {
  fail(ErrorCode::OutOfRange, std::string(what) + " " + std::to_string(id) + " outside [0, " +
                                  std::to_string(count) + ")");
}

}  // namespace xsq
