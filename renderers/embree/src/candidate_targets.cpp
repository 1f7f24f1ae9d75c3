#include "candidate_targets.h"

#include <algorithm>
#include <cmath>

#include "resampling.h"

namespace vr {
namespace {

constexpr int kMax = kMaxLanes;

// One type's samples as arrays: the light point q, the emitter's normal (rect, triangle) or
// centre (sphere), brdf * Le, and the shading point's position p and normal s.
struct TargetLanes {
  float qx[kMax], qy[kMax], qz[kMax], nx[kMax], ny[kMax], nz[kMax], fr[kMax], fg[kMax], fb[kMax];
  float px[kMax], py[kMax], pz[kMax], sx[kMax], sy[kMax], sz[kMax];
};

// EmitterSet::pointOn for the batched types, the same expressions.
Vec3 pointOnBatched(EmitterType t, const Emitter& e, const LightSample& y) {
  if (t == EmitterType::Rect) return e.p + e.a * y.u + e.b * y.v;
  if (t == EmitterType::Triangle) {
    float su = std::sqrt(y.u);
    return e.p + e.a * (su * (1 - y.v)) + e.b * (su * y.v);
  }
  float z = 1 - 2 * y.u, r = std::sqrt(std::max(0.0f, 1 - z * z)), phi = 2 * kPi * y.v;
  return e.p + Vec3(r * std::cos(phi), r * std::sin(phi), z) * e.param;
}

// The lanes' contributions, lane k of a type's group (scattered to candidate order after).
struct ContributionLanes {
  float fx[kMax], fy[kMax], fz[kMax], dx[kMax], dy[kMax], dz[kMax], distance[kMax];
};

// The element-wise part of EmitterSet::evaluate: the geometry term and luminance, lane by lane
// (and f, direction and distance where C is given).
template <bool kSphere, bool kContrib>
void targetLanes(const TargetLanes& L, int n, float* out, ContributionLanes* C) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const float sx = L.sx[k], sy = L.sy[k], sz = L.sz[k];
    float wx = L.qx[k] - L.px[k], wy = L.qy[k] - L.py[k], wz = L.qz[k] - L.pz[k];
    float d2 = wx * wx + wy * wy + wz * wz;
    float d = std::sqrt(d2), inv = 1.0f / d;   // evaluate's d and w * (1 / d)
    float dx = wx * inv, dy = wy * inv, dz = wz * inv;
    float cosX = sx * dx + sy * dy + sz * dz;
    float ex = L.nx[k], ey = L.ny[k], ez = L.nz[k];
    if (kSphere) {   // normalize(q - centre)
      float ax = L.qx[k] - ex, ay = L.qy[k] - ey, az = L.qz[k] - ez;
      // l = 0 only when every a^2 is 0; a * 0 then gives the same cosY (0) as normalize's 0 vector.
      float l = std::sqrt(ax * ax + ay * ay + az * az), linv = 1.0f / l;
      float il = l > 0 ? linv : 0.0f;
      ex = ax * il;
      ey = ay * il;
      ez = az * il;
    }
    float cosY = ex * -dx + ey * -dy + ez * -dz;
    cosY = 0.0f < cosY ? cosY : 0.0f;   // std::max(0.0f, cosY), NaN included
    float g = cosX * cosY / d2;
    float pHat = 0.2126f * (L.fr[k] * g) + 0.7152f * (L.fg[k] * g) + 0.0722f * (L.fb[k] * g);
    // & not &&: no branch in the lane loop; pHat - pHat == 0 is isfinite
    bool ok = (d2 > 0) & !(cosX <= 0) & !(g <= 0) & (pHat > 0) & (pHat - pHat == 0);
    out[k] = ok ? pHat : 0.0f;
    if (kContrib) {   // read only where ok (p_hat > 0)
      C->fx[k] = L.fr[k] * g;
      C->fy[k] = L.fg[k] * g;
      C->fz[k] = L.fb[k] * g;
      C->dx[k] = dx;
      C->dy[k] = dy;
      C->dz[k] = dz;
      C->distance[k] = d;
    }
  }
}

}  // namespace

EmitterTable::EmitterTable(const EmitterSet& emitters)
    : sourcePdf(size_t(emitters.size())), type(size_t(emitters.size())) {
  for (int i = 0; i < emitters.size(); ++i) {
    sourcePdf[size_t(i)] = emitters.sourcePdf(LightSample{i, 0, 0});
    type[size_t(i)] = int(emitters[i].type) + (emitters[i].shaped ? kUnbatchedGroup : 0);
  }
}

bool batchedType(EmitterType t) {
  return t == EmitterType::Rect || t == EmitterType::Triangle || t == EmitterType::Sphere;
}

void sampleEmitters(const EmitterSet& emitters, int n, const float* u0, int* emitter) {
  const int count = emitters.size();
  if (count == 0 || emitters.totalPower() <= 0) {
    for (int j = 0; j < n; ++j) emitter[j] = -1;
    return;
  }
  // Vose's alias pick, as EmitterSet::sample: the slot and its fraction on lanes, then the table.
  float frac[kMax];
  int slot[kMax];
#pragma omp simd
  for (int j = 0; j < n; ++j) {
    float scaled = u0[j] * float(count);
    int i = std::min(int(scaled), count - 1);
    slot[j] = i;
    frac[j] = scaled - float(i);
  }
  const float* prob = emitters.aliasProbabilities().data();
  const int* alias = emitters.aliasIndices().data();
  for (int j = 0; j < n; ++j) emitter[j] = frac[j] < prob[slot[j]] ? slot[j] : alias[slot[j]];
}

void risWeights(int count, int numCandidates, const int* emitter, const float* pHat, const float* pSrc, float* w) {
#pragma omp simd
  for (int j = 0; j < count; ++j) {
    float wj = RisStream::risWeight(pHat[j], pSrc[j], numCandidates);
    w[j] = emitter[j] >= 0 ? wj : 0.0f;
  }
}

LightContribution CandidateContributions::at(int j, float pHat) const {
  LightContribution c;
  c.f = Vec3(fx[j], fy[j], fz[j]);
  c.pHat = pHat;
  c.toLight = Vec3(dx[j], dy[j], dz[j]);
  c.distance = distance[j];
  return c;
}

void evaluateTargetsOfType(EmitterType t, const Surface* const* surface, const EmitterSet& emitters,
                           const EmitterTable& table, const int* emitter, const float* u, const float* v,
                           const int* idx, int n, float* pHat, float* pSrc, CandidateContributions* contrib) {
  if (!batchedType(t)) {
    for (int k = 0; k < n; ++k) {
      const int j = idx[k];
      LightSample y{emitter[j], u[j], v[j]};
      LightContribution c = emitters.evaluate(*surface[j], y);
      pHat[j] = c.pHat;
      pSrc[j] = emitters.sourcePdf(y);
      if (contrib) {
        contrib->fx[j] = c.f.x; contrib->fy[j] = c.f.y; contrib->fz[j] = c.f.z;
        contrib->dx[j] = c.toLight.x; contrib->dy[j] = c.toLight.y; contrib->dz[j] = c.toLight.z;
        contrib->distance[j] = c.distance;
      }
    }
    return;
  }
  TargetLanes L;
  float lanePHat[kMax];
  for (int k = 0; k < n; ++k) {
    const int j = idx[k];
    const Emitter& e = emitters[emitter[j]];
    const Surface& s = *surface[j];
    const Vec3 brdf = s.albedo * (1.0f / kPi);
    const LightSample y{emitter[j], u[j], v[j]};
    // a textured triangle's radiance at the point, as EmitterSet::evaluate takes it
    Vec3 q = pointOnBatched(t, e, y), f = brdf * (e.textured ? emitters.radianceAt(y) : e.radiance);
    Vec3 axis = t == EmitterType::Sphere ? e.p : e.n;
    L.qx[k] = q.x; L.qy[k] = q.y; L.qz[k] = q.z;
    L.nx[k] = axis.x; L.ny[k] = axis.y; L.nz[k] = axis.z;
    L.fr[k] = f.x; L.fg[k] = f.y; L.fb[k] = f.z;
    L.px[k] = s.position.x; L.py[k] = s.position.y; L.pz[k] = s.position.z;
    L.sx[k] = s.normal.x; L.sy[k] = s.normal.y; L.sz[k] = s.normal.z;
  }
  ContributionLanes C;
  ContributionLanes* lanesC = contrib ? &C : nullptr;
  if (t == EmitterType::Sphere) {
    if (lanesC) targetLanes<true, true>(L, n, lanePHat, lanesC);
    else targetLanes<true, false>(L, n, lanePHat, lanesC);
  } else {
    if (lanesC) targetLanes<false, true>(L, n, lanePHat, lanesC);
    else targetLanes<false, false>(L, n, lanePHat, lanesC);
  }
  for (int k = 0; k < n; ++k) {
    pHat[idx[k]] = lanePHat[k];
    pSrc[idx[k]] = table.sourcePdf[size_t(emitter[idx[k]])];
  }
  if (contrib)
    for (int k = 0; k < n; ++k) {
      const int j = idx[k];
      contrib->fx[j] = C.fx[k]; contrib->fy[j] = C.fy[k]; contrib->fz[j] = C.fz[k];
      contrib->dx[j] = C.dx[k]; contrib->dy[j] = C.dy[k]; contrib->dz[j] = C.dz[k];
      contrib->distance[j] = C.distance[k];
    }
}

}  // namespace vr
