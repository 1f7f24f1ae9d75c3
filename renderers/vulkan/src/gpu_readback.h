// What the host reads back after a submission (the read-back buffers are host-visible): the
// frame's image planes, its shadow-ray counts per pass, the VPLs the light paths made.
#pragma once
#include <vector>

#include "emitters.h"
#include "frame_image.h"
#include "gpu_frame_loop.h"
#include "gpu_resources.h"

namespace vr {

FrameImage readFrameImage(const GpuResources& R, const SequenceShape& shape);
void readRayCounts(const GpuResources& R, const SequenceShape& shape, GpuFrameStats& stats);
uint32_t readCounter(const GpuResources& R, uint32_t slot);
// The VPLs made (in path order) appended to the frame's emitters and their records.
void appendVpls(const GpuResources& R, const SequenceShape& shape, std::vector<Emitter>& list,
                std::vector<float>& records);

}  // namespace vr
