// cos(phi) and sin(phi) of many sphere-sample angles phi = 2 pi v at once, bit-identical to the
// libm sincosf that EmitterSet::pointOn calls (so a candidate's light point is the one the other
// passes evaluate again). glibc picks its FMA kernel (__sincosf_fma) on a CPU with AVX2 and FMA;
// on such a CPU these lanes run the same double-precision range reduction and polynomials with the
// same fused operations, four lanes at a time; elsewhere, or if the start-up check finds any
// difference from libm, they call libm one lane at a time. `visreuse-embree-lane-check` compares
// them with pointOn on every v the random numbers can take (tests/test_embree_sphere_sincos.py).
#pragma once

namespace vr {

// c[k] = cos(phi[k]), s[k] = sin(phi[k]) for k < n, as libm's sincosf.
void sphereSincos(const float* phi, int n, float* s, float* c);

// Which kernel sphereSincos runs: "fma-lanes" or "libm".
const char* sphereSincosKernel();

}  // namespace vr
