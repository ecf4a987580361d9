#include "format.hpp"

#include <algorithm>
#include <cstdio>

namespace xsq::plugins {

namespace {

std::string format_short(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string format_vector(const double* v, size_t n) {
  std::string s = "[";
  const size_t shown = std::min<size_t>(n, 8);
  for (size_t i = 0; i < shown; ++i) {
    if (i > 0) s += ", ";
    s += format_short(v[i]);
  }
  if (shown < n) s += ", ... (" + std::to_string(n) + " values)";
  return s + "]";
}

}  // namespace

std::string format_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string format_pair(const PairView& p) {
  return "(state " + format_vector(p.state, p.state_len) + ", action " +
         format_vector(p.action, p.action_len) + ")";
}

}  // namespace xsq::plugins
