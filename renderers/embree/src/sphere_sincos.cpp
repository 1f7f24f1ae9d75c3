#include "sphere_sincos.h"

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define VR_SINCOS_LANES 1
#endif

namespace vr {
namespace {

void libmSincos(const float* phi, int n, float* s, float* c) {
  for (int k = 0; k < n; ++k) sincosf(phi[k], &s[k], &c[k]);
}

#ifdef VR_SINCOS_LANES
// glibc's sincosf tables (sysdeps/ieee754/flt-32/s_sincosf.h, sincosf_data.c: the quadrant's
// sign, 2/pi scaled by 2^24, pi/2, and the polynomials c0 c1 s1 c2 s2 c3 s3 c4; the second
// table, for quadrants 2 and 3, negates the cosine's).
constexpr double kHalfPiInvScaled = 0x1.45f306dc9c883p+23, kHalfPi = 0x1.921fb54442d18p+0;
constexpr double kC[2][5] = {
    {1.0, -0x1.ffffffd0c621cp-2, 0x1.55553e1068f19p-5, -0x1.6c087e89a359dp-10, 0x1.99343027bf8c3p-16},
    {-1.0, 0x1.ffffffd0c621cp-2, -0x1.55553e1068f19p-5, 0x1.6c087e89a359dp-10, -0x1.99343027bf8c3p-16}};
constexpr double kS1 = -0x1.555545995a603p-3, kS2 = 0x1.1107605230bc4p-7, kS3 = -0x1.994eb3774cf24p-13;

// Four lanes of __sincosf_fma's path for |phi| < 120 (reduce_fast, then sincosf_poly), each
// operation the one glibc's FMA build runs; a lane below 2^-12 gets (sin, cos) = (phi, 1) as there.
// The polynomial path at quadrant 0 is also glibc's |phi| < pi/4 path (x - 0 * pi/2 = x, exactly).
__attribute__((target("avx2,fma"))) void fourLanes(const float* phi, float* s, float* c) {
  const __m128 y = _mm_loadu_ps(phi);
  const __m256d x = _mm256_cvtps_pd(y);
  __m128i n = _mm256_cvttpd_epi32(_mm256_mul_pd(x, _mm256_set1_pd(kHalfPiInvScaled)));
  n = _mm_srai_epi32(_mm_add_epi32(n, _mm_set1_epi32(0x800000)), 24);
  const __m256d r = _mm256_fnmadd_pd(_mm256_cvtepi32_pd(n), _mm256_set1_pd(kHalfPi), x);
  const __m128i q = _mm_and_si128(n, _mm_set1_epi32(3));
  // sign[n & 3] = {1, -1, -1, 1}; the second table for n & 2
  const __m128i negative32 = _mm_or_si128(_mm_cmpeq_epi32(q, _mm_set1_epi32(1)), _mm_cmpeq_epi32(q, _mm_set1_epi32(2)));
  const __m256d negative = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(negative32));
  const __m256d upper = _mm256_castsi256_pd(
      _mm256_cvtepi32_epi64(_mm_cmpeq_epi32(_mm_and_si128(n, _mm_set1_epi32(2)), _mm_set1_epi32(2))));
  const __m256d sign = _mm256_blendv_pd(_mm256_set1_pd(1.0), _mm256_set1_pd(-1.0), negative);
  __m256d cc[5];
  for (int i = 0; i < 5; ++i) cc[i] = _mm256_blendv_pd(_mm256_set1_pd(kC[0][i]), _mm256_set1_pd(kC[1][i]), upper);
  const __m256d X = _mm256_mul_pd(r, sign), X2 = _mm256_mul_pd(r, r);
  const __m256d X3 = _mm256_mul_pd(X2, X), X4 = _mm256_mul_pd(X2, X2);
  const __m256d X5 = _mm256_mul_pd(X2, X3), X6 = _mm256_mul_pd(X2, X4);
  const __m256d c1 = _mm256_fmadd_pd(X2, cc[1], cc[0]);
  const __m256d s1 = _mm256_fmadd_pd(X2, _mm256_set1_pd(kS3), _mm256_set1_pd(kS2));
  const __m256d c2 = _mm256_fmadd_pd(X2, cc[4], cc[3]);
  const __m256d sPart = _mm256_fmadd_pd(X3, _mm256_set1_pd(kS1), X);
  const __m256d cPart = _mm256_fmadd_pd(X4, cc[2], c1);
  const __m128 sinPoly = _mm256_cvtpd_ps(_mm256_fmadd_pd(s1, X5, sPart));
  const __m128 cosPoly = _mm256_cvtpd_ps(_mm256_fmadd_pd(c2, X6, cPart));
  // odd quadrants swap the two; tiny angles keep (phi, 1)
  const __m128 odd = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(n, _mm_set1_epi32(1)), _mm_set1_epi32(1)));
  const __m128i top12 = _mm_and_si128(_mm_srli_epi32(_mm_castps_si128(y), 20), _mm_set1_epi32(0x7ff));
  const __m128 tiny = _mm_castsi128_ps(_mm_cmpgt_epi32(_mm_set1_epi32(0x398), top12));
  __m128 sinv = _mm_blendv_ps(sinPoly, cosPoly, odd), cosv = _mm_blendv_ps(cosPoly, sinPoly, odd);
  sinv = _mm_blendv_ps(sinv, y, tiny);
  cosv = _mm_blendv_ps(cosv, _mm_set1_ps(1.0f), tiny);
  _mm_storeu_ps(s, sinv);
  _mm_storeu_ps(c, cosv);
}

// Lanes for four angles at a time where all are in the reduced range (|phi| < 120: glibc's
// abstop12 <= 0x42e), libm for the rest.
__attribute__((target("avx2,fma"))) void fmaLanes(const float* phi, int n, float* s, float* c) {
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    bool inRange = true;
    for (int l = 0; l < 4; ++l) {
      uint32_t bits;
      std::memcpy(&bits, &phi[k + l], 4);
      inRange &= ((bits >> 20) & 0x7ff) <= 0x42e;
    }
    if (inRange) fourLanes(phi + k, s + k, c + k);
    else libmSincos(phi + k, 4, s + k, c + k);
  }
  libmSincos(phi + k, n - k, s + k, c + k);
}

// The lanes agree with libm on a spread of the angles the sphere samples use (v = k / 2^24 on a
// stride, and the quadrant boundaries' neighbours): otherwise this glibc computes sincosf another way.
bool lanesMatchLibm() {
  constexpr int kCount = 4096;
  static float phi[kCount], s[kCount], c[kCount], sRef[kCount], cRef[kCount];
  constexpr float kPiF = 3.14159265358979323846f;
  for (int k = 0; k < kCount; ++k) {
    const float v = k < kCount / 2 ? float(uint32_t(k) * 8191u % 16777216u) * (1.0f / 16777216.0f)
                                   : float(k - kCount / 2) * (1.0f / 2048.0f);
    phi[k] = 2 * kPiF * v;
  }
  fmaLanes(phi, kCount, s, c);
  libmSincos(phi, kCount, sRef, cRef);
  return std::memcmp(s, sRef, sizeof s) == 0 && std::memcmp(c, cRef, sizeof c) == 0;
}

bool useFmaLanes() {
  static const bool use = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && lanesMatchLibm();
  return use;
}
#else
bool useFmaLanes() { return false; }
#endif

}  // namespace

void sphereSincos(const float* phi, int n, float* s, float* c) {
#ifdef VR_SINCOS_LANES
  if (useFmaLanes()) {
    fmaLanes(phi, n, s, c);
    return;
  }
#endif
  libmSincos(phi, n, s, c);
}

const char* sphereSincosKernel() { return useFmaLanes() ? "fma-lanes" : "libm"; }

}  // namespace vr
