// The spatially varying albedo of a scene packed for shaders/albedo.glsl (the layout is
// shaders/gpu_params.h's ALBEDO_*): written once per sequence, the same for every frame.
#pragma once
#include <vector>

#include "scene_io.h"

namespace vr {

std::vector<float> packAlbedo(const SceneData& scene);

}  // namespace vr
