// Generalized RIS (docs/spec.md "Resampling"): initial candidates and the combination of
// reservoirs under the balance heuristic with confidence, pairwise MIS or 1/M, with the
// visibility estimate chained through every step (Tokuyoshi's WIS) or taken from the selected
// candidate (Wyman & Panteleev).
#pragma once
#include <cmath>
#include <new>


#include "emitters.h"
#include "reservoir.h"
#include "restir_params.h"
#include "rng.h"
#include "surface.h"

namespace vr {

// Where a candidate's own target p_hat_i is evaluated: its surface, with its frame's emitters.
struct ResamplingDomain {
  const Surface* surface;
  const EmitterSet* emitters;
};

// The candidates of one resampling step, on the stack (no allocation per pixel): index 0 is
// the canonical one at the current surface, the others temporal or spatial neighbours.
constexpr int kMaxSpatialSamples = 16;
constexpr int kMaxCandidates = 1 + kMaxSpatialSamples;

struct CandidateSet {
  // Unconstructed storage: default-initializing 17 reservoirs a pixel cost more than combining
  // two of them. add() constructs entry `count`; only entries below count are ever read.
  union {
    Reservoir reservoir[kMaxCandidates];
  };
  ResamplingDomain domain[kMaxCandidates];
  float pHatAtCanonical[kMaxCandidates];   // p_hat_0(y_i) where already evaluated (a fresh ray, a batch), else -1
  float canonicalPHatHere[kMaxCandidates];  // p_hat_i(y_0) where a batch evaluated it, else -1
  int count = 0;
  // Take p_hat_i(y_i) from reservoir[i].pHatHere, p_hat_0(y_i) from pHatAtCanonical and
  // p_hat_i(y_0) from canonicalPHatHere where known.
  bool reuseTargets = false;
  CandidateSet() {}
  void add(const Reservoir& r, const Surface* s, const EmitterSet* e, float pHatAtCanonical_ = -1) {
    new (&reservoir[count]) Reservoir(r);
    domain[count] = {s, e};
    pHatAtCanonical[count] = pHatAtCanonical_;
    canonicalPHatHere[count] = -1;
    ++count;
  }
};

// M_init candidates from the source pdf; M = 1 after it (RTXDI's convention, so M_cap counts frames).
constexpr int kMaxInitialSamples = 256;  // m_init's upper bound (core/params.py has the same)
Reservoir sampleInitial(const Surface& s, const EmitterSet& emitters, int numCandidates, Rng& rng);

// The pure algebra of initial RIS, on given targets and random numbers (test vectors):
// w_j = p_hat_j / (M_init p_src_j), streamed selection with uSelect_j (the Vulkan shaders'
// RisStream / risCandidate).
struct RisStream {
  int selected = -1;
  float weightSum = 0;
  // w_j = p_hat_j / (M_init p_src_j)
  static float risWeight(float pHat, float pSrc, int numCandidates) {
    return pSrc > 0 ? pHat / (float(numCandidates) * pSrc) : 0.0f;
  }
  // Streams candidate j in with its weight; true when it becomes the selected one: candidate j
  // replaces the pick when u_j * sum w < w_j.
  bool risAdd(int j, float w, float uSelect) {
    if (!(w > 0) || !std::isfinite(w)) return false;
    weightSum += w;
    if (uSelect * weightSum >= w) return false;
    selected = j;
    return true;
  }
  bool risCandidate(int j, float pHat, float pSrc, float uSelect, int numCandidates) {
    return risAdd(j, risWeight(pHat, pSrc, numCandidates), uSelect);
  }
};
RisStream selectInitial(const float* pHat, const float* pSrc, const float* uSelect, int numCandidates);

// Combines candidate 0 (the canonical one) with the others. Each candidate's vbar/C are the
// values this step uses (fresh or stored).
Reservoir combineReservoirs(const CandidateSet& candidates, MisMode mis, VisibilityCombine combine, Rng& rng);

// The same on given targets p[i][k] = p_hat_k(y_i) and one selection uniform per candidate.
using TargetMatrix = float[kMaxCandidates][kMaxCandidates];
Reservoir resampleWithTargets(const CandidateSet& candidates, const TargetMatrix& p, MisMode mis,
                              VisibilityCombine combine, const float* uSelect);

// m_i(y_i) for every candidate i's own sample, given the targets p[i][j] = p_hat_j(y_i).
void misWeights(const CandidateSet& candidates, const TargetMatrix& p, MisMode mis, float* m);

}  // namespace vr
