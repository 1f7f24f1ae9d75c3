#include "frame_loop.h"

#include <algorithm>

#include "gbuffer.h"
#include "instant_radiosity.h"
#include "pass_timer.h"
#include "passes.h"
#include "reference.h"

namespace vr {
namespace {

FrameImage blankImage(int W, int H) {
  const size_t N = size_t(W) * H;
  FrameImage img;
  img.width = W;
  img.height = H;
  img.rgb.assign(3 * N, 0.0f);
  img.vbar.assign(N, 0.0f);
  img.weight.assign(N, 0.0f);
  img.confidence.assign(N, 0.0f);
  return img;
}

// The reservoirs that flow between a frame's passes, allocated once for the sequence.
struct ReservoirBuffers {
  std::vector<Reservoir> canonical, temporal, spatial;
  std::vector<Reservoir> stored;   // the previous frame's final reservoirs
  explicit ReservoirBuffers(size_t n) : canonical(n), temporal(n), spatial(n), stored(n) {}
};

// initial -> temporal -> spatial -> shade; the final reservoirs become `stored`.
void restirPasses(const PassContext& ctx, const PreviousFrame& prev, ReservoirBuffers& R, FrameImage& img,
                  FrameStats& stats) {
  uint64_t initialRays, spatialRays, finalRays;
  {
    PassTimer t(stats, "initial");
    initialRays = initialPass(ctx, R.canonical);
  }
  {
    PassTimer t(stats, "temporal");
    temporalPass(ctx, prev, R.canonical, R.temporal);
  }
  {
    PassTimer t(stats, "spatial");
    spatialRays = spatialPass(ctx, R.temporal, R.spatial);
  }
  {
    PassTimer t(stats, "shade");
    finalRays = shadePass(ctx, R.spatial, img);
  }
  stats.rays.emplace_back("initial", initialRays);
  stats.rays.emplace_back("spatial", spatialRays);
  stats.rays.emplace_back("final", finalRays);
  R.stored.swap(R.spatial);
}

}  // namespace

uint64_t FrameStats::totalShadowRays() const {
  uint64_t total = 0;
  for (auto& r : rays) total += r.second;
  return total;
}

json cpuTimings(const FrameStats& stats) {
  json cpu = json::object();
  double total = 0;
  for (auto& p : stats.cpuMs) { cpu[p.first] = p.second; total += p.second; }
  cpu["total"] = total;
  if (stats.rawRayCpuMs >= 0) cpu["raw_rays"] = stats.rawRayCpuMs;
  return cpu;
}

void renderSequence(const SceneData& scene, const RenderSettings& settings, const FrameSink& sink) {
  Tracer tracer(scene);
  const RestirParams& P = settings.params;
  ReservoirBuffers reservoirs(size_t(scene.width) * scene.height);
  FrameContext prev;
  bool havePrev = false;
  int prevSceneFrame = -1;   // the scene frame prev's G-buffer was traced for
  std::vector<Surface> spareSurfaces;   // the G-buffer of two frames ago, overwritten (no page faults)

  for (int f = 0; f < settings.frames; ++f) {
    // Past the stage's last time code the scene holds still (a static scene still runs frames
    // so that temporal reuse converges); the random streams keep counting frames.
    const int sf = std::min(f, scene.frames - 1), sfPrev = std::max(0, std::min(f - 1, scene.frames - 1));
    FrameStats stats;
    FrameContext cur;
    FrameImage img = blankImage(scene.width, scene.height);
    uint64_t vplPathRays = 0;
    {
      PassTimer t(stats, "bvh");
      tracer.setFrame(sf);
    }
    {
      PassTimer t(stats, "emitters");
      cur.emitters = frameEmitters(scene, sf, tracer, vplPathRays);
    }
    cur.camera = cameraAt(scene, sf);
    {
      PassTimer t(stats, "gbuffer");
      // Everything the G-buffer reads (camera, geometry, the domes behind a miss) is a function
      // of the scene frame and the camera rays go through the pixel centres, so a frame of the
      // previous one's scene frame (a static stage: every frame after the first) keeps its
      // surfaces, copied into the spare storage: the same bits as tracing them again.
      if (havePrev && sf == prevSceneFrame) {
        cur.gbuffer.width = prev.gbuffer.width;
        cur.gbuffer.height = prev.gbuffer.height;
        cur.gbuffer.surfaces = std::move(spareSurfaces);
        cur.gbuffer.surfaces.assign(prev.gbuffer.surfaces.begin(), prev.gbuffer.surfaces.end());
      } else {
        cur.gbuffer = renderGBuffer(scene, tracer, cur.camera, sf, std::move(spareSurfaces));
        addBackground(cur.gbuffer, cur.camera, cur.emitters);
      }
    }
    if (P.reference) {
      uint64_t rays = 0;
      {
        PassTimer t(stats, "reference");
        renderReference(cur.gbuffer, cur.emitters, tracer, settings.seed, f, settings.spp, img, rays);
      }
      stats.rays.emplace_back("reference", rays);
    } else {
      PassContext ctx{scene, cur, tracer, P, settings.seed, f};
      PreviousFrame previous{havePrev ? &prev : nullptr, &reservoirs.stored, sfPrev};
      restirPasses(ctx, previous, reservoirs, img, stats);
    }
    if (settings.rawRayBaseline) {
      const double cpuStart = PassTimer::processCpuMs();
      stats.rawRayMs = timeRawRays(cur.gbuffer, cur.emitters, tracer, stats.totalShadowRays(), settings.seed, f);
      stats.rawRayCpuMs = PassTimer::processCpuMs() - cpuStart;
    }
    stats.lightPathRays = vplPathRays;
    writeAuxImages(cur.gbuffer, img);
    sink(f, img, stats);
    spareSurfaces = std::move(prev.gbuffer.surfaces);
    prev = std::move(cur);
    prevSceneFrame = sf;
    havePrev = true;
  }
}

}  // namespace vr
