// initialPass: M_init candidates a pixel from the source pdf (resampling.h's sampleInitial),
// laid out as arrays of the pixel's candidates so that each step runs over all of them at once:
// the random numbers (one pcg4d block a candidate, a loop the compiler vectorizes), the light
// picks, the targets p_hat grouped by emitter type (a branch that stays predicted instead of a
// coin flip per candidate in a scene of mixed lights), then the streamed selection in candidate
// order. Every float is computed by the same expression in the same order as the scalar
// sampleInitial, so the images are bit-identical to it (tests/test_embree_fast_passes.py).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "candidate_targets.h"
#include "passes.h"
#include "resampling.h"
#include "rng.h"

namespace vr {
namespace {

// One pixel's candidates, structure of arrays (one per thread: no allocation per pixel).
struct InitialCandidates {
  float u0[kMaxInitialSamples], u1[kMaxInitialSamples], u2[kMaxInitialSamples], uSelect[kMaxInitialSamples];
  int emitter[kMaxInitialSamples];   // the light pick; the sample is (emitter, u1, u2)
  float pHat[kMaxInitialSamples], pSrc[kMaxInitialSamples], w[kMaxInitialSamples];
  int order[kMaxInitialSamples];     // candidate indices grouped by emitter type
};

constexpr int kEmitterTypes = 16;   // EmitterType values are small ints; the rest share a bucket

// The targets and source pdfs of the candidates, one emitter type at a time.
void evaluateTargets(const Surface& s, const EmitterSet& emitters, const EmitterTable& table, int n,
                     InitialCandidates& c) {
  int count[kEmitterTypes] = {0}, bucket[kMaxInitialSamples];
  for (int j = 0; j < n; ++j) {
    c.pHat[j] = c.pSrc[j] = 0;
    int t = c.emitter[j] < 0 ? -1 : table.type[size_t(c.emitter[j])];
    bucket[j] = t < 0 ? -1 : (t < kEmitterTypes - 1 ? t : kEmitterTypes - 1);
    if (bucket[j] >= 0) ++count[bucket[j]];
  }
  int start[kEmitterTypes], fill[kEmitterTypes], total = 0;
  for (int t = 0; t < kEmitterTypes; ++t) { start[t] = fill[t] = total; total += count[t]; }
  for (int j = 0; j < n; ++j)
    if (bucket[j] >= 0) c.order[fill[bucket[j]]++] = j;
  for (int t = 0; t < kEmitterTypes; ++t) {
    if (count[t] == 0) continue;
    // The last bucket gathers unknown types: one candidate at a time, each with its own type.
    const int step = t == kEmitterTypes - 1 ? 1 : count[t];
    for (int k = start[t]; k < start[t] + count[t]; k += step)
      evaluateTargetsOfType(EmitterType(table.type[size_t(c.emitter[c.order[k]])]), s, emitters, table, c.emitter,
                            c.u1, c.u2, c.order + k, step, c.pHat, c.pSrc);
  }
}

Reservoir sampleInitialBatched(const Surface& s, const EmitterSet& emitters, const EmitterTable& table,
                               int numCandidates, uint32_t seed, int frame, uint32_t pixel, InitialCandidates& c) {
  // Draw order per candidate (light pick, point (2), selection): four draws, one pcg4d block;
  // candidate j's block is the stream's j-th, as in the scalar Rng.
  const int n = numCandidates;
  randomBlocks(seed, uint32_t(frame), pixel, Stream::Initial, n, c.u0, c.u1, c.u2, c.uSelect);
  sampleEmitters(emitters, n, c.u0, c.emitter);
  evaluateTargets(s, emitters, table, n, c);
  risWeights(n, c.emitter, c.pHat, c.pSrc, c.w);
  RisStream ris;
  for (int j = 0; j < n; ++j) ris.risAdd(j, c.w[j], c.uSelect[j]);
  Reservoir r;
  r.M = 1;
  if (ris.selected < 0) return r;
  const int j = ris.selected;
  r.y = LightSample{c.emitter[j], c.u1[j], c.u2[j]};
  r.W = ris.weightSum / c.pHat[j];
  r.pHatHere = c.pHat[j];
  if (!(r.W > 0) || !std::isfinite(r.W)) r.clearSample();
  return r;
}

}  // namespace

bool scalarPasses() {
  static const bool scalar = [] {
    const char* v = std::getenv("VISREUSE_EMBREE_SCALAR_PASSES");
    return v && *v && std::string(v) != "0";
  }();
  return scalar;
}

uint64_t initialPass(const PassContext& ctx, std::vector<Reservoir>& canonical) {
  const GBuffer& G = ctx.cur.gbuffer;
  const InitialSamplingParams& P = ctx.params.initial;
  const int W = G.width, H = G.height;
  const bool scalar = scalarPasses();
  const EmitterTable table(ctx.cur.emitters);
  uint64_t rays = 0;
#pragma omp parallel reduction(+ : rays)
  {
    InitialCandidates candidates;   // one per thread
#pragma omp for schedule(dynamic, 4)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        size_t i = size_t(y) * W + x;
        const Surface& s = G.surfaces[i];
        if (!s.valid) { canonical[i] = Reservoir(); continue; }
        Reservoir r;
        if (scalar) {
          Rng rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Initial);
          r = sampleInitial(s, ctx.cur.emitters, P.numInitialSamples, rng);
        } else {
          r = sampleInitialBatched(s, ctx.cur.emitters, table, P.numInitialSamples, ctx.seed, ctx.frame, uint32_t(i),
                                   candidates);
        }
        if (P.enableInitialVisibility && !r.empty()) {
          traceVisibility(r, s, ctx.cur.emitters, ctx.tracer, x, y, rays);
          if (P.discardInvisibleInitial && r.vbar == 0) r.clearSample();   // Bitterli 2020
        }
        canonical[i] = r;
      }
  }
  return rays;
}

}  // namespace vr
