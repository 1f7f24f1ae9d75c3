// The frame loop of docs/spec.md on a Vulkan device: per frame the host builds the BVH (when a
// mesh moved) and the emitter set with its alias table, uploads them, and records one command
// buffer: gbuffer -> initial -> temporal -> spatial -> shade (or reference), each pass a compute
// shader with its own std140 parameter block and a timestamp after it. The pieces: resources
// made once (gpu_resources.h), uploads (gpu_upload.h), one recording function per pass
// (pass_recorder.h), submission and timestamps (gpu_submit.h), read-back (gpu_readback.h).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "frame_image.h"
#include "job_phases.h"
#include "pipeline_cache.h"
#include "job_cli.h"
#include "restir_params.h"
#include "scene_io.h"
#include "vk_context.h"

namespace vr {

struct GpuFrameStats {
  std::vector<std::pair<std::string, double>> ms;        // pass -> milliseconds, in pass order
  std::vector<std::pair<std::string, uint64_t>> rays;    // pass -> shadow rays traced
  uint64_t lightPathRays = 0;                            // instant radiosity paths traced (not shadow rays)
  bool gpuTimestamps = true;                             // false: the queue has none (host times)
  double rawRayMs = -1;                                  // --raw-ray-baseline: the bare rays' GPU time
  // A CPU device (lavapipe) only: pass -> CPU ms of all the process's threads while the device ran
  // it (render.json cpu_ms, as Embree's: what the load of a shared machine does not inflate).
  std::vector<std::pair<std::string, double>> cpuMs;
  double rawRayCpuMs = -1;
  uint64_t totalShadowRays() const {
    uint64_t t = 0;
    for (auto& r : rays) t += r.second;
    return t;
  }
};

using GpuFrameSink = std::function<void(int frame, const FrameImage&, const GpuFrameStats&)>;

// pipelines: the process's (kept across the jobs of a list); phases (may be null): the set-up
// outside the frames timed (render.json job_ms).
void renderSequenceGpu(VulkanContext& vk, PipelineCache& pipelines, const SceneData& scene,
                       const RenderSettings& settings, const GpuFrameSink& sink, JobPhases* phases = nullptr);

}  // namespace vr
