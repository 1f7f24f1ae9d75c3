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
#include <memory>
#include <string>

#include "candidate_targets.h"
#include "lane_clones.h"
#include "passes.h"
#include "resampling.h"
#include "rng.h"

namespace vr {
namespace {

// The candidates of a batch of pixels (a row segment), structure of arrays: candidate j of the
// batch is candidate j % n of pixel j / n. One per thread: no allocation per pixel.
struct InitialCandidates {
  float u0[kMaxLanes], u1[kMaxLanes], u2[kMaxLanes], uSelect[kMaxLanes];
  int emitter[kMaxLanes];   // the light pick; the sample is (emitter, u1, u2)
  float pHat[kMaxLanes], pSrc[kMaxLanes], w[kMaxLanes];
  const Surface* surface[kMaxLanes];
  CandidateContributions contrib;   // filled where the method traces the initial ray
  int order[kMaxLanes];     // candidate indices grouped by emitter type
};

constexpr int kEmitterTypes = 16;   // EmitterType values are small ints; the rest share a bucket

// The targets and source pdfs of `count` candidates, one emitter type at a time.
void evaluateTargets(const EmitterSet& emitters, const EmitterTable& table, int count, int perPixel,
                     bool withContributions, InitialCandidates& c) {
  if (table.allBatched) {   // a pixel's perPixel candidates share its surface
    evaluateMixedTargets(c.surface, emitters, table, c.emitter, c.u1, c.u2, count, c.pHat, c.pSrc,
                         withContributions ? &c.contrib : nullptr, perPixel);
    return;
  }
  int perType[kEmitterTypes] = {0}, bucket[kMaxLanes];
  for (int j = 0; j < count; ++j) {
    c.pHat[j] = c.pSrc[j] = 0;
    int t = c.emitter[j] < 0 ? -1 : table.type[size_t(c.emitter[j])];
    bucket[j] = t < 0 ? -1 : (t < kEmitterTypes - 1 ? t : kEmitterTypes - 1);
    if (bucket[j] >= 0) ++perType[bucket[j]];
  }
  int start[kEmitterTypes], fill[kEmitterTypes], total = 0;
  for (int t = 0; t < kEmitterTypes; ++t) { start[t] = fill[t] = total; total += perType[t]; }
  for (int j = 0; j < count; ++j)
    if (bucket[j] >= 0) c.order[fill[bucket[j]]++] = j;
  for (int t = 0; t < kEmitterTypes; ++t) {
    if (perType[t] == 0) continue;
    // The last bucket gathers unknown types: one candidate at a time, each with its own type.
    const int step = t == kEmitterTypes - 1 ? 1 : perType[t];
    for (int k = start[t]; k < start[t] + perType[t]; k += step)
      evaluateTargetsOfType(EmitterType(table.type[size_t(c.emitter[c.order[k]])]), c.surface, emitters, table,
                            c.emitter, c.u1, c.u2, c.order + k, step, c.pHat, c.pSrc,
                            withContributions ? &c.contrib : nullptr);
  }
}

// RisStream::risAdd of each pixel's candidates 0..n in order, without its branches: half the
// candidates have w = 0 and which ones is random, so branches mispredict. Each pixel's sums run
// in its candidates' order, one lane a pixel (a pixel's steps depend on each other, the pixels'
// do not): the same sums and the same pick as the stream. Written per pixel, GCC still branched
// on w's tests (a tenth of the pass).
VR_LANE_INLINE void selectBranchFree(int count, int n, const float* w, const float* uSelect, float* weightSum,
                                     int* selected) {
  // Candidate-major copies: GCC vectorizes no strided load of a runtime stride n.
  float wT[kMaxLanes], uT[kMaxLanes];
  for (int p = 0; p < count; ++p)
    for (int j = 0; j < n; ++j) {
      wT[j * count + p] = w[p * n + j];
      uT[j * count + p] = uSelect[p * n + j];
    }
  for (int p = 0; p < count; ++p) {
    weightSum[p] = 0;
    selected[p] = -1;
  }
  for (int j = 0; j < n; ++j) {
    const float *wj = wT + j * count, *uj = uT + j * count;
#pragma omp simd
    for (int p = 0; p < count; ++p) {
      const float wp = wj[p], before = weightSum[p], sum = before + wp;
      const bool ok = (wp > 0) & (wp - wp == 0);   // wp - wp == 0: std::isfinite(wp)
      const float ws = ok ? sum : before;
      weightSum[p] = ws;
      const bool above = uj[p] * ws >= wp;
      const int previous = selected[p];
      selected[p] = ok & !above ? j : previous;
    }
  }
}

// Initial RIS of the valid pixels `pixels[0..count)`, n candidates each, into out[0..count);
// with `selected`, also the selected sample's contribution at the pixel (out[p] not empty).
VR_LANE_CLONES void sampleInitialBatched(const GBuffer& G, const EmitterSet& emitters, const EmitterTable& table, int n,
                          uint32_t seed, int frame, const int* pixels, int count, InitialCandidates& c,
                          Reservoir* out, LightContribution* selected) {
  // Draw order per candidate (light pick, point (2), selection): four draws, one pcg4d block;
  // candidate j's block is its pixel stream's j-th, as in the scalar Rng.
  for (int p = 0; p < count; ++p) {
    const int o = p * n;
    randomBlocks(seed, uint32_t(frame), uint32_t(pixels[p]), Stream::Initial, n, c.u0 + o, c.u1 + o, c.u2 + o,
                 c.uSelect + o);
    for (int j = 0; j < n; ++j) c.surface[o + j] = &G.surfaces[size_t(pixels[p])];
  }
  const int lanes = count * n;
  sampleEmitters(emitters, lanes, c.u0, c.emitter);
  evaluateTargets(emitters, table, lanes, n, selected != nullptr, c);
  risWeights(lanes, n, c.emitter, c.pHat, c.pSrc, c.w);
  float weightSum[kMaxLanes];
  int pick[kMaxLanes];
  selectBranchFree(count, n, c.w, c.uSelect, weightSum, pick);
  for (int p = 0; p < count; ++p) {
    Reservoir& r = out[p];
    r = Reservoir();
    r.M = 1;
    if (pick[p] < 0) continue;
    const int j = p * n + pick[p];
    r.y = LightSample{c.emitter[j], c.u1[j], c.u2[j]};
    r.W = weightSum[p] / c.pHat[j];
    r.pHatHere = c.pHat[j];
    if (!(r.W > 0) || !std::isfinite(r.W)) r.clearSample();
    else if (selected) selected[p] = c.contrib.at(j, c.pHat[j]);
  }
}

// The pixels [x0, x1) of row y: initial RIS in batches of the row's valid pixels.
uint64_t initialRow(const PassContext& ctx, const EmitterTable& table, int y, InitialCandidates& c,
                    std::vector<Reservoir>& canonical) {
  const GBuffer& G = ctx.cur.gbuffer;
  const InitialSamplingParams& P = ctx.params.initial;
  const int W = G.width, n = P.numInitialSamples, batch = std::max(1, kMaxLanes / std::max(1, n));
  uint64_t rays = 0;
  int pixels[kMaxLanes];
  Reservoir results[kMaxLanes];
  LightContribution selected[kMaxLanes];
  for (int x0 = 0; x0 < W; x0 += batch) {
    const int x1 = std::min(W, x0 + batch);
    int count = 0;
    for (int x = x0; x < x1; ++x) {
      const size_t i = size_t(y) * W + x;
      if (G.surfaces[i].valid) pixels[count++] = int(i);
      else canonical[i] = Reservoir();
    }
    sampleInitialBatched(G, ctx.cur.emitters, table, n, ctx.seed, ctx.frame, pixels, count, c, results,
                         P.enableInitialVisibility ? selected : nullptr);
    for (int p = 0; p < count; ++p) {
      Reservoir& r = results[p];
      const int i = pixels[p], x = i % W;
      if (P.enableInitialVisibility && !r.empty()) {
        traceVisibility(r, G.surfaces[size_t(i)], selected[p], ctx.tracer, x, y, rays);
        if (P.discardInvisibleInitial && r.vbar == 0) r.clearSample();   // Bitterli 2020
      }
      canonical[size_t(i)] = r;
    }
  }
  return rays;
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
  const EmitterTable table(ctx.cur.emitters);
  uint64_t rays = 0;
  if (!scalarPasses()) {
#pragma omp parallel reduction(+ : rays)
    {
      std::unique_ptr<InitialCandidates> candidates(new InitialCandidates);   // one per thread
#pragma omp for schedule(dynamic, 2)
      for (int y = 0; y < H; ++y) rays += initialRow(ctx, table, y, *candidates, canonical);
    }
    return rays;
  }
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : rays)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {   // the per-candidate loops: sampleInitial as resampling.h states it
      size_t i = size_t(y) * W + x;
      const Surface& s = G.surfaces[i];
      if (!s.valid) { canonical[i] = Reservoir(); continue; }
      Rng rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Initial);
      Reservoir r = sampleInitial(s, ctx.cur.emitters, P.numInitialSamples, rng);
      if (P.enableInitialVisibility && !r.empty()) {
        traceVisibility(r, s, ctx.cur.emitters, ctx.tracer, x, y, rays);
        if (P.discardInvisibleInitial && r.vbar == 0) r.clearSample();   // Bitterli 2020
      }
      canonical[i] = r;
    }
  return rays;
}

}  // namespace vr
