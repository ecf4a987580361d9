// Shared by the GoogleTest files of the core.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "xsq/core/agent.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/gridworld.hpp"

// Expects `needle` in `haystack` (a message), and prints the message when it is not.
#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

namespace xsq::test {

// Runs `fn`, expects an xsq::Error with `code` and returns its message ("" when none was thrown,
// which fails the test).
template <typename Fn>
std::string error_of(Fn fn, ErrorCode code) {
  try {
    fn();
  } catch (const Error& e) {
    EXPECT_EQ(static_cast<int>(e.code()), static_cast<int>(code)) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no xsq::Error thrown";
  return "";
}

// The code of the xsq::Error `f` throws, ErrorCode::Ok when it throws none.
template <typename F>
ErrorCode code_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.code();
  }
  return ErrorCode::Ok;
}

// A double for the writer/reader property tests: with `bad`, one of inf, -inf and NaN; else half
// the time one of `special` (the extreme but finite values a test cares about), else a random
// finite bit pattern.
template <size_t N>
double property_double(std::mt19937_64& gen, bool bad, const double (&special)[N]) {
  if (bad) {
    const double non_finite[] = {std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(),
                                 std::numeric_limits<double>::quiet_NaN()};
    return non_finite[gen() % 3];
  }
  if (gen() % 2 == 0) return special[gen() % N];
  for (;;) {
    const uint64_t bits = gen();
    double v = 0;
    std::memcpy(&v, &bits, sizeof v);
    if (std::isfinite(v)) return v;
  }
}

// A constant epsilon schedule at `e`.
inline EpsilonSchedule constant_epsilon(double e) {
  EpsilonSchedule s;
  s.kind = EpsilonSchedule::Kind::Constant;
  s.start = e;
  return s;
}

// The first release's built-in map ("map A"), shipped as a map file: the tests that pin its
// geometry and its optima run on it (the built-in scenarios use map B).
inline GridMap map_a() {
  return GridMap::load(std::string(XSQ_TEST_FIXTURES) + "/maps/map-a.map");
}
// Scenario k's options on map A.
inline GridWorld map_a_scenario(int32_t k) {
  return GridWorld(map_a(), scenario_options(k));
}

}  // namespace xsq::test
