// Float EXR frames: R, G, B, the reservoir's aux channels and, for the reference, its variance.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "frame_image.h"

namespace vr {

void writeFrameExr(const std::string& path, const FrameImage& img,
                   const std::vector<std::pair<std::string, std::string>>& attributes);

}  // namespace vr
