#include "resampling.h"

#include <algorithm>

namespace vr {

RisStream selectInitial(const float* pHat, const float* pSrc, const float* uSelect, int numCandidates) {
  RisStream r;
  for (int j = 0; j < numCandidates; ++j) r.risCandidate(j, pHat[j], pSrc[j], uSelect[j], numCandidates);
  return r;
}

Reservoir sampleInitial(const Surface& s, const EmitterSet& emitters, int numCandidates, Rng& rng) {
  // Draw order per candidate: light pick, point (2), selection: fixed whatever the weights.
  // Streamed: no per-candidate arrays (zeroing them per pixel cost more than the sampling).
  RisStream sel;
  Reservoir r;
  r.M = 1;
  float selectedPHat = 0;
  for (int j = 0; j < numCandidates; ++j) {
    float u0 = rng.next(), u1 = rng.next(), u2 = rng.next(), uSelect = rng.next();
    LightSample y = emitters.sampleAt(s.position, u0, u1, u2);
    if (y.empty()) continue;
    float pHat = emitters.evaluate(s, y).pHat;
    if (sel.risCandidate(j, pHat, emitters.sourcePdfAt(s.position, y), uSelect, numCandidates)) {
      r.y = y;
      selectedPHat = pHat;
    }
  }
  if (sel.selected < 0) return r;
  r.W = sel.weightSum / selectedPHat;
  r.pHatHere = selectedPHat;
  if (!(r.W > 0) || !std::isfinite(r.W)) r.clearSample();
  return r;
}

void misWeights(const CandidateSet& set, const TargetMatrix& p, MisMode mis, float* m) {
  const Reservoir* c = set.reservoir;
  const size_t n = size_t(set.count);
  for (size_t i = 0; i < n; ++i) m[i] = 0.0f;
  if (n == 1) { m[0] = 1; return; }
  if (mis == MisMode::OneOverM) {
    float total = 0;
    for (size_t i = 0; i < n; ++i) total += c[i].M;
    for (size_t i = 0; i < n; ++i) m[i] = total > 0 ? c[i].M / total : 0.0f;
    return;
  }
  if (mis == MisMode::Balance) {
    // m_i(y_i) = M_i p_i(y_i) / sum_k M_k p_k(y_i)
    for (size_t i = 0; i < n; ++i) {
      float denom = 0;
      for (size_t k = 0; k < n; ++k) denom += c[k].M * p[i][k];
      m[i] = denom > 0 ? c[i].M * p[i][i] / denom : 0.0f;
    }
    return;
  }
  // Pairwise: canonical 0 against each neighbour j with a two-domain balance weight
  // b_j(y) = M_j p_j(y) / (M_j p_j(y) + M_0 p_0(y)); m_j = b_j / k and m_0 = sum_j (1 - b_j) / k
  // (a partition of unity for every y, O(k) target evaluations per sample).
  const float k = float(n - 1);
  auto b = [&](size_t sample, size_t j) {
    float a = c[j].M * p[sample][j], d = a + c[0].M * p[sample][0];
    return d > 0 ? a / d : 0.0f;
  };
  float m0 = 0;
  for (size_t j = 1; j < n; ++j) m0 += 1 - b(0, j);
  m[0] = p[0][0] > 0 ? m0 / k : 0.0f;
  for (size_t j = 1; j < n; ++j) m[j] = b(j, j) / k;
}

// p_hat_k(y_i) where a pass already evaluated it (-1 otherwise): a candidate's target in its
// own domain, a neighbour's at the canonical pixel from its fresh shadow ray, or a value that a
// pass's TargetBatch evaluated for the set (the canonical sample in a neighbour's domain too).
static float knownTarget(const CandidateSet& set, size_t i, size_t k) {
  if (!set.reuseTargets) return -1;
  if (k == i && set.reservoir[i].pHatHere >= 0) return set.reservoir[i].pHatHere;
  if (k == 0) return set.pHatAtCanonical[i];
  if (i == 0) return set.canonicalPHatHere[k];
  return -1;
}

Reservoir combineReservoirs(const CandidateSet& set, MisMode mis, VisibilityCombine combine, Rng& rng) {
  const Reservoir* c = set.reservoir;
  const ResamplingDomain* d = set.domain;
  const size_t n = size_t(set.count);
  // p[i][k] = p_hat_k(y_i); column k = 0 (the current surface) also gives the shading target.
  TargetMatrix p;
  for (size_t i = 0; i < n; ++i)
    for (size_t k = 0; k < n; ++k) p[i][k] = 0.0f;
  const bool needAll = mis != MisMode::OneOverM;
  for (size_t i = 0; i < n; ++i) {
    if (c[i].empty()) continue;
    for (size_t k = 0; k < n; ++k) {
      if (k != 0 && !needAll) continue;
      if (mis == MisMode::Pairwise && k != 0 && k != i && i != 0) continue;
      p[i][k] = knownTarget(set, i, k);
      if (p[i][k] < 0) p[i][k] = d[k].emitters->evaluate(*d[k].surface, c[i].y).pHat;
    }
  }
  float uSelect[kMaxCandidates];
  for (size_t i = 0; i < n; ++i) uSelect[i] = rng.next();   // one per candidate, whatever the weights
  return resampleWithTargets(set, p, mis, combine, uSelect);
}

Reservoir resampleWithTargets(const CandidateSet& set, const TargetMatrix& p, MisMode mis,
                              VisibilityCombine combine, const float* uSelect) {
  const Reservoir* c = set.reservoir;
  const size_t n = size_t(set.count);
  float m[kMaxCandidates];
  misWeights(set, p, mis, m);

  Reservoir out;
  float weightSum = 0, vbarSum = 0;
  Vec3 cSum;
  int selected = -1;
  for (size_t i = 0; i < n; ++i) {
    out.M += c[i].M;
    if (c[i].empty()) continue;
    float w = m[i] * p[i][0] * c[i].W;
    if (!(w > 0) || !std::isfinite(w)) continue;
    weightSum += w;
    vbarSum += c[i].vbar * w;
    cSum += c[i].C * w;
    if (uSelect[i] * weightSum < w) selected = int(i);
  }
  if (selected < 0 || !(weightSum > 0)) return out;   // 0/0: an empty reservoir, never NaN
  const Reservoir& s = c[selected];
  out.y = s.y;
  out.W = weightSum / p[selected][0];
  out.pHatHere = p[selected][0];
  out.age = s.age;
  out.originX = s.originX;
  out.originY = s.originY;
  if (combine == VisibilityCombine::WeightedAverage) {
    // Vbar_X = sum Vbar_i w_i / sum w_i: a convex combination, clamped against float drift.
    out.vbar = std::clamp(vbarSum / weightSum, 0.0f, 1.0f);
    out.C = cSum / weightSum;
  } else {
    out.vbar = s.vbar;
    out.C = s.C;
  }
  if (!out.finite() || !(out.W > 0)) { float M = out.M; out = Reservoir(); out.M = M; }
  return out;
}

}  // namespace vr
