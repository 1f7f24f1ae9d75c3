#include "candidate_targets.h"

#include <algorithm>
#include <cmath>

#include "lane_clones.h"
#include "resampling.h"
#include "sphere_sincos.h"

namespace vr {
namespace {

constexpr int kMax = kMaxLanes;

// One type's samples as arrays: the light point q, the emitter's normal (rect, triangle) or
// centre (sphere), brdf * Le, and the shading point's position p and normal s.
struct TargetLanes {
  float qx[kMax], qy[kMax], qz[kMax], nx[kMax], ny[kMax], nz[kMax], fr[kMax], fg[kMax], fb[kMax];
  float px[kMax], py[kMax], pz[kMax], sx[kMax], sy[kMax], sz[kMax];
  unsigned char sphere[kMax];   // read by the mixed lanes only: lane k's emitter is a sphere
};

// The lanes' contributions: lane k of a type's group (scattered to candidate order after), or
// candidate k itself where the lanes are the candidates (mixed types).
using ContributionLanes = CandidateContributions;

// Which emitter types a lane loop holds: rects and triangles (their normal is the emitter's),
// spheres (the normal from the centre), or any of the three, told apart lane by lane.
enum Shapes { kFlatShapes, kSphereShapes, kMixedShapes };

// The element-wise part of EmitterSet::evaluate: the geometry term and luminance, lane by lane
// (and f, direction and distance where C is given).
template <Shapes kShapes, bool kContrib>
VR_LANE_INLINE void targetLanes(const TargetLanes& L, int n, float* out, ContributionLanes* C) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const float sx = L.sx[k], sy = L.sy[k], sz = L.sz[k];
    float wx = L.qx[k] - L.px[k], wy = L.qy[k] - L.py[k], wz = L.qz[k] - L.pz[k];
    float d2 = wx * wx + wy * wy + wz * wz;
    float d = std::sqrt(d2), inv = 1.0f / d;   // evaluate's d and w * (1 / d)
    float dx = wx * inv, dy = wy * inv, dz = wz * inv;
    float cosX = sx * dx + sy * dy + sz * dz;
    float ex = L.nx[k], ey = L.ny[k], ez = L.nz[k];
    if (kShapes != kFlatShapes) {   // normalize(q - centre)
      float ax = L.qx[k] - ex, ay = L.qy[k] - ey, az = L.qz[k] - ez;
      // l = 0 only when every a^2 is 0; a * 0 then gives the same cosY (0) as normalize's 0 vector.
      float l = std::sqrt(ax * ax + ay * ay + az * az), linv = 1.0f / l;
      float il = l > 0 ? linv : 0.0f;
      const bool sphere = kShapes == kSphereShapes || L.sphere[k];
      ex = sphere ? ax * il : ex;
      ey = sphere ? ay * il : ey;
      ez = sphere ? az * il : ez;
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

// EmitterSet::pointOn for the batched types, the same expressions in the same order, on lanes:
// the emitters' numbers gathered from the table's columns by e[k].
VR_LANE_INLINE void rectOrTrianglePoints(bool triangle, const EmitterTable& T, const int* e, const float* u, const float* v, int n,
                          TargetLanes& L) {
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const int i = e[k];
    const float su = triangle ? std::sqrt(u[k]) : 0.0f;
    const float s = triangle ? su * (1 - v[k]) : u[k], r = triangle ? su * v[k] : v[k];   // e.p + e.a * s + e.b * r
    L.qx[k] = T.px[i] + T.ax[i] * s + T.bx[i] * r;
    L.qy[k] = T.py[i] + T.ay[i] * s + T.by[i] * r;
    L.qz[k] = T.pz[i] + T.az[i] * s + T.bz[i] * r;
    L.nx[k] = T.nx[i]; L.ny[k] = T.ny[i]; L.nz[k] = T.nz[i];
  }
}

VR_LANE_INLINE void spherePoints(const EmitterTable& T, const int* e, const float* u, const float* v, int n, TargetLanes& L) {
  float phi[kMax] = {}, cosPhi[kMax], sinPhi[kMax];   // {}: GCC cannot see that n lanes are filled
  for (int k = 0; k < n; ++k) phi[k] = 2 * kPi * v[k];
  sphereSincos(phi, n, sinPhi, cosPhi);   // libm's sincosf values: pointOn's
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const int i = e[k];
    const float z = 1 - 2 * u[k], zz = 1 - z * z, r = std::sqrt(0.0f < zz ? zz : 0.0f);   // std::max(0, zz)
    const float radius = T.radius[i];
    L.qx[k] = T.px[i] + (r * cosPhi[k]) * radius;
    L.qy[k] = T.py[i] + (r * sinPhi[k]) * radius;
    L.qz[k] = T.pz[i] + z * radius;
    L.nx[k] = T.px[i]; L.ny[k] = T.py[i]; L.nz[k] = T.pz[i];
  }
}

// A lane's shading point and brdf * Le (a textured triangle's radiance at the point, as
// EmitterSet::evaluate takes it): what the grouped and the mixed lanes gather alike.
VR_LANE_INLINE void gatherSurfaceLane(const Surface& s, const EmitterSet& emitters, const EmitterTable& T, int i, float u,
                                      float v, int k, TargetLanes& L) {
  const Vec3 brdf = s.albedo * (1.0f / kPi);
  const Vec3 Le = T.textured[size_t(i)] ? emitters.radianceAt(LightSample{i, u, v})
                                        : Vec3(T.Lr[size_t(i)], T.Lg[size_t(i)], T.Lb[size_t(i)]);
  const Vec3 f = brdf * Le;
  L.fr[k] = f.x; L.fg[k] = f.y; L.fb[k] = f.z;
  L.px[k] = s.position.x; L.py[k] = s.position.y; L.pz[k] = s.position.z;
  L.sx[k] = s.normal.x; L.sy[k] = s.normal.y; L.sz[k] = s.normal.z;
}

// The lanes of one batched type: the candidates' surfaces, samples and brdf * Le, then the points.
VR_LANE_INLINE void gatherLanes(EmitterType t, const Surface* const* surface, const EmitterSet& emitters, const EmitterTable& T,
                 const int* emitter, const float* u, const float* v, const int* idx, int n, TargetLanes& L) {
  int e[kMax];
  float lu[kMax], lv[kMax];
  for (int k = 0; k < n; ++k) {
    const int j = idx[k], i = emitter[j];
    e[k] = i;
    lu[k] = u[j];
    lv[k] = v[j];
    gatherSurfaceLane(*surface[j], emitters, T, i, u[j], v[j], k, L);
  }
  if (t == EmitterType::Sphere) spherePoints(T, e, lu, lv, n, L);
  else rectOrTrianglePoints(t == EmitterType::Triangle, T, e, lu, lv, n, L);
}

// The mixed lanes' inputs in candidate order: surfaces, brdf * Le and each lane's shape; the
// sphere lanes' sincos (pointOn's values, sphere_sincos.h) over a list of just those lanes.
// gatherSurfaceLane's values in four loops: the surfaces' numbers copied (loads through the
// lanes' pointers), the emitters' columns and brdf * Le on lanes (no control flow: it
// vectorizes), then the rare textured lanes' radiance, and the list of sphere lanes.
VR_LANE_INLINE void gatherMixedLanes(const Surface* const* surface, const EmitterSet& emitters, const EmitterTable& T,
                                     const int* emitter, const float* u, const float* v, int n, int lanesPerSurface,
                                     TargetLanes& L, unsigned char* triangle, float* cosPhi, float* sinPhi) {
  float ar[kMax], ag[kMax], ab[kMax];
  for (int j0 = 0; j0 < n; j0 += lanesPerSurface) {
    const Surface& s = *surface[j0];
    const float a[3] = {s.albedo.x, s.albedo.y, s.albedo.z}, q[3] = {s.position.x, s.position.y, s.position.z};
    const float m[3] = {s.normal.x, s.normal.y, s.normal.z};
    for (int j = j0; j < j0 + lanesPerSurface; ++j) {
      ar[j] = a[0]; ag[j] = a[1]; ab[j] = a[2];
      L.px[j] = q[0]; L.py[j] = q[1]; L.pz[j] = q[2];
      L.sx[j] = m[0]; L.sy[j] = m[1]; L.sz[j] = m[2];
    }
  }
  const int* type = T.type.data();
  const unsigned char* textured = T.textured.data();
  const float *Lr = T.Lr.data(), *Lg = T.Lg.data(), *Lb = T.Lb.data();
  const float invPi = 1.0f / kPi;   // gatherSurfaceLane's brdf = albedo * (1 / pi)
  int types[kMax];   // int, not the flags' bytes: GCC found no vector type for a loop storing both
#pragma omp simd
  for (int j = 0; j < n; ++j) {
    const int i = emitter[j] < 0 ? 0 : emitter[j];   // an empty candidate's lane is computed, then zeroed
    types[j] = type[i];
    L.fr[j] = (ar[j] * invPi) * Lr[i];
    L.fg[j] = (ag[j] * invPi) * Lg[i];
    L.fb[j] = (ab[j] * invPi) * Lb[i];
    cosPhi[j] = sinPhi[j] = 0;
  }
  for (int j = 0; j < n; ++j) {
    L.sphere[j] = types[j] == int(EmitterType::Sphere);
    triangle[j] = types[j] == int(EmitterType::Triangle);
  }
  for (int j = 0; j < n && T.anyTextured; ++j) {
    if (!textured[emitter[j] < 0 ? 0 : emitter[j]]) continue;
    const int i = emitter[j] < 0 ? 0 : emitter[j];
    const Vec3 f = Vec3(ar[j], ag[j], ab[j]) * invPi * emitters.radianceAt(LightSample{i, u[j], v[j]});
    L.fr[j] = f.x; L.fg[j] = f.y; L.fb[j] = f.z;
  }
  int sphereLanes[kMax], spheres = 0;
  for (int j = 0; j < n; ++j) {
    sphereLanes[spheres] = j;   // a branch-free append: the next slot is taken only by a sphere
    spheres += L.sphere[j];
  }
  float phi[kMax] = {}, sinList[kMax], cosList[kMax];   // {}: GCC cannot see that the list is filled
  for (int k = 0; k < spheres; ++k) phi[k] = 2 * kPi * v[sphereLanes[k]];
  sphereSincos(phi, spheres, sinList, cosList);   // libm's sincosf values: pointOn's
  for (int k = 0; k < spheres; ++k) {
    cosPhi[sphereLanes[k]] = cosList[k];
    sinPhi[sphereLanes[k]] = sinList[k];
  }
}

// EmitterSet::pointOn of each lane's own type: all three computed, the lane's one kept. The
// emitters' numbers are first copied into lane arrays (a loop of loads), so the arithmetic runs
// over contiguous arrays with no control flow and vectorizes (gathering and selecting in one
// loop, GCC kept it scalar, with a branch on each lane's shape).
VR_LANE_INLINE void mixedPoints(const EmitterTable& T, const int* emitter, const float* u, const float* v, int n,
                                const unsigned char* triangle, const float* cosPhi, const float* sinPhi,
                                TargetLanes& L) {
  float ax[kMax], ay[kMax], az[kMax], bx[kMax], by[kMax], bz[kMax], radius[kMax];
  float cx[kMax], cy[kMax], cz[kMax], ex[kMax], ey[kMax], ez[kMax];
  for (int j = 0; j < n; ++j) {
    const size_t i = size_t(emitter[j] < 0 ? 0 : emitter[j]);
    cx[j] = T.px[i]; cy[j] = T.py[i]; cz[j] = T.pz[i];
    ax[j] = T.ax[i]; ay[j] = T.ay[i]; az[j] = T.az[i];
    bx[j] = T.bx[i]; by[j] = T.by[i]; bz[j] = T.bz[i];
    ex[j] = T.nx[i]; ey[j] = T.ny[i]; ez[j] = T.nz[i];
    radius[j] = T.radius[i];
  }
#pragma omp simd
  for (int j = 0; j < n; ++j) {
    const bool tri = triangle[j] != 0, sphere = L.sphere[j] != 0;
    const float uj = u[j], vj = v[j];
    const float su = std::sqrt(uj);
    const float s = tri ? su * (1 - vj) : uj, r = tri ? su * vj : vj;
    const float z = 1 - 2 * uj, zz = 1 - z * z, rz = std::sqrt(0.0f < zz ? zz : 0.0f);
    const float flatX = cx[j] + ax[j] * s + bx[j] * r, sphereX = cx[j] + (rz * cosPhi[j]) * radius[j];
    const float flatY = cy[j] + ay[j] * s + by[j] * r, sphereY = cy[j] + (rz * sinPhi[j]) * radius[j];
    const float flatZ = cz[j] + az[j] * s + bz[j] * r, sphereZ = cz[j] + z * radius[j];
    L.qx[j] = sphere ? sphereX : flatX;
    L.qy[j] = sphere ? sphereY : flatY;
    L.qz[j] = sphere ? sphereZ : flatZ;
    L.nx[j] = sphere ? cx[j] : ex[j];
    L.ny[j] = sphere ? cy[j] : ey[j];
    L.nz[j] = sphere ? cz[j] : ez[j];
  }
}

}  // namespace

EmitterTable::EmitterTable(const EmitterSet& emitters) {
  const size_t count = size_t(emitters.size());
  for (auto* column : {&sourcePdf, &px, &py, &pz, &ax, &ay, &az, &bx, &by, &bz, &nx, &ny, &nz, &radius, &Lr, &Lg, &Lb})
    column->resize(count);
  type.resize(count);
  textured.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const Emitter& e = emitters[int(i)];
    sourcePdf[i] = emitters.sourcePdf(LightSample{int(i), 0, 0});
    // shaped and linked lights take EmitterSet::evaluate (the lanes know neither)
    type[i] = int(e.type) + (e.shaped || e.linkGroup != 0 ? kUnbatchedGroup : 0);
    px[i] = e.p.x; py[i] = e.p.y; pz[i] = e.p.z;
    ax[i] = e.a.x; ay[i] = e.a.y; az[i] = e.a.z;
    bx[i] = e.b.x; by[i] = e.b.y; bz[i] = e.b.z;
    nx[i] = e.n.x; ny[i] = e.n.y; nz[i] = e.n.z;
    radius[i] = e.param;
    Lr[i] = e.radiance.x; Lg[i] = e.radiance.y; Lb[i] = e.radiance.z;
    textured[i] = e.textured ? 1 : 0;
  }
  anyTextured = std::any_of(textured.begin(), textured.end(), [](unsigned char t) { return t != 0; });
  allBatched = std::all_of(type.begin(), type.end(), [](int t) { return t < kUnbatchedGroup && batchedType(EmitterType(t)); });
}

bool batchedType(EmitterType t) {
  return t == EmitterType::Rect || t == EmitterType::Triangle || t == EmitterType::Sphere;
}

VR_LANE_CLONES void sampleEmitters(const EmitterSet& emitters, int n, const float* u0, int* emitter) {
  const int count = emitters.size();
  if (count == 0 || emitters.totalPower() <= 0) {
    for (int j = 0; j < n; ++j) emitter[j] = -1;
    return;
  }
  // Vose's alias pick, as EmitterSet::sample, on lanes: the slot, its fraction, then both table
  // entries gathered and one kept (a branch on the coin mispredicted half the time, 3% of a frame).
  const float* prob = emitters.aliasProbabilities().data();
  const int* alias = emitters.aliasIndices().data();
#pragma omp simd
  for (int j = 0; j < n; ++j) {
    float scaled = u0[j] * float(count);
    int i = std::min(int(scaled), count - 1);
    float frac = scaled - float(i);
    const float p = prob[i];
    const int other = alias[i];
    emitter[j] = frac < p ? i : other;
  }
}

VR_LANE_CLONES void risWeights(int count, int numCandidates, const int* emitter, const float* pHat, const float* pSrc, float* w) {
#pragma omp simd
  for (int j = 0; j < count; ++j) {
    float wj = RisStream::risWeight(pHat[j], pSrc[j], numCandidates);
    w[j] = emitter[j] >= 0 ? wj : 0.0f;
  }
}

VR_LANE_CLONES void evaluateTargetsOfType(EmitterType t, const Surface* const* surface, const EmitterSet& emitters,
                                          const EmitterTable& table, const int* emitter, const float* u,
                                          const float* v, const int* idx, int n, float* pHat, float* pSrc,
                                          CandidateContributions* contrib) {
  if (!batchedType(t)) {
    for (int k = 0; k < n; ++k) {
      const int j = idx[k];
      LightSample y{emitter[j], u[j], v[j]};
      LightContribution c = emitters.evaluate(*surface[j], y);
      pHat[j] = c.pHat;
      pSrc[j] = emitters.sourcePdfAt(surface[j]->position, y);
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
  gatherLanes(t, surface, emitters, table, emitter, u, v, idx, n, L);
  ContributionLanes C;
  ContributionLanes* lanesC = contrib ? &C : nullptr;
  if (t == EmitterType::Sphere) {
    if (lanesC) targetLanes<kSphereShapes, true>(L, n, lanePHat, lanesC);
    else targetLanes<kSphereShapes, false>(L, n, lanePHat, lanesC);
  } else {
    if (lanesC) targetLanes<kFlatShapes, true>(L, n, lanePHat, lanesC);
    else targetLanes<kFlatShapes, false>(L, n, lanePHat, lanesC);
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

VR_LANE_CLONES void evaluateMixedTargets(const Surface* const* surface, const EmitterSet& emitters,
                                         const EmitterTable& table, const int* emitter, const float* u,
                                         const float* v, int n, float* pHat, float* pSrc,
                                         CandidateContributions* contrib, int lanesPerSurface) {
  if (table.type.empty()) {   // no emitters: every candidate is empty
    for (int j = 0; j < n; ++j) pHat[j] = pSrc[j] = 0;
    return;
  }
  TargetLanes L;
  unsigned char triangle[kMax];
  float cosPhi[kMax], sinPhi[kMax], lanePHat[kMax];
  gatherMixedLanes(surface, emitters, table, emitter, u, v, n, lanesPerSurface, L, triangle, cosPhi, sinPhi);
  mixedPoints(table, emitter, u, v, n, triangle, cosPhi, sinPhi, L);
  if (contrib) targetLanes<kMixedShapes, true>(L, n, lanePHat, contrib);
  else targetLanes<kMixedShapes, false>(L, n, lanePHat, nullptr);
#pragma omp simd
  for (int j = 0; j < n; ++j) {
    const bool empty = emitter[j] < 0;
    pHat[j] = empty ? 0.0f : lanePHat[j];
    pSrc[j] = empty ? 0.0f : table.sourcePdf[size_t(emitter[j] < 0 ? 0 : emitter[j])];
  }
}

}  // namespace vr
