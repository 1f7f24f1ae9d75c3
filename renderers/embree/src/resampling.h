// Generalized RIS (METHODS.md "Resampling"): initial candidates and the combination of
// reservoirs under the balance heuristic with confidence, pairwise MIS or 1/M, with the
// visibility estimate chained through every step (Tokuyoshi's WIS) or taken from the selected
// candidate (Wyman & Panteleev).
#pragma once
#include <vector>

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

// M_init candidates from the source pdf; M = 1 after it (RTXDI's convention, so M_cap counts frames).
Reservoir sampleInitial(const Surface& s, const EmitterSet& emitters, int numCandidates, Rng& rng);

// Combines candidates[0] (the canonical one, at the current surface: domains[0]) with the
// others. Each candidate's vbar/C are the values this step uses (fresh or stored).
Reservoir combineReservoirs(const std::vector<Reservoir>& candidates,
                            const std::vector<ResamplingDomain>& domains, MisMode mis,
                            VisibilityCombine combine, Rng& rng);

// m_i(y) for every candidate i's own sample, given the targets p[i][j] = p_hat_j(y_i).
void misWeights(const std::vector<Reservoir>& candidates, const std::vector<std::vector<float>>& p,
                MisMode mis, std::vector<float>& m);

}  // namespace vr
