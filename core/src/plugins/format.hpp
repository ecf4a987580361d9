// Numbers and pairs in the messages of the plugin-backed similarity and the contract check.
#pragma once

#include <string>

#include "xsq/core/similarity.hpp"

namespace xsq::plugins {

// All 17 significant digits ("%.17g").
std::string format_number(double v);
// "(state [x, ...], action [m, ...])": up to 8 values of each, 6 significant digits.
std::string format_pair(const PairView& p);

}  // namespace xsq::plugins
