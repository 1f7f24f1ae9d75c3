// The primary-hit pass: one camera ray through each pixel centre (row 0 at the top).
#pragma once
#include <vector>

#include "emitters.h"
#include "frame_image.h"
#include "scene_io.h"
#include "surface.h"
#include "tracer.h"

namespace vr {

struct Camera {
  Mat4 toWorld, toCamera;
  float tanHalfFovY = 0.5f, aspect = 1, nearClip = 0, farClip = 1e30f;
  float shiftX = 0, shiftY = 0;   // the film window's shift (aperture offsets), in half images
  bool orthographic = false;      // parallel rays from the view window (tanHalfFovY: its half height)
  int width = 1, height = 1;
  Vec3 origin() const { return toWorld.point(Vec3()); }
  // A pixel position's ray (px, py in pixels, (0,0) the top-left corner): pipeline/camera_rays.py.
  Vec3 direction(float px, float py) const;
  Vec3 originAt(float px, float py) const;
  // Screen position (pixels) of a world point; false when behind the camera.
  bool project(Vec3 world, float& px, float& py, float& viewDepth) const;
};

Camera cameraAt(const SceneData& scene, int frame);

struct GBuffer {
  int width = 0, height = 0;
  std::vector<Surface> surfaces;
  const Surface& at(int x, int y) const { return surfaces[size_t(y) * width + x]; }
};

// storage: a G-buffer's surfaces from an earlier frame to overwrite (its pages already mapped:
// a fresh 70 MB vector a frame at 1280x720 cost its page faults inside the pass), or empty.
GBuffer renderGBuffer(const SceneData& scene, const Tracer& tracer, const Camera& camera, int frame,
                      std::vector<Surface> storage = {});
// The G-buffer's albedo and normal as the frame's denoiser aux images (FrameImage::albedo, normal).
void writeAuxImages(const GBuffer& g, FrameImage& img);
// A camera ray that misses sees the domes (no parallax): the pixel's emission, every method alike.
void addBackground(GBuffer& g, const Camera& camera, const EmitterSet& emitters);

}  // namespace vr
