// A portable random number generator: xoshiro256** (Blackman & Vigna) seeded through SplitMix64,
// with our own bounded-integer and [0,1) draws, so that a seed gives the same stream on every
// compiler and standard library (std:: distributions are not portable).
#pragma once

#include <cstdint>

namespace xsq {

// One SplitMix64 step: advances state and returns the next output.
uint64_t splitmix64(uint64_t& state);

// A seed for stream `stream` of run seed `seed` (and an optional sub-stream index). Distinct
// (seed, stream, index) triples give unrelated seeds.
uint64_t derive_seed(uint64_t seed, uint64_t stream, uint64_t index = 0);

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { reseed(seed); }
  void reseed(uint64_t seed);

  uint64_t next_u64();
  // Uniform double in [0, 1) with 53 random bits.
  double uniform();
  // Uniform integer in [0, n); n must be > 0. Lemire's multiply-and-reject method: unbiased.
  uint64_t bounded(uint64_t n);

 private:
  uint64_t s_[4];
};

}  // namespace xsq
