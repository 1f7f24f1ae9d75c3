// One rendered frame as every native backend hands it to exr_output: RGB, the stored
// reservoir's aux channels, the primary hit's albedo and normal (a denoiser's auxiliary images)
// and, for the reference, the variance of the per-pixel mean.
#pragma once
#include <vector>

namespace vr {

struct FrameImage {
  int width = 0, height = 0;
  std::vector<float> rgb;                    // 3 per pixel, row 0 at the top
  std::vector<float> vbar, weight, confidence;
  // 3 per pixel, the camera ray through the pixel centre's hit (gbuffer): its albedo and its
  // world-space normal facing the camera; 0 where the ray misses. Noise-free: no sample in them.
  std::vector<float> albedo, normal;
  std::vector<float> variance;               // reference: 3 per pixel, variance of the mean
};

}  // namespace vr
