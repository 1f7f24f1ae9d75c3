#include "frame_loop.h"

#include <chrono>
#include <cmath>

#include "gbuffer.h"
#include "instant_radiosity.h"
#include "pass_timer.h"
#include "reference.h"
#include "resampling.h"
#include "rng.h"
#include "tracer.h"

namespace vr {
namespace {

struct FrameContext {
  Camera camera;
  GBuffer gbuffer;
  EmitterSet emitters;
};

// RTXDI's neighbour test: same surface within a normal and a relative view-depth threshold.
bool similarSurface(const Surface& a, const Surface& b, float normalThreshold, float depthThreshold) {
  return a.valid && b.valid && dot(a.normal, b.normal) >= normalThreshold &&
         std::fabs(a.viewDepth - b.viewDepth) <= depthThreshold * a.viewDepth;
}

// A fresh shadow ray from s to r's sample: the candidate's vbar (and RGB C) become exact at s.
void traceVisibility(Reservoir& r, const Surface& s, const EmitterSet& emitters, const Tracer& tracer,
                     int px, int py, uint64_t& rays) {
  LightContribution c = emitters.evaluate(s, r.y);
  bool v = false;
  if (c.pHat > 0) {
    ++rays;
    v = tracer.visible(s.position, s.normal, c.toLight, c.distance);
  }
  r.vbar = v ? 1.0f : 0.0f;
  r.C = v ? c.f / c.pHat : Vec3();
  r.age = 0;
  r.originX = float(px);
  r.originY = float(py);
}

bool spatialNeedsRay(const VisibilityReuseParams& vis, const Reservoir& r, int px, int py, float uSchedule) {
  switch (vis.schedule) {
    case RaySchedule::Spatial: return true;
    case RaySchedule::Fraction: return uSchedule < vis.spatialFraction;
    case RaySchedule::Age: {
      // RTXDI: reuse a stored value while 0 < age <= max_age and it travelled < max_distance.
      float dx = r.originX - float(px), dy = r.originY - float(py);
      bool reusable = r.age > 0 && r.age <= vis.maxAge && std::sqrt(dx * dx + dy * dy) < vis.maxDistance;
      return !reusable;
    }
  }
  return true;
}

double timeRawRays(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint64_t count,
                   uint32_t seed, int frame) {
  std::vector<int> valid;
  for (size_t i = 0; i < g.surfaces.size(); ++i)
    if (g.surfaces[i].valid) valid.push_back(int(i));
  if (valid.empty() || count == 0 || emitters.size() == 0) return 0;
  auto start = std::chrono::steady_clock::now();
  long long n = (long long)count, hits = 0;
#pragma omp parallel for reduction(+ : hits) schedule(static)
  for (long long j = 0; j < n; ++j) {
    const Surface& s = g.surfaces[valid[j % valid.size()]];
    Rng rng(seed, uint32_t(frame), uint32_t(j), Stream::RawBench);
    float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();   // sequenced, unlike call arguments
    LightSample y = emitters.sample(u0, u1, u2);
    LightContribution c = emitters.evaluate(s, y);
    Vec3 dir = c.pHat > 0 ? c.toLight : s.normal;
    float dist = c.pHat > 0 ? c.distance : 1.0f;
    hits += tracer.visible(s.position, s.normal, dir, dist) ? 1 : 0;
  }
  (void)hits;
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

uint64_t FrameStats::totalShadowRays() const {
  uint64_t total = 0;
  for (auto& r : rays) total += r.second;
  return total;
}

void renderSequence(const SceneData& scene, const RenderSettings& settings, const FrameSink& sink) {
  Tracer tracer(scene);
  const RestirParams& P = settings.params;
  const int W = scene.width, H = scene.height;
  const size_t N = size_t(W) * H;
  const uint32_t seed = settings.seed;
  std::vector<Reservoir> stored(N);   // the previous frame's final reservoirs
  FrameContext prev;
  bool havePrev = false;

  for (int f = 0; f < settings.frames; ++f) {
    // Past the stage's last time code the scene holds still (a static scene still runs frames
    // so that temporal reuse converges); the random streams keep counting frames.
    const int sf = std::min(f, scene.frames - 1), sfPrev = std::max(0, std::min(f - 1, scene.frames - 1));
    FrameStats stats;
    FrameContext cur;
    FrameImage img;
    img.width = W;
    img.height = H;
    img.rgb.assign(3 * N, 0.0f);
    img.vbar.assign(N, 0.0f);
    img.weight.assign(N, 0.0f);
    img.confidence.assign(N, 0.0f);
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
      cur.gbuffer = renderGBuffer(scene, tracer, cur.camera, sf);
      addBackground(cur.gbuffer, cur.camera, cur.emitters);
    }
    const GBuffer& G = cur.gbuffer;

    if (P.reference) {
      uint64_t rays = 0;
      {
        PassTimer t(stats, "reference");
        renderReference(G, cur.emitters, tracer, seed, f, settings.spp, img, rays);
      }
      stats.rays.emplace_back("reference", rays);
    } else {
      std::vector<Reservoir> canonical(N), temporal(N), spatial(N);
      uint64_t initialRays = 0, spatialRays = 0, finalRays = 0;
      {
        PassTimer t(stats, "initial");
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : initialRays)
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            size_t i = size_t(y) * W + x;
            const Surface& s = G.surfaces[i];
            if (!s.valid) continue;
            Rng rng(seed, uint32_t(f), uint32_t(i), Stream::Initial);
            Reservoir r = sampleInitial(s, cur.emitters, P.initial.numInitialSamples, rng);
            if (P.initial.enableInitialVisibility && !r.empty()) {
              traceVisibility(r, s, cur.emitters, tracer, x, y, initialRays);
              if (P.initial.discardInvisibleInitial && r.vbar == 0) r.clearSample();   // Bitterli 2020
            }
            canonical[i] = r;
          }
      }
      {
        PassTimer t(stats, "temporal");
        const bool useTemporal = havePrev && P.temporal.enableTemporal;
#pragma omp parallel for schedule(dynamic, 4)
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            size_t i = size_t(y) * W + x;
            temporal[i] = canonical[i];
            const Surface& s = G.surfaces[i];
            if (!s.valid || !useTemporal) continue;
            // Reproject with object motion (the hit's local point at the previous frame's
            // transform) and camera motion (the previous camera); disocclusion fails the test.
            Vec3 xPrev = scene.meshes[s.mesh].toWorld[sfPrev].point(s.localPosition);
            float ppx, ppy, depth;
            if (!prev.camera.project(xPrev, ppx, ppy, depth)) continue;
            int qx = int(std::floor(ppx)), qy = int(std::floor(ppy));
            if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
            const Surface& ps = prev.gbuffer.at(qx, qy);
            if (!ps.valid || ps.mesh != s.mesh || dot(ps.normal, s.normal) < P.temporal.normalThreshold ||
                std::fabs(depth - ps.viewDepth) > P.temporal.depthThreshold * ps.viewDepth)
              continue;
            Reservoir t = stored[size_t(qy) * W + qx];
            if (!t.finite()) continue;
            t.M = std::min(t.M, P.temporal.maxHistoryLength * std::max(canonical[i].M, 1.0f));
            t.age += 1;
            t.originX += float(x - qx);
            t.originY += float(y - qy);
            Rng rng(seed, uint32_t(f), uint32_t(i), Stream::Temporal);
            CandidateSet set;
            set.add(canonical[i], &s, &cur.emitters);
            set.add(t, &ps, &prev.emitters);
            temporal[i] = combineReservoirs(set, P.mis, P.visibility.combine, rng);
          }
      }
      {
        PassTimer t(stats, "spatial");
        const bool traceSpatial = P.visibility.combine != VisibilityCombine::None;
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : spatialRays)
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            size_t i = size_t(y) * W + x;
            spatial[i] = temporal[i];
            const Surface& s = G.surfaces[i];
            if (!s.valid || P.spatial.numSpatialSamples == 0) continue;
            Rng rng(seed, uint32_t(f), uint32_t(i), Stream::Spatial);
            Rng schedule(seed, uint32_t(f), uint32_t(i), Stream::Schedule);
            CandidateSet set;
            set.add(temporal[i], &s, &cur.emitters);
            for (int k = 0; k < P.spatial.numSpatialSamples; ++k) {
              float radius = P.spatial.samplingRadius * std::sqrt(rng.next()), phi = 2 * kPi * rng.next();
              float uSchedule = schedule.next();
              int nx = x + int(std::lround(radius * std::cos(phi))), ny = y + int(std::lround(radius * std::sin(phi)));
              if ((nx == x && ny == y) || nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
              const Surface& ns = G.at(nx, ny);
              if (!similarSurface(s, ns, P.spatial.normalThreshold, P.spatial.depthThreshold)) continue;
              Reservoir r = temporal[size_t(ny) * W + nx];
              if (traceSpatial && !r.empty() && spatialNeedsRay(P.visibility, r, x, y, uSchedule))
                traceVisibility(r, s, cur.emitters, tracer, x, y, spatialRays);
              set.add(r, &ns, &cur.emitters);
            }
            if (set.count > 1) spatial[i] = combineReservoirs(set, P.mis, P.visibility.combine, rng);
          }
      }
      {
        PassTimer t(stats, "shade");
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : finalRays)
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            size_t i = size_t(y) * W + x;
            const Surface& s = G.surfaces[i];
            Reservoir& r = spatial[i];
            Vec3 color = s.emission;
            if (s.valid && !r.empty()) {
              LightContribution c = cur.emitters.evaluate(s, r.y);
              if (P.visibility.traceFinalVisibility) {
                traceVisibility(r, s, cur.emitters, tracer, x, y, finalRays);
                color += c.f * (r.W * r.vbar);
              } else if (P.visibility.carryRgb) {
                color += r.C * (c.pHat * r.W);    // p_hat(X) W_X C = sum_i w_i Vbar_i c_i
              } else {
                color += c.f * (r.W * r.vbar);    // wyman2021: selected V; tokuyoshi2024: WIS Vbar
              }
            }
            img.rgb[3 * i] = color.x;
            img.rgb[3 * i + 1] = color.y;
            img.rgb[3 * i + 2] = color.z;
            img.vbar[i] = r.vbar;
            img.weight[i] = r.W;
            img.confidence[i] = r.M;
          }
      }
      stats.rays.emplace_back("initial", initialRays);
      stats.rays.emplace_back("spatial", spatialRays);
      stats.rays.emplace_back("final", finalRays);
      stored.swap(spatial);
    }
    if (settings.rawRayBaseline) stats.rawRayMs = timeRawRays(G, cur.emitters, tracer, stats.totalShadowRays(), seed, f);
    stats.lightPathRays = vplPathRays;
    sink(f, img, stats);
    prev = std::move(cur);
    havePrev = true;
  }
}

}  // namespace vr
