// `reference`: N independent samples a pixel from the source pdf, each with its own shadow
// ray, no reuse: the converged ground truth, with the variance of its mean for Z-tests.
#pragma once
#include <cstdint>

#include "emitters.h"
#include "frame_loop.h"
#include "gbuffer.h"
#include "tracer.h"

namespace vr {

void renderReference(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint32_t seed,
                     int frame, int spp, FrameImage& img, uint64_t& rays);

}  // namespace vr
