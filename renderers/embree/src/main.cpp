// visreuse-embree: renders one job of the interchange on Embree.
//   visreuse-embree --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]
//                   [--set key=value]... [--threads N] [--raw-ray-baseline] [--version]
// Exit codes: 0 ok, 2 bad arguments or parameters, 3 bad interchange, 4 render failure.
#include <embree3/rtcore.h>
#include <omp.h>

#include <exception>
#include <fstream>
#include <iostream>
#include <string>

#include "exr_output.h"
#include "frame_loop.h"
#include "job_cli.h"
#include "passes.h"
#include "scene_io.h"

using namespace vr;

int main(int argc, char** argv) {
  const std::string version = std::string(VISREUSE_EMBREE_VERSION) + " (Embree " + RTC_VERSION_STRING + ")";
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
  RenderSettings settings;
  if (threads > 0) omp_set_num_threads(threads);

  SceneData scene;
  if (int code = loadJob(args, program, scene, settings)) return code;

  json record = startRecord("embree", version, args, scene, settings.params, settings.frames);
  record["threads"] = omp_get_max_threads();
  record["passes_loops"] = scalarPasses() ? "scalar" : "batched";   // VISREUSE_EMBREE_SCALAR_PASSES
  try {
    renderSequence(scene, settings, [&](int f, const FrameImage& img, const FrameStats& stats) {
      const std::string name = frameName(f);
      writeFrameExr(args.out + "/" + name, img, frameAttributes("embree", args, f));
      json t = frameTiming(f, stats.ms, stats.rays, img.width, img.height, stats.lightPathRays);
      if (stats.rawRayMs >= 0) t["raw_ray_ms"] = stats.rawRayMs;
      t["cpu_ms"] = cpuTimings(stats);
      record["frame_files"].push_back(name);
      record["timings"].push_back(t);
    });
  } catch (const std::exception& e) {
    std::cerr << program.name << ": render failed: " << e.what() << "\n";
    return 4;
  }
  std::ofstream(args.out + "/render.json") << record.dump(1) << "\n";
  return 0;
}
