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
#include "sphere_sincos.h"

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
  int sphereLane[kMaxLanes];   // the candidates on sphere lights, and their source pdfs at x_q
  float spherePdf[kMaxLanes];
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

// The candidates on sphere lights (shaped or not): their points drawn in the cone the sphere
// subtends at the candidate's surface (EmitterSet::sampleAt's (u, v), in place of u1, u2) and
// their source pdfs there (sourcePdfAt), which the lanes' per-emitter pdf does not give. Lane
// loops over the list of sphere candidates with the expressions and operation order of
// sphereCone, sampleVisibleSphere, pointOn and spherePointPdf (sincos through sphereSincos,
// atan2 through atan2Poly: libm's values, or the same bits), so the values are the scalar
// sampleInitial's. Returns the count of sphere candidates (c.sphereLane, c.spherePdf).
struct SphereLanes {
  float x[3][kMaxLanes], c[3][kMaxLanes], radius[kMaxLanes], measure[kMaxLanes], pick[kMaxLanes];
  float u1[kMaxLanes], u2[kMaxLanes], ax[3][kMaxLanes], sin2[kMaxLanes], omc[kMaxLanes];
  float phi[kMaxLanes], cosPhi[kMaxLanes], sinPhi[kMaxLanes];
  int cone[kMaxLanes];   // x outside the sphere: the cone is sampled
};

// sphereCone and sampleVisibleSphere's arithmetic up to the azimuth's sincos.
VR_LANE_INLINE void sphereConeLanes(int n, SphereLanes& S) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const float wx = S.x[0][k] - S.c[0][k], wy = S.x[1][k] - S.c[1][k], wz = S.x[2][k] - S.c[2][k];
    const float dc2 = wx * wx + wy * wy + wz * wz, r2 = S.radius[k] * S.radius[k];
    const int cone = (S.radius[k] > 0) & (dc2 > r2);
    const float sin2 = r2 / dc2, omc = sin2 / (1 + std::sqrt(1 - sin2)), inv = 1.0f / std::sqrt(dc2);
    S.cone[k] = cone;
    S.sin2[k] = sin2;
    S.omc[k] = omc;
    S.ax[0][k] = wx * inv; S.ax[1][k] = wy * inv; S.ax[2][k] = wz * inv;
    S.phi[k] = 2 * kPi * S.u2[k];
  }
}

// The rest of sampleVisibleSphere: the point's normal n, then its (u, v) (atan2Poly's bits).
VR_LANE_INLINE void sphereUvLanes(int n, SphereLanes& S, float* u, float* v) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const float t = S.u1[k] * S.omc[k], sin2Theta = t * (2 - t), cosTheta = 1 - t, sin2 = S.sin2[k];
    const float rest = 1 - sin2Theta / sin2;
    const float cosAlpha = sin2Theta / std::sqrt(sin2) + cosTheta * std::sqrt(0.0f < rest ? rest : 0.0f);
    const float sa2 = 1 - cosAlpha * cosAlpha, sinAlpha = std::sqrt(0.0f < sa2 ? sa2 : 0.0f);
    const float nx = S.ax[0][k], ny = S.ax[1][k], nz = S.ax[2][k];   // orthonormalBasis(axis)
    const float sign = std::copysign(1.0f, nz), a = -1.0f / (sign + nz), c = nx * ny * a;
    const float t0x = 1 + sign * nx * nx * a, t0y = sign * c, t0z = -sign * nx;
    const float t1x = c, t1y = sign + ny * ny * a, t1z = -ny;
    const float cp = S.cosPhi[k], sp = S.sinPhi[k];
    const float px = nx * cosAlpha + (t0x * cp + t1x * sp) * sinAlpha;
    const float py = ny * cosAlpha + (t0y * cp + t1y * sp) * sinAlpha;
    const float pz = nz * cosAlpha + (t0z * cp + t1z * sp) * sinAlpha;
    const float half = 0.5f * (1 - pz), low = 0.0f < half ? half : 0.0f;   // std::max(0, .)
    float vk = atan2Poly(py, px) / (2 * kPi);
    vk = vk < 0 ? vk + 1 : vk;
    vk = vk >= 1 ? 0.0f : vk;
    u[k] = S.cone[k] ? (low < 1.0f ? low : 1.0f) : S.u1[k];   // std::min(1, .)
    v[k] = S.cone[k] ? vk : S.u2[k];
    S.phi[k] = 2 * kPi * v[k];   // pointOn's azimuth, for the pdf
  }
}

// spherePointPdf at pointOn(u, v), times the pick probability (sourcePdfAt).
VR_LANE_INLINE void spherePdfLanes(int n, const SphereLanes& S, const float* u, float* pdf) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const float z = 1 - 2 * u[k], zz = 1 - z * z, rz = std::sqrt(0.0f < zz ? zz : 0.0f), r = S.radius[k];
    const float qx = S.c[0][k] + (rz * S.cosPhi[k]) * r, qy = S.c[1][k] + (rz * S.sinPhi[k]) * r;
    const float qz = S.c[2][k] + z * r;
    const float wx = qx - S.x[0][k], wy = qy - S.x[1][k], wz = qz - S.x[2][k];
    const float d2 = wx * wx + wy * wy + wz * wz, inv = 1.0f / std::sqrt(d2);
    const float dx = wx * inv, dy = wy * inv, dz = wz * inv;
    const float ex = qx - S.c[0][k], ey = qy - S.c[1][k], ez = qz - S.c[2][k];   // normalize(q - centre)
    const float l = std::sqrt(ex * ex + ey * ey + ez * ez), il = 1.0f / l;
    const float nx = l > 0 ? ex * il : 0.0f, ny = l > 0 ? ey * il : 0.0f, nz = l > 0 ? ez * il : 0.0f;
    const float dotY = nx * -dx + ny * -dy + nz * -dz, cosY = 0.0f < dotY ? dotY : 0.0f;
    const float conePdf = d2 > 0 ? cosY / (d2 * (2 * kPi * S.omc[k])) : 0.0f;
    const float areaPdf = 1 / S.measure[k];
    const float point = S.measure[k] > 0 ? (S.cone[k] ? conePdf : areaPdf) : 0.0f;
    pdf[k] = S.pick[k] * point;
  }
}

VR_LANE_CLONES int visibleSphereSamples(const EmitterSet& emitters, const EmitterTable& table, int count,
                                        InitialCandidates& c) {
  int spheres = 0;
  for (int j = 0; j < count; ++j) {
    c.sphereLane[spheres] = j;   // a branch-free append: the next slot is taken only by a sphere
    const int i = c.emitter[j] < 0 ? 0 : c.emitter[j];
    spheres += c.emitter[j] >= 0 && table.type[size_t(i)] % kUnbatchedGroup == int(EmitterType::Sphere);
  }
  if (spheres == 0) return 0;
  SphereLanes S;
  const float total = emitters.totalPower();
  for (int k = 0; k < spheres; ++k) {
    const int j = c.sphereLane[k];
    const Emitter& e = emitters[c.emitter[j]];
    const Vec3 x = c.surface[j]->position;
    S.x[0][k] = x.x; S.x[1][k] = x.y; S.x[2][k] = x.z;
    S.c[0][k] = e.p.x; S.c[1][k] = e.p.y; S.c[2][k] = e.p.z;
    S.radius[k] = e.param;
    S.measure[k] = e.measure;
    S.pick[k] = std::max(0.0f, e.power) / total;
    S.u1[k] = c.u1[j];
    S.u2[k] = c.u2[j];
  }
  float u[kMaxLanes], v[kMaxLanes];
  sphereConeLanes(spheres, S);
  sphereSincos(S.phi, spheres, S.sinPhi, S.cosPhi);   // sampleVisibleSphere's azimuth
  sphereUvLanes(spheres, S, u, v);
  sphereSincos(S.phi, spheres, S.sinPhi, S.cosPhi);   // pointOn's
  spherePdfLanes(spheres, S, u, c.spherePdf);
  for (int k = 0; k < spheres; ++k) {
    c.u1[c.sphereLane[k]] = u[k];
    c.u2[c.sphereLane[k]] = v[k];
  }
  return spheres;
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
  const int spheres = visibleSphereSamples(emitters, table, lanes, c);
  evaluateTargets(emitters, table, lanes, n, selected != nullptr, c);
  for (int k = 0; k < spheres; ++k) c.pSrc[c.sphereLane[k]] = c.spherePdf[k];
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
