// Counter-based random numbers: every draw is a pure function of (seed, frame, pixel, pass,
// index), so images do not depend on thread count or on which rays a method traces. That is
// what makes `wyman2021` and `restir` comparable sample for sample (METHODS.md).
#pragma once
#include <cstdint>

namespace vr {

inline uint32_t pcgHash(uint32_t v) {
  uint32_t state = v * 747796405u + 2891336453u;
  uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// Passes draw from separate streams so adding a draw to one pass never shifts another.
enum class Stream : uint32_t { Initial = 1, Temporal, Spatial, Schedule, Reference, Vpl, RawBench };

struct Rng {
  uint32_t state;
  Rng(uint32_t seed, uint32_t frame, uint32_t pixel, Stream stream)
      : state(pcgHash(seed ^ pcgHash(frame ^ pcgHash(pixel ^ pcgHash(uint32_t(stream) * 0x9E3779B9u))))) {}
  uint32_t nextU32() { state = pcgHash(state); return state; }
  // Uniform in [0, 1): 24 mantissa bits, never 1.0.
  float next() { return float(nextU32() >> 8) * (1.0f / 16777216.0f); }
};

}  // namespace vr
