#include "xsq/core/rng.hpp"

#include "xsq/core/error.hpp"

namespace xsq {

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

uint64_t derive_seed(uint64_t seed, uint64_t stream, uint64_t index) {
  uint64_t s = seed;
  uint64_t a = splitmix64(s);
  s = a ^ (stream * 0xd1b54a32d192ed03ULL);
  uint64_t b = splitmix64(s);
  s = b ^ (index * 0x8cb92ba72f3d8dd7ULL);
  return splitmix64(s);
}

void Rng::reseed(uint64_t seed) {
  uint64_t s = seed;
  for (auto& w : s_) w = splitmix64(s);
  // xoshiro256** must not start from the all-zero state; SplitMix64 never gives four zeros, but
  // be explicit.
  if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
}

void Rng::set_state(const std::array<uint64_t, 4>& state) {
  if ((state[0] | state[1] | state[2] | state[3]) == 0)
    fail(ErrorCode::InvalidArgument, "a random stream's state is all zero (xoshiro256** never is)");
  for (size_t i = 0; i < 4; ++i) s_[i] = state[i];
}

}  // namespace xsq
