// The per-pixel reservoir of docs/spec.md, kept across frames.
#pragma once
#include <cmath>

#include "emitters.h"

namespace vr {

struct Reservoir {
  LightSample y;        // the selected light sample
  float W = 0;          // unbiased contribution weight (~ 1 / p(y))
  float M = 0;          // confidence weight (candidate count)
  float vbar = 0;       // visibility estimate in [0, 1] carried with y
  Vec3 C;               // tokuyoshi2024-rgb: the RGB estimate carried instead of vbar
  int age = 0;          // frames since vbar was traced
  float originX = -1, originY = -1;   // pixel (current frame's screen) where vbar was traced
  // p_hat(y) at the pixel and frame whose pass produced this reservoir (its resampling domain),
  // where that pass evaluated it (initial RIS, a combination); -1 = not known. A cache only:
  // the value is the one EmitterSet::evaluate gives there, so using it changes no bit. It stays
  // true when the reservoir is reused elsewhere, as a candidate of its own domain.
  float pHatHere = -1;

  bool empty() const { return y.empty() || !(W > 0); }
  void clearSample() { y = LightSample(); W = 0; vbar = 0; C = Vec3(); pHatHere = -1; }
  // RTXDI drops reservoirs whose weight is NaN/Inf when it loads them.
  bool finite() const {
    return std::isfinite(W) && std::isfinite(M) && std::isfinite(vbar) &&
           std::isfinite(C.x + C.y + C.z);
  }
};

}  // namespace vr
