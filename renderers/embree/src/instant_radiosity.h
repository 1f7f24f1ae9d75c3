// The emitters of a frame: the interchange's records plus, where the scene asks for it,
// virtual point lights deposited at the first bounce of light paths (Keller 1997).
#pragma once
#include <cstdint>

#include "emitters.h"
#include "scene_io.h"
#include "tracer.h"

namespace vr {

// VPLs use a fixed seed of their own: they are part of the scene, the same for every method,
// seed and reference, so methods are compared on one integrand.
constexpr uint32_t kVplSeed = 0x5eed;

EmitterSet frameEmitters(const SceneData& scene, int frame, const Tracer& tracer, uint64_t& raysTraced);

}  // namespace vr
