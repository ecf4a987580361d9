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

  // Inline: the training loop draws on every step.
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform double in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n); n must be > 0. Lemire's multiply-and-reject method: unbiased.
  uint64_t bounded(uint64_t n) {
    // Lemire, "Fast Random Integer Generation in an Interval" (2019), with 128-bit products.
    uint64_t x = next_u64();
    __uint128_t m = static_cast<__uint128_t>(x) * n;
    auto low = static_cast<uint64_t>(m);
    if (low < n) {
      const uint64_t threshold = (0 - n) % n;
      while (low < threshold) {
        x = next_u64();
        m = static_cast<__uint128_t>(x) * n;
        low = static_cast<uint64_t>(m);
      }
    }
    return static_cast<uint64_t>(m >> 64);
  }

  // The four words of the generator's state, for checkpoints (checkpoint.hpp): set_state(state())
  // continues the stream exactly. set_state refuses the all-zero state, which xoshiro256** never
  // leaves (Error(InvalidArgument)).
  std::array<uint64_t, 4> state() const { return {s_[0], s_[1], s_[2], s_[3]}; }
  void set_state(const std::array<uint64_t, 4>& state);

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace xsq
