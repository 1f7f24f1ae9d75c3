// Counter-based random numbers, word for word renderers/embree/src/rng.h: pcg4d (Jarzynski &
// Olano 2020) of (pixel, frame, seed, stream << 24 | block), four words a hash, so the same
// seed draws the same numbers on the Embree and the Vulkan backend.
#ifndef VR_RNG_GLSL
#define VR_RNG_GLSL

const uint STREAM_INITIAL = 1u, STREAM_TEMPORAL = 2u, STREAM_SPATIAL = 3u, STREAM_SCHEDULE = 4u,
           STREAM_REFERENCE = 5u, STREAM_VPL = 6u, STREAM_RAWBENCH = 7u;
const uint STREAM_SHIFT = 24u;

uvec4 pcg4d(uvec4 v) {
  v = v * 1664525u + 1013904223u;
  v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
  v ^= v >> 16u;
  v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
  return v;
}

struct Rng {
  uint pixel, frame, seed, counter;
  uvec4 words;
  int used;
};

Rng makeRng(uint seed, uint frame, uint pixel, uint stream) {
  Rng r;
  r.pixel = pixel; r.frame = frame; r.seed = seed; r.counter = stream << STREAM_SHIFT;
  r.words = uvec4(0u);
  r.used = 4;
  return r;
}

// The generator as it stands after `draws` draws (to resume a stream in a later dispatch).
Rng makeRngAt(uint seed, uint frame, uint pixel, uint stream, uint draws) {
  Rng r = makeRng(seed, frame, pixel, stream);
  r.counter += draws / 4u;
  if (draws % 4u != 0u) {
    r.words = pcg4d(uvec4(r.pixel, r.frame, r.seed, r.counter));
    r.counter += 1u;
    r.used = int(draws % 4u);
  }
  return r;
}

uint rngNextU32(inout Rng r) {
  if (r.used == 4) {
    r.words = pcg4d(uvec4(r.pixel, r.frame, r.seed, r.counter));
    r.counter += 1u;
    r.used = 0;
  }
  uint w = r.words[r.used];
  r.used += 1;
  return w;
}

// Uniform in [0, 1): 24 mantissa bits, never 1.0 (exact in float, as in rng.h).
float rngNext(inout Rng r) { return float(rngNextU32(r) >> 8u) * (1.0 / 16777216.0); }

#endif
