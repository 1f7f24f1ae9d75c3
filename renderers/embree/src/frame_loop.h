// The frame loop of docs/spec.md: primary hit -> initial RIS -> [initial ray] -> temporal reuse
// -> spatial reuse -> [schedule rays] -> shade -> store the reservoir for the next frame.
// `reference` runs the same G-buffer and emitters with N independent samples a pixel instead.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "frame_image.h"
#include "job_cli.h"
#include "restir_params.h"
#include "scene_io.h"

namespace vr {

struct FrameStats {
  std::vector<std::pair<std::string, double>> ms;        // pass -> milliseconds, in pass order
  std::vector<std::pair<std::string, uint64_t>> rays;    // pass -> shadow rays traced
  uint64_t lightPathRays = 0;                            // instant radiosity paths (not shadow rays)
  double rawRayMs = -1;                                  // bare loop over the same ray count
  std::vector<std::pair<std::string, double>> cpuMs;     // pass -> CPU ms of all threads
  double rawRayCpuMs = -1;
  uint64_t totalShadowRays() const;
};

// The frame's CPU times for render.json (timings[].cpu_ms: pass -> ms, total, raw_rays).
json cpuTimings(const FrameStats& stats);

using FrameSink = std::function<void(int frame, const FrameImage&, const FrameStats&)>;

void renderSequence(const SceneData& scene, const RenderSettings& settings, const FrameSink& sink);

}  // namespace vr
