#pragma once
// PCG32 (O'Neill 2014), as in pbrt-v4: small state, good statistics, and streams that make each pixel's
// random numbers depend only on (seed, pixel), never on which thread renders it.
#include <cstdint>

#include "core/vec.h"

namespace pf {

class Rng {
 public:
  Rng() { set_sequence(0, 0x853c49e6748fea9bULL); }
  Rng(uint64_t seq_index, uint64_t seed) { set_sequence(seq_index, seed); }
  void set_sequence(uint64_t seq_index, uint64_t seed) {
    state_ = 0u;
    inc_ = (seq_index << 1u) | 1u;
    next_u32();
    state_ += seed;
    next_u32();
  }
  uint32_t next_u32() {
    uint64_t old = state_;
    state_ = old * 0x5851f42d4c957f2dULL + inc_;
    uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31));
  }
  // Uniform in [0, 1).
  double uniform() { return next_u32() * 0x1p-32; }
  float uniform_f() {
    float v = static_cast<float>(next_u32() >> 8) * 0x1p-24f;
    return v;
  }

 private:
  uint64_t state_ = 0, inc_ = 0;
};

// Two draws as a Vec2, y drawn first. In Vec2(rng.uniform(), rng.uniform()) the order of the two draws
// is unspecified (gcc evaluates such arguments right to left, clang left to right), so a gcc and a
// clang build sampled different points from one seed. Every draw of several values in one expression
// is now sequenced; y first is the order gcc used, so the gcc builds' numbers (tests,
// docs/benchmarks.md) stay what they were and a clang build now reproduces them.
inline Vec2 uniform2(Rng& rng) {
  const double y = rng.uniform();
  const double x = rng.uniform();
  return {x, y};
}

// A 64-bit mix (splitmix64 finaliser) to derive independent stream ids from several integers.
inline uint64_t mix_bits(uint64_t v) {
  v ^= v >> 31;
  v *= 0x7fb5d329728ea185ULL;
  v ^= v >> 27;
  v *= 0x81dadef4bc2dd44dULL;
  v ^= v >> 33;
  return v;
}
inline uint64_t hash_ids(uint64_t a, uint64_t b, uint64_t c = 0) {
  return mix_bits(a * 0x9E3779B97F4A7C15ULL ^ mix_bits(b + 0x632BE59BD9B4E019ULL) ^ mix_bits(c + 7));
}

}  // namespace pf
