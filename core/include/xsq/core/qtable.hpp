#pragma once

#include "xsq/core/environment.hpp"

namespace xsq {
// A dense |S| x |A| table of doubles, row-major so one state's actions are contiguous.
using QTable = Matrix;
}  // namespace xsq
