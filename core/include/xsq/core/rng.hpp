// A portable random number generator: xoshiro256** (Blackman & Vigna) seeded through SplitMix64,
// with our own bounded-integer and [0,1) draws, so that a seed gives the same stream on every
// compiler and standard library (std:: distributions are not portable).
#pragma once

#include <array>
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

  // The four words of the generator's state, for checkpoints (checkpoint.hpp): set_state(state())
  // continues the stream exactly. set_state refuses the all-zero state, which xoshiro256** never
  // leaves (Error(InvalidArgument)).
  std::array<uint64_t, 4> state() const { return {s_[0], s_[1], s_[2], s_[3]}; }
  void set_state(const std::array<uint64_t, 4>& state);

 private:
  uint64_t s_[4];
};

}  // namespace xsq
