// Generalized RIS, written once for every pass (renderers/embree/src/resampling.cpp and the
// per-pixel helpers of frame_loop.cpp): initial candidates, MIS weights (balance / pairwise /
// 1/M), combineReservoirs with the visibility chained as WIS Vbar / selected Vbar / RGB C, the
// fresh visibility of a candidate, the neighbour test and the ray schedule.
#ifndef VR_RESTIR_COMMON_GLSL
#define VR_RESTIR_COMMON_GLSL

#include "rng.glsl"
#include "emitters.glsl"
#include "reservoir.glsl"
#include "trace.glsl"

// restir_params.h enums, as ints in the parameter blocks: MIS_*, SCHEDULE_*, COMBINE_* (gpu_params.h).
#include "gpu_params.h"

// A pass may size the candidate arrays for its own candidates before including this file
// (spatial.comp: 1 + its spatial_k, a specialization constant; temporal.comp: 2).
#ifndef MAX_CANDIDATES
#define MAX_CANDIDATES 17   // 1 + spatial_k's maximum (core/method_table.json)
#endif

// The candidates of one resampling step: index 0 the canonical one at the current surface.
// A candidate's own target p_hat_i is evaluated at its surface with its frame's emitters.
Reservoir candRes[MAX_CANDIDATES];
Surface candSurf[MAX_CANDIDATES];
bool candPrev[MAX_CANDIDATES];
float candAtCanonical[MAX_CANDIDATES];   // p_hat_0(y_i) where a fresh ray already evaluated it, else -1
int candCount;
float P_[MAX_CANDIDATES][MAX_CANDIDATES];   // P_[i][k] = p_hat_k(y_i)
float misW[MAX_CANDIDATES];

// pHatAtCanonical: p_hat_0(y) of r's sample at the canonical surface where the caller evaluated
// it (a neighbour's fresh ray: evaluateEmitter(candSurf[0], r.y, false)), else -1.
void addCandidateKnown(Reservoir r, Surface s, bool prevEmitters, float pHatAtCanonical) {
  candRes[candCount] = r;
  candSurf[candCount] = s;
  candPrev[candCount] = prevEmitters;
  candAtCanonical[candCount] = pHatAtCanonical;
  candCount += 1;
}

void addCandidate(Reservoir r, Surface s, bool prevEmitters) { addCandidateKnown(r, s, prevEmitters, -1.0); }

// One stream of initial RIS (resampling.cpp selectInitial): w_j = p_hat_j / (M p_src_j);
// candidate j replaces the pick when u_j * sum_{k<=j} w_k < w_j. sampleInitial evaluates the
// targets and calls these; vectors.comp calls them with given p_hat / p_src / u.
struct RisStream {
  float weightSum;
  float selectedPHat;
};

RisStream risBegin() { RisStream s; s.weightSum = 0.0; s.selectedPHat = 0.0; return s; }

// Adds one candidate; returns whether it became the selection.
bool risCandidate(inout RisStream s, float pHat, float pdf, int numCandidates, float uSelect) {
  float w = pdf > 0.0 ? pHat / (float(numCandidates) * pdf) : 0.0;
  if (!(w > 0.0) || !finiteF(w)) return false;
  s.weightSum += w;
  if (uSelect * s.weightSum < w) { s.selectedPHat = pHat; return true; }
  return false;
}

float risW(RisStream s) { return s.selectedPHat > 0.0 ? s.weightSum / s.selectedPHat : 0.0; }

// M_init candidates from the source pdf; M = 1 after it (RTXDI's convention). `selected` is the
// selected sample's contribution at s (what evaluateEmitter(s, r.y) gives), for its initial ray.
Reservoir sampleInitial(Surface s, int numCandidates, inout Rng rng, out LightContribution selected) {
  Reservoir r = emptyReservoir();
  RisStream ris = risBegin();
  selected = noContribution();
  for (int j = 0; j < numCandidates; ++j) {
    float u0 = rngNext(rng), u1 = rngNext(rng), u2 = rngNext(rng), uSelect = rngNext(rng);
    LightSample y = sampleEmitters(u0, u1, u2);
    if (sampleEmpty(y)) continue;
    Emitter e = loadEmitter(y.emitter, false);
    y = sampleAtOf(e, s.position, y);
    float pdf = sourcePdfAtOf(e, s.position, y);
    LightContribution c = evaluateEmitterOf(s, e, y);
    if (risCandidate(ris, c.pHat, pdf, numCandidates, uSelect)) {
      r.y = y;
      selected = c;
    }
  }
  r.M = 1.0;
  r.W = risW(ris);
  r.pHatHere = ris.selectedPHat;
  if (!(r.W > 0.0) || !finiteF(r.W)) clearSample(r);
  return r;
}

float pairwiseB(int sampleI, int j) {
  float a = candRes[j].M * P_[sampleI][j], d = a + candRes[0].M * P_[sampleI][0];
  return d > 0.0 ? a / d : 0.0;
}

void misWeights(int mis) {
  int n = candCount;
  for (int i = 0; i < n; ++i) misW[i] = 0.0;
  if (n == 1) { misW[0] = 1.0; return; }
  if (mis == MIS_ONE_OVER_M) {
    float total = 0.0;
    for (int i = 0; i < n; ++i) total += candRes[i].M;
    for (int i = 0; i < n; ++i) misW[i] = total > 0.0 ? candRes[i].M / total : 0.0;
    return;
  }
  if (mis == MIS_BALANCE) {
    for (int i = 0; i < n; ++i) {
      float denom = 0.0;
      for (int k = 0; k < n; ++k) denom += candRes[k].M * P_[i][k];
      misW[i] = denom > 0.0 ? candRes[i].M * P_[i][i] / denom : 0.0;
    }
    return;
  }
  float k = float(n - 1);
  float m0 = 0.0;
  for (int j = 1; j < n; ++j) m0 += 1.0 - pairwiseB(0, j);
  misW[0] = P_[0][0] > 0.0 ? m0 / k : 0.0;
  for (int j = 1; j < n; ++j) misW[j] = pairwiseB(j, j) / k;
}

// P_[i][k] = p_hat_k(y_i) of the candidates, the entries the MIS mode needs (zero elsewhere).
void evaluateTargets(int mis) {
  int n = candCount;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) P_[i][k] = 0.0;
  bool needAll = mis != MIS_ONE_OVER_M;
  for (int i = 0; i < n; ++i) {
    if (reservoirEmpty(candRes[i])) continue;
    for (int k = 0; k < n; ++k) {
      if (k != 0 && !needAll) continue;
      if (mis == MIS_PAIRWISE && k != 0 && k != i && i != 0) continue;
      if (k == 0 && candAtCanonical[i] >= 0.0) P_[i][k] = candAtCanonical[i];   // the same value, known
      else if (k == i && candRes[i].pHatHere >= 0.0) P_[i][k] = candRes[i].pHatHere;   // in its own domain
      else P_[i][k] = evaluateEmitter(candSurf[k], candRes[i].y, candPrev[k]).pHat;
    }
  }
}

// resampleWithTargets: combines the candidates with the targets already in P_ and one given
// selection uniform per candidate (vectors.comp fills P_ and uSelect from the test vectors).
Reservoir combineWithTargets(int mis, int combine, float uSelect[MAX_CANDIDATES]) {
  int n = candCount;
  misWeights(mis);

  Reservoir outR = emptyReservoir();
  float weightSum = 0.0, vbarSum = 0.0;
  vec3 cSum = vec3(0.0);
  int selected = -1;
  for (int i = 0; i < n; ++i) {
    outR.M += candRes[i].M;
    if (reservoirEmpty(candRes[i])) continue;
    float w = misW[i] * P_[i][0] * candRes[i].W;
    if (!(w > 0.0) || !finiteF(w)) continue;
    weightSum += w;
    vbarSum += candRes[i].vbar * w;
    cSum += candRes[i].C * w;
    if (uSelect[i] * weightSum < w) selected = i;
  }
  if (selected < 0 || !(weightSum > 0.0)) return outR;   // 0/0: an empty reservoir, never NaN
  Reservoir s = candRes[selected];
  outR.y = s.y;
  outR.W = weightSum / P_[selected][0];
  outR.pHatHere = P_[selected][0];
  outR.age = s.age;
  outR.originX = s.originX;
  outR.originY = s.originY;
  if (combine == COMBINE_WEIGHTED_AVERAGE) {
    outR.vbar = clamp(vbarSum / weightSum, 0.0, 1.0);
    outR.C = cSum * (1.0 / weightSum);
  } else {
    outR.vbar = s.vbar;
    outR.C = s.C;
  }
  if (!reservoirFinite(outR) || !(outR.W > 0.0)) { float M = outR.M; outR = emptyReservoir(); outR.M = M; }
  return outR;
}

Reservoir combineReservoirs(int mis, int combine, inout Rng rng) {
  evaluateTargets(mis);
  float uSelect[MAX_CANDIDATES];
  // One per candidate, drawn before any weight: the stream never depends on weights.
  for (int i = 0; i < candCount; ++i) uSelect[i] = rngNext(rng);
  return combineWithTargets(mis, combine, uSelect);
}

// A fresh shadow ray from s to r's sample: vbar (and C) become exact at s. Returns rays traced.
uint traceVisibilityWith(inout Reservoir r, Surface s, LightContribution c, int px, int py);

uint traceVisibility(inout Reservoir r, Surface s, int px, int py) {
  return traceVisibilityWith(r, s, evaluateEmitter(s, r.y, false), px, py);
}

// The same with c = evaluateEmitter(s, r.y) already evaluated.
uint traceVisibilityWith(inout Reservoir r, Surface s, LightContribution c, int px, int py) {
  bool v = false;
  uint rays = 0u;
  if (c.pHat > 0.0) {
    rays = 1u;
    v = visible(s.position, s.normal, c.toLight, c.distance);
  }
  r.vbar = v ? 1.0 : 0.0;
  r.C = v ? c.f * (1.0 / c.pHat) : vec3(0.0);
  r.age = 0;
  r.originX = float(px);
  r.originY = float(py);
  return rays;
}

// RTXDI's neighbour test: same surface within a normal and a relative view-depth threshold.
bool similarSurface(Surface a, Surface b, float normalThreshold, float depthThreshold) {
  return a.valid && b.valid && dot(a.normal, b.normal) >= normalThreshold &&
         abs(a.viewDepth - b.viewDepth) <= depthThreshold * a.viewDepth;
}

bool spatialNeedsRay(int schedule, float spatialFraction, int maxAge, float maxDistance, Reservoir r,
                     int px, int py, float uSchedule) {
  if (schedule == SCHEDULE_FRACTION) return uSchedule < spatialFraction;
  if (schedule == SCHEDULE_AGE) {
    float dx = r.originX - float(px), dy = r.originY - float(py);
    bool reusable = r.age > 0 && r.age <= maxAge && sqrt(dx * dx + dy * dy) < maxDistance;
    return !reusable;
  }
  return true;
}

// std::lround: half away from zero.
int lroundF(float x) { return x >= 0.0 ? int(floor(x + 0.5)) : -int(floor(-x + 0.5)); }

#endif
