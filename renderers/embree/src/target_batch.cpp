#include "target_batch.h"

namespace vr {

void TargetBatch::flush() {
  if (count_ == 0) return;
  if (table_.allBatched) {
    float pHat[kMaxLanes], pSrc[kMaxLanes];
    evaluateMixedTargets(surface_, emitters_, table_, emitter_, u_, v_, count_, pHat, pSrc, nullptr);
    for (int j = 0; j < count_; ++j) *out_[j] = pHat[j];
  } else {   // other emitter types (or shaped ones): evaluate's own path, one entry at a time
    for (int j = 0; j < count_; ++j) *out_[j] = emitters_.evaluate(*surface_[j], LightSample{emitter_[j], u_[j], v_[j]}).pHat;
  }
  count_ = 0;
}

}  // namespace vr
