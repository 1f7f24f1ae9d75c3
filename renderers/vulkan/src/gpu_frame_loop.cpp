#include "gpu_frame_loop.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>

#include "emitters.h"
#include "gpu_readback.h"
#include "gpu_resources.h"
#include "gpu_submit.h"
#include "gpu_upload.h"
#include "pass_recorder.h"

namespace vr {
namespace {

using Clock = std::chrono::steady_clock;

// The frame's emitters: the scene's records at the scene frame, then the VPLs its light paths
// deposit (instant radiosity), as one set with its alias table.
struct FrameEmitters {
  std::vector<float> records;
  std::vector<Emitter> list;
  EmitterSet set;
  double hostMs = 0;   // host: records, alias tables, staging (the light paths are "vpl")
};

// A sequence on one device: the resources made once, then per frame the uploads, one submission
// for the light paths (if the scene has VPLs), one for the frame's passes, one for the raw-ray
// baseline (if asked), and the read-back.
class GpuSequence {
 public:
  GpuSequence(VulkanContext& vk, PipelineCache& pipelines, const SceneData& scene, const RenderSettings& settings,
              JobPhases* phases)
      : vk_(vk), scene_(scene), settings_(settings), shape_(SequenceShape::of(vk, scene, settings)),
        R_(vk, scene, settings, shape_, pipelines, phases), passes_(R_, shape_), phases_(phases) {
    PhaseScope t(phases, "geometry");   // the host BVH's static part (SplitBvh)
    upload_ = std::make_unique<GeometryUpload>(scene, R_, shape_);
  }
  void render(const GpuFrameSink& sink);

 private:
  VulkanContext& vk_;
  const SceneData& scene_;
  const RenderSettings& settings_;
  const SequenceShape shape_;
  GpuResources R_;
  std::unique_ptr<GeometryUpload> upload_;
  PassRecorder passes_;
  JobPhases* phases_;
  std::vector<float> prevRecords_;   // the previous frame's emitter records (temporal reuse)
  // The scene frame whose G-buffer bGbuf holds (-1: none yet). Everything the G-buffer pass reads
  // (camera, geometry, mesh records, the domes' records, the resolution) is a function of the
  // scene frame alone, and the camera rays go through the pixel centres (no jitter), so a frame
  // of the same scene frame (a static stage: every frame; past an animation's last time code)
  // keeps it: the same bits as tracing it again.
  int gbufferSceneFrame_ = -1;

  FrameEmitters sceneEmitters(int sf) const;
  void lightPaths(int sf, gpu::FrameConstants& fc, FrameEmitters& emitters, GpuFrameStats& stats);
  void stageFrameEmitters(int f, gpu::FrameConstants& fc, const FrameEmitters& emitters, GpuFrameStats& stats);
  void runFrame(const gpu::FrameConstants& fc, bool traceGbuffer, GpuFrameStats& stats);
  double timeRawRays(uint64_t rays, GpuFrameStats& stats);
};

void GpuSequence::render(const GpuFrameSink& sink) {
  Mat4 prevCameraToCamera;
  for (int f = 0; f < settings_.frames; ++f) {
    // Past the stage's last time code the scene holds still; the random streams keep counting frames.
    const int sf = std::min(f, scene_.frames - 1), sfPrev = std::max(0, std::min(f - 1, scene_.frames - 1));
    GpuFrameStats stats;
    stats.gpuTimestamps = shape_.timestamps;
    {
      const auto t0 = Clock::now();
      upload_->stageGeometry(sf);
      stats.ms.emplace_back("bvh", hostMs(t0));
    }
    upload_->stageMeshes(sf, sfPrev);
    gpu::FrameConstants fc = frameConstants(scene_, shape_, settings_.seed, f, sf, f > 0 ? &prevCameraToCamera : nullptr);
    prevCameraToCamera = inverseAffine(scene_.camera.toWorld[sf]);
    FrameEmitters emitters = sceneEmitters(sf);
    if (shape_.vplPaths > 0) lightPaths(sf, fc, emitters, stats);
    stageFrameEmitters(f, fc, emitters, stats);
    const bool traceGbuffer = sf != gbufferSceneFrame_;
    gbufferSceneFrame_ = sf;
    runFrame(fc, traceGbuffer, stats);
    readRayCounts(R_, shape_, stats);
    if (shape_.rawRays) stats.rawRayMs = timeRawRays(stats.totalShadowRays(), stats);
    FrameImage image;
    {
      PhaseScope t(phases_, "readback");
      image = readFrameImage(R_, shape_);
    }
    sink(f, image, stats);
  }
}

FrameEmitters GpuSequence::sceneEmitters(int sf) const {
  FrameEmitters e;
  e.records = scene_.emitters[sf];
  const auto t0 = Clock::now();
  for (int i = 0; i < scene_.emitterCount; ++i) e.list.push_back(Emitter::fromRecord(&e.records[size_t(i) * kEmitterFloats]));
  e.set = EmitterSet(e.list, scene_.vplClamp, &scene_.environment);
  e.hostMs = hostMs(t0);
  return e;
}

// Instant radiosity (renderers/embree/src/instant_radiosity.cpp): the light paths sample the
// scene's own emitters, in a submission of their own; the host appends the VPLs made, in path
// order, and rebuilds the alias table over all.
void GpuSequence::lightPaths(int sf, gpu::FrameConstants& fc, FrameEmitters& e, GpuFrameStats& stats) {
  const auto t0 = Clock::now();
  stageEmitters(R_, e.set, e.records);
  fc.emitterCount = e.set.size();
  fc.prevEmitterCount = e.set.size();
  fc.totalPower = e.set.totalPower();
  writeFrameConstants(R_, fc);
  const gpu::VplParams vpl{shape_.vplPaths, kVplSeed, sf};
  std::memcpy(R_.passBlock(kVpl), &vpl, sizeof vpl);
  VkCommandBuffer cmd = R_.cmd;
  beginCommands(cmd);
  upload_->recordUpload(cmd, shape_.emitterCount, 0);
  upload_->recordAccelBuild(cmd);
  passes_.vpl(cmd);
  endCommands(cmd);
  submitAndWait(vk_, cmd, R_.fence, "vpl");
  appendVpls(R_, shape_, e.list, e.records);
  e.set = EmitterSet(std::move(e.list), scene_.vplClamp, &scene_.environment);
  stats.lightPathRays = readCounter(R_, COUNTER_VPL);
  stats.ms.emplace_back("vpl", hostMs(t0));
}

// The frame's emitters and the previous frame's (temporal reuse reads both) into staging, and
// the frame constants complete.
void GpuSequence::stageFrameEmitters(int f, gpu::FrameConstants& fc, const FrameEmitters& e, GpuFrameStats& stats) {
  const auto t0 = Clock::now();
  stageEmitters(R_, e.set, e.records);
  const std::vector<float>& prev = f > 0 ? prevRecords_ : e.records;
  std::memcpy(R_.staging[bPrevEmitters].mapped, prev.data(), prev.size() * sizeof(float));
  fc.prevEmitterCount = int32_t(prev.size() / kEmitterFloats);
  stats.ms.emplace_back("emitters", e.hostMs + hostMs(t0));
  prevRecords_ = e.records;
  fc.emitterCount = e.set.size();
  fc.totalPower = e.set.totalPower();
  writeFrameConstants(R_, fc);
}

// One submission: upload, (ray query) the acceleration structures, the passes, the store; a
// timestamp after each (render.json's per-pass GPU milliseconds). On a CPU device each pass is a
// submission of its own, so that the process's CPU time across it is the pass's (lavapipe runs
// the passes one after the other on its threads anyway: the extra submissions cost a handful of
// microseconds, not a pipeline drain).
void GpuSequence::runFrame(const gpu::FrameConstants& fc, bool traceGbuffer, GpuFrameStats& stats) {
  VkCommandBuffer cmd = R_.cmd;
  beginCommands(cmd);
  GpuTimer timer(vk_, R_.queries, cmd);
  timer.start(kFrameQueries);
  const auto started = Clock::now();
  double cpuMark = processCpuMs();
  auto endPass = [&](const char* name, bool last) {
    timer.stamp(name);
    if (!last && !shape_.cpuDevice) return;
    endCommands(cmd);
    submitAndWait(vk_, cmd, R_.fence, "frame");
    const double cpuNow = processCpuMs();
    if (shape_.cpuDevice) stats.cpuMs.emplace_back(name, cpuNow - cpuMark);
    cpuMark = cpuNow;
    if (!last) beginCommands(cmd);
  };
  upload_->recordUpload(cmd, size_t(fc.emitterCount), size_t(fc.prevEmitterCount));
  endPass("upload", false);
  if (shape_.rayQuery) {
    upload_->recordAccelBuild(cmd);
    endPass("accel", false);
  }
  if (traceGbuffer) passes_.gbuffer(cmd);
  endPass("gbuffer", false);   // kept from the previous frame: ~0 ms, the pass's entry stays
  if (shape_.reference) {
    passes_.reference(cmd);
    endPass("reference", false);
  } else {
    passes_.initial(cmd);
    endPass("initial", false);
    passes_.temporal(cmd);
    endPass("temporal", false);
    passes_.spatial(cmd);
    endPass("spatial", false);
    passes_.shade(cmd);
    endPass("shade", false);
  }
  passes_.store(cmd, traceGbuffer);
  endPass("store", true);
  const double wallMs = hostMs(started);
  if (shape_.timestamps) {
    for (auto& interval : timer.intervals()) stats.ms.push_back(interval);
  } else {
    stats.ms.emplace_back("gpu", wallMs);   // no timestamps on this queue: the submissions' wall time
  }
}

// --raw-ray-baseline: the frame's shadow-ray count traced bare (shaders/raw_rays.comp), in a
// submission after the frame, on its G-buffer and emitters; the traced dispatch is timed.
double GpuSequence::timeRawRays(uint64_t rays, GpuFrameStats& stats) {
  if (rays == 0) {
    if (shape_.cpuDevice) stats.rawRayCpuMs = 0.0;
    return 0.0;
  }
  VkCommandBuffer cmd = R_.cmd;
  beginCommands(cmd);
  passes_.rawRayPixels(cmd);
  GpuTimer timer(vk_, R_.queries, cmd);
  timer.start(2);
  passes_.rawRays(cmd, rays);
  timer.stamp("raw_rays");
  endCommands(cmd);
  const auto t0 = Clock::now();
  const double cpu0 = processCpuMs();
  submitAndWait(vk_, cmd, R_.fence, "raw rays");
  if (shape_.cpuDevice) stats.rawRayCpuMs = processCpuMs() - cpu0;   // the pixel list's dispatch included
  if (!shape_.timestamps) return hostMs(t0);
  return timer.intervals().front().second;
}

}  // namespace

void renderSequenceGpu(VulkanContext& vk, PipelineCache& pipelines, const SceneData& scene,
                       const RenderSettings& settings, const GpuFrameSink& sink, JobPhases* phases) {
  auto sequence = std::make_unique<GpuSequence>(vk, pipelines, scene, settings, phases);
  sequence->render(sink);
  PhaseScope t(phases, "teardown");
  sequence.reset();
}

}  // namespace vr
