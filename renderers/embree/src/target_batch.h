// The targets p_hat(y) that a temporal or spatial pass still has to evaluate, gathered over a row
// segment of pixels and evaluated together: each entry is one (surface, sample) pair against one
// frame's emitters, so a batch of them runs through the initial pass's mixed lanes
// (evaluateMixedTargets) where every emitter is a batched type, one lane an entry, instead of one
// EmitterSet::evaluate call each. The lanes give evaluate's value bit for bit (candidate_targets.h),
// so where a value comes from changes no image (tests/test_embree_fast_passes.py).
#pragma once
#include "candidate_targets.h"
#include "emitters.h"
#include "surface.h"

namespace vr {

class TargetBatch {
 public:
  // withContributions: the entries' whole LightContribution too (for the shadow rays traced after).
  TargetBatch(const EmitterSet& emitters, const EmitterTable& table, bool withContributions = false)
      : emitters_(emitters), table_(table), withContributions_(withContributions) {}
  // p_hat of y at s (s valid) will be written to *out by the next flush (at the latest), and
  // the contribution to *contribution (a batch made withContributions; its f, direction and
  // distance as evaluate gives them where p_hat > 0, the only case traceVisibility reads them).
  void add(const Surface* s, const LightSample& y, float* out, LightContribution* contribution = nullptr) {
    if (count_ == kMaxLanes) flush();
    surface_[count_] = s;
    emitter_[count_] = y.emitter;
    u_[count_] = y.u;
    v_[count_] = y.v;
    out_[count_] = out;
    contribution_[count_] = contribution;
    ++count_;
  }
  // Evaluates every pending entry and writes each one's target.
  void flush();

 private:
  const EmitterSet& emitters_;
  const EmitterTable& table_;
  const bool withContributions_;
  int count_ = 0;
  const Surface* surface_[kMaxLanes];
  int emitter_[kMaxLanes];
  float u_[kMaxLanes], v_[kMaxLanes];
  float* out_[kMaxLanes];
  LightContribution* contribution_[kMaxLanes];
};

}  // namespace vr
