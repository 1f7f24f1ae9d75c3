// The targets p_hat(y_j) of many light samples at one surface, lanes at a time: the SIMD
// evaluation of initial RIS. Area lights whose contribution is pure arithmetic (rect, triangle,
// sphere) run as element-wise loops over arrays of the candidates (SSE/AVX lanes); every other
// emitter type goes through EmitterSet::evaluate one by one. The lanes compute each value with
// the expression and operation order of EmitterSet::evaluate (IEEE sqrt and division are
// correctly rounded in every lane), so p_hat is bit-identical to it: tests/test_embree_fast_passes.py
// renders both ways. A change to how emitters.cpp evaluates these types must be made here too
// (or the type dropped from batchedType), and that test says so.
#pragma once
#include <vector>

#include "emitters.h"
#include "surface.h"

namespace vr {

// The per-frame constants of each emitter that the lanes read: its source pdf (pick
// probability / measure, which for rects and triangles does not depend on the point; a sphere
// light's depends on the shading point: the initial pass takes it from sourcePdfAt instead).
// Shaped emitters (UsdLux.ShapingAPI) form groups of their own, kUnbatchedGroup + their type,
// which batchedType refuses: the batched lanes have no shaping factor, EmitterSet::evaluate has.
constexpr int kUnbatchedGroup = 1000;

struct EmitterTable {
  std::vector<float> sourcePdf;
  std::vector<int> type;   // int(EmitterType) (+ kUnbatchedGroup if shaped), read once a candidate to group them
  // The batched types' geometry, one array a coordinate so that the lanes gather their emitter's
  // numbers instead of each reading a ~150-byte Emitter: the point's origin p and edges a, b
  // (rect, triangle), the normal n (rect, triangle) or the centre p and radius (sphere), and the
  // radiance (a textured triangle's comes from EmitterSet::radianceAt instead).
  std::vector<float> px, py, pz, ax, ay, az, bx, by, bz, nx, ny, nz, radius, Lr, Lg, Lb;
  std::vector<unsigned char> textured;
  bool allBatched = false;   // every emitter a batched type, none shaped: evaluateMixedTargets takes them all
  bool anyTextured = false;  // some emitter's radiance is a texture (the lanes' radianceAt loop runs)
  explicit EmitterTable(const EmitterSet& emitters);
};

bool batchedType(EmitterType t);

// The most candidates one call takes: a batch of pixels' candidates (a row segment).
constexpr int kMaxLanes = 128;


// Light picks from the alias table for n <= kMaxLanes draws u0 (EmitterSet::sample on arrays;
// -1 = none).
void sampleEmitters(const EmitterSet& emitters, int n, const float* u0, int* emitter);

// The rest of each candidate's LightContribution where p_hat > 0 (f, the unit direction to the
// light and its distance, as EmitterSet::evaluate gives them): the selected candidate's initial
// shadow ray needs them, and evaluating its sample again cost a tenth of the pass.
struct CandidateContributions {
  float fx[kMaxLanes], fy[kMaxLanes], fz[kMaxLanes];
  float dx[kMaxLanes], dy[kMaxLanes], dz[kMaxLanes], distance[kMaxLanes];
  // Inline: returned through memory from a call, the caller's vector loads of the fields just
  // stored missed store forwarding (a tenth of the initial pass's own time).
  LightContribution at(int j, float pHat) const {
    LightContribution c;
    c.f = Vec3(fx[j], fy[j], fz[j]);
    c.pHat = pHat;
    c.toLight = Vec3(dx[j], dy[j], dz[j]);
    c.distance = distance[j];
    return c;
  }
};

// pHat[j] and pSrc[j] of the samples (emitter[j], u[j], v[j]) at surface[j], j = idx[k] for
// k < n <= kMaxLanes, all of emitter type t; their contributions too where `contrib` is given.
// A batched sphere lane's pSrc is table.sourcePdf (the area pdf), not sourcePdfAt's.
void evaluateTargetsOfType(EmitterType t, const Surface* const* surface, const EmitterSet& emitters,
                           const EmitterTable& table, const int* emitter, const float* u, const float* v,
                           const int* idx, int n, float* pHat, float* pSrc, CandidateContributions* contrib);

// pHat[j] and pSrc[j] of the samples (emitter[j], u[j], v[j]) at surface[j] for j < n, in
// candidate order and of any batched types (table.allBatched): no grouping by type, no scatter.
// lanesPerSurface > 1: runs of that many lanes share one surface (a pixel's initial candidates;
// n a multiple of it), whose numbers are then read once a run.
void evaluateMixedTargets(const Surface* const* surface, const EmitterSet& emitters, const EmitterTable& table,
                          const int* emitter, const float* u, const float* v, int n, float* pHat, float* pSrc,
                          CandidateContributions* contrib, int lanesPerSurface = 1);

// RisStream::risWeight of `count` candidates on lanes, of initial RIS with numCandidates a
// pixel (0 where emitter[j] < 0).
void risWeights(int count, int numCandidates, const int* emitter, const float* pHat, const float* pSrc, float* w);

}  // namespace vr
