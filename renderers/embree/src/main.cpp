// visreuse-embree: renders one job of the interchange on Embree, or a list of jobs of one scene.
//   visreuse-embree --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]
//                   [--set key=value]... [--threads N] [--raw-ray-baseline] [--version]
//   visreuse-embree --scene DIR --jobs FILE [--threads N]   (job_cli.h: runJobList)
// Exit codes: 0 ok, 2 bad arguments or parameters, 3 bad interchange, 4 render failure (in a
// job list: of one or more jobs, each named by its status line).
#include <embree3/rtcore.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>

#include "exr_output.h"
#include "frame_loop.h"
#include "job_cli.h"
#include "passes.h"
#include "scene_io.h"
#include "source_digest.h"

using namespace vr;

int main(int argc, char** argv) {
  const std::string version =
      std::string(VISREUSE_EMBREE_VERSION) + "+src." + sourceDigest() + " (Embree " + RTC_VERSION_STRING + ")";
  int threads = 0;
  JobProgram program;
  program.name = "visreuse-embree";
  program.usage = "usage: visreuse-embree --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]"
                  " [--set key=value]... [--threads N] [--raw-ray-baseline]\n";
  program.extraFlag = [&](const std::string& flag, const std::function<std::string()>& value) {
    if (flag == "--version") {
      std::cout << version << "\n";
      std::exit(0);
    }
    if (flag != "--threads") return false;
    std::string v = value();
    try {
      threads = std::stoi(v);
    } catch (const std::logic_error&) {
      threads = 0;
    }
    if (threads < 1) program.fail("--threads " + v + ": expected an integer >= 1");
    return true;
  };
  JobArgs args = parseJobArgs(argc, argv, program);
  if (threads > 0) omp_set_num_threads(threads);
  // Warm-up is not a frame: the process's first job renders its first kWarmupFrames frames once,
  // discarded, before its timed ones (the thread pool's start and first-touch pages made a list's
  // first job's steady frames ~3x its others', issue 28); render.json `warmup` records the cost.
  constexpr int kWarmupFrames = 2;
  bool warmed = false;
  // A reference's time is compared with nothing, and its frames cost the most: it is not warmed.
  auto warmUp = [&](const JobArgs& job, const SceneData& scene, const RenderSettings& settings) {
    RenderSettings throwaway = settings;
    throwaway.frames = warmed || job.method == "reference" ? 0 : std::min(settings.frames, kWarmupFrames);
    const auto t0 = std::chrono::steady_clock::now();
    if (throwaway.frames > 0) renderSequence(scene, throwaway, [](int, const FrameImage&, const FrameStats&) {});
    warmed = warmed || throwaway.frames > 0;
    const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return json{{"wall_ms", wall}, {"frames", throwaway.frames},
                {"what", throwaway.frames ? "the process's first frames (thread pool, first-touch memory), rendered once"
                         : job.method == "reference" ? "none: a reference is not warmed"
                                                     : "the process's first frames: done by an earlier job"}};
  };
  // One job: its frames as EXRs and its render.json in its out folder; throws on a failure.
  auto renderJob = [&](const JobArgs& job, const SceneData& scene, const RenderSettings& settings) {
    json warmup = warmUp(job, scene, settings);
    json record = startRecord("embree", version, job, scene, settings.params, settings.frames);
    record["threads"] = omp_get_max_threads();
    record["passes_loops"] = scalarPasses() ? "scalar" : "batched";   // VISREUSE_EMBREE_SCALAR_PASSES
    renderSequence(scene, settings, [&](int f, const FrameImage& img, const FrameStats& stats) {
      const std::string name = frameName(f);
      writeFrameExr(job.out + "/" + name, img, frameAttributes("embree", job, f));
      json t = frameTiming(f, stats.ms, stats.rays, img.width, img.height, stats.lightPathRays);
      if (stats.rawRayMs >= 0) t["raw_ray_ms"] = stats.rawRayMs;
      t["cpu_ms"] = cpuTimings(stats);
      record["frame_files"].push_back(name);
      record["timings"].push_back(t);
    });
    // `ms`: what the warm-up took out of the timed frames: its wall less the same frames' totals.
    double same = 0;
    for (const json& t : record["timings"])
      if (t["frame"].get<int>() < warmup["frames"].get<int>()) same += t["ms"]["total"].get<double>();
    warmup["ms"] = warmup["frames"].get<int>() > 0 ? std::max(0.0, warmup["wall_ms"].get<double>() - same) : 0.0;
    record["warmup"] = warmup;
    std::ofstream file(job.out + "/render.json");
    file << record.dump(1) << "\n";
    file.close();
    if (!file) throw std::runtime_error("cannot write " + job.out + "/render.json");
  };
  if (!args.jobs.empty()) return runJobList(args, program, renderJob);

  RenderSettings settings;
  SceneData scene;
  if (int code = loadJob(args, program, scene, settings)) return code;
  try {
    renderJob(args, scene, settings);
  } catch (const std::exception& e) {
    std::cerr << program.name << ": render failed: " << e.what() << "\n";
    return 4;
  }
  return 0;
}
