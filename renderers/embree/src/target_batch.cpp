#include "target_batch.h"

namespace vr {

void TargetBatch::flush() {
  if (count_ == 0) return;
  if (table_.allBatched) {
    float pHat[kMaxLanes], pSrc[kMaxLanes];
    CandidateContributions lanes;
    evaluateMixedTargets(surface_, emitters_, table_, emitter_, u_, v_, count_, pHat, pSrc,
                         withContributions_ ? &lanes : nullptr);
    for (int j = 0; j < count_; ++j) {
      *out_[j] = pHat[j];
      if (contribution_[j]) *contribution_[j] = pHat[j] > 0 ? lanes.at(j, pHat[j]) : LightContribution();
    }
  } else {   // other emitter types (or shaped ones): evaluate's own path, one entry at a time
    for (int j = 0; j < count_; ++j) {
      const LightContribution c = emitters_.evaluate(*surface_[j], LightSample{emitter_[j], u_[j], v_[j]});
      *out_[j] = c.pHat;
      if (contribution_[j]) *contribution_[j] = c;
    }
  }
  count_ = 0;
}

}  // namespace vr
