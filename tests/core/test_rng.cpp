#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "xsq/core/rng.hpp"

using xsq::Rng;

// Expected values from an independent Python implementation of SplitMix64 seeding, xoshiro256**,
// the 53-bit uniform and Lemire's bounded draw (the same definitions, written separately).
TEST(Rng, ReferenceStreamSeed0) {
  Rng r(0);
  EXPECT_EQ(r.next_u64(), 0x99ec5f36cb75f2b4ULL);
  EXPECT_EQ(r.next_u64(), 0xbf6e1f784956452aULL);
  EXPECT_EQ(r.next_u64(), 0x1a5f849d4933e6e0ULL);
  EXPECT_EQ(r.next_u64(), 0x6aa594f1262d2d2cULL);
}

TEST(Rng, ReferenceStreamSeed42) {
  Rng r(42);
  EXPECT_EQ(r.next_u64(), 0x15780b2e0c2ec716ULL);
  EXPECT_EQ(r.next_u64(), 0x6104d9866d113a7eULL);
  EXPECT_EQ(r.next_u64(), 0xae17533239e499a1ULL);
  EXPECT_EQ(r.next_u64(), 0xecb8ad4703b360a1ULL);
}

TEST(Rng, ReferenceUniform) {
  Rng r(7);
  EXPECT_EQ(r.uniform(), 0.7005764821796896);
  EXPECT_EQ(r.uniform(), 0.2787512294737843);
  EXPECT_EQ(r.uniform(), 0.8396274618764198);
}

TEST(Rng, ReferenceBounded) {
  Rng r(7);
  const std::vector<uint64_t> ten = {7, 2, 8, 9, 9, 8, 0, 1, 4, 1};
  for (uint64_t v : ten) EXPECT_EQ(r.bounded(10), v);
  const std::vector<uint64_t> three = {1, 2, 2, 2, 1};
  for (uint64_t v : three) EXPECT_EQ(r.bounded(3), v);
}

TEST(Rng, DeriveSeedReference) {
  EXPECT_EQ(xsq::derive_seed(0, 1), 0xda306b13a5b76f99ULL);
  EXPECT_EQ(xsq::derive_seed(5, 3, 2), 0x1edb80b096ded592ULL);
  EXPECT_NE(xsq::derive_seed(5, 3, 2), xsq::derive_seed(5, 3, 3));
  EXPECT_NE(xsq::derive_seed(5, 2, 3), xsq::derive_seed(5, 3, 2));
}

TEST(Rng, ReseedRestartsStream) {
  Rng a(123);
  const uint64_t first = a.next_u64();
  a.next_u64();
  a.reseed(123);
  EXPECT_EQ(a.next_u64(), first);
}

TEST(Rng, UniformInUnitInterval) {
  Rng r(1);
  double sum = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / 100000.0, 0.5, 0.005);  // sd of the mean ~ 0.0009
}

TEST(Rng, BoundedIsUniform) {
  Rng r(2);
  const int n = 7, draws = 140000;
  std::vector<int> count(n, 0);
  for (int i = 0; i < draws; ++i) {
    const uint64_t v = r.bounded(n);
    ASSERT_LT(v, static_cast<uint64_t>(n));
    ++count[v];
  }
  // Expected 20000 each, sd ~ 131: 5 sd.
  for (int c : count) EXPECT_NEAR(c, draws / n, 660);
  Rng one(3);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(one.bounded(1), 0u);
}
