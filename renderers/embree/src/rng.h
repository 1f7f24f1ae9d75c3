// Counter-based random numbers: every draw is a pure function of (pixel, frame, seed, pass,
// index), so images do not depend on thread count or on which rays a method traces. That is
// what makes `wyman2021` and `restir` comparable sample for sample (docs/spec.md).
//
// The hash is pcg4d (Jarzynski & Olano, JCGT 2020), a bijection of four 32-bit words: distinct
// inputs never share an output sequence. (Iterating a 32-bit hash on its own output instead
// lets streams of different pixels merge, which correlates pixels and fools Z-tests.)
#pragma once
#include <cstdint>

namespace vr {

// Passes draw from separate streams so adding a draw to one pass never shifts another.
enum class Stream : uint32_t { Initial = 1, Temporal, Spatial, Schedule, Reference, Vpl, RawBench };

inline void pcg4d(uint32_t v[4]) {
  for (int i = 0; i < 4; ++i) v[i] = v[i] * 1664525u + 1013904223u;
  v[0] += v[1] * v[3]; v[1] += v[2] * v[0]; v[2] += v[0] * v[1]; v[3] += v[1] * v[2];
  for (int i = 0; i < 4; ++i) v[i] ^= v[i] >> 16u;
  v[0] += v[1] * v[3]; v[1] += v[2] * v[0]; v[2] += v[0] * v[1]; v[3] += v[1] * v[2];
}

constexpr uint32_t kStreamShift = 24;   // the low 24 bits count hash blocks: 64M draws per pixel and pass

// One pcg4d call yields four words; draw i is word i % 4 of the hash of block i / 4.
struct Rng {
  uint32_t pixel, frame, seed, counter;
  uint32_t words[4];
  int used = 4;
  Rng(uint32_t seed_, uint32_t frame_, uint32_t pixel_, Stream stream)
      : pixel(pixel_), frame(frame_), seed(seed_), counter(uint32_t(stream) << kStreamShift) {}
  uint32_t nextU32() {
    if (used == 4) {
      // pcg4d on four scalars, stored once: building the block in `words` (or packing the
      // just-stored fields into one vector) stalled on store forwarding, a fifth of the
      // spatial pass (measured).
      uint32_t a = pixel * 1664525u + 1013904223u, b = frame * 1664525u + 1013904223u;
      uint32_t c = seed * 1664525u + 1013904223u, d = counter++ * 1664525u + 1013904223u;
      a += b * d; b += c * a; c += a * b; d += b * c;
      a ^= a >> 16u; b ^= b >> 16u; c ^= c >> 16u; d ^= d >> 16u;
      a += b * d; b += c * a; c += a * b; d += b * c;
      words[0] = a; words[1] = b; words[2] = c; words[3] = d;
      used = 0;
    }
    return words[used++];
  }
  // Uniform in [0, 1): 24 mantissa bits, never 1.0.
  float next() { return float(nextU32() >> 8) * (1.0f / 16777216.0f); }
};

inline float unitFloat(uint32_t w) { return float(w >> 8) * (1.0f / 16777216.0f); }

// The first `n` blocks of a stream at once, one array per word: out0[j]..out3[j] are draws
// 4j..4j+3 of Rng(seed, frame, pixel, stream). Written as element-wise loops over j (pcg4d's
// steps on arrays) so that the compiler runs them on SIMD lanes.
inline void randomBlocks(uint32_t seed, uint32_t frame, uint32_t pixel, Stream stream, int n, float* out0,
                         float* out1, float* out2, float* out3) {
  constexpr int kLanes = 8;
  const uint32_t counter0 = uint32_t(stream) << kStreamShift;
  // The three inputs every lane shares, as scalars, and each lane's whole pcg4d in one loop body:
  // written as a loop a step (arrays filled lane by lane), GCC ran the rounds on scalars and
  // the conversion's vector load waited on their stores (no store forwarding).
  const uint32_t a0 = pixel * 1664525u + 1013904223u, b0 = frame * 1664525u + 1013904223u;
  const uint32_t c0 = seed * 1664525u + 1013904223u;
  for (int base = 0; base < n; base += kLanes) {
    float w0[kLanes], w1[kLanes], w2[kLanes], w3[kLanes];
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) {
      uint32_t a = a0, b = b0, c = c0, d = (counter0 + uint32_t(base + l)) * 1664525u + 1013904223u;
      a += b * d; b += c * a; c += a * b; d += b * c;
      a ^= a >> 16u; b ^= b >> 16u; c ^= c >> 16u; d ^= d >> 16u;
      a += b * d; b += c * a; c += a * b; d += b * c;
      w0[l] = unitFloat(a);
      w1[l] = unitFloat(b);
      w2[l] = unitFloat(c);
      w3[l] = unitFloat(d);
    }
    const int m = n - base < kLanes ? n - base : kLanes;
    for (int l = 0; l < m; ++l) {
      out0[base + l] = w0[l];
      out1[base + l] = w1[l];
      out2[base + l] = w2[l];
      out3[base + l] = w3[l];
    }
  }
}

}  // namespace vr
