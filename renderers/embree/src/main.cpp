// visreuse-embree: renders one job of the interchange on Embree.
//   visreuse-embree --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]
//                   [--set key=value]... [--threads N] [--raw-ray-baseline] [--version]
// Exit codes: 0 ok, 2 bad arguments or parameters, 3 bad interchange, 4 render failure.
#include <embree3/rtcore.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "exr_output.h"
#include "frame_loop.h"
#include "scene_io.h"

using namespace vr;
using json = nlohmann::json;

namespace {

struct Args {
  std::string scene, method, out;
  int frames = -1, spp = 256, threads = 0;
  long long seed = 0;
  bool rawRayBaseline = false;
  std::vector<std::pair<std::string, std::string>> sets;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "visreuse-embree: " << why << "\n"
            << "usage: visreuse-embree --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]"
               " [--set key=value]... [--threads N] [--raw-ray-baseline]\n";
  std::exit(2);
}

int positive(const std::string& flag, const std::string& v, int lo) {
  try {
    size_t used = 0;
    long long x = std::stoll(v, &used);
    if (used != v.size() || x < lo || x > (1 << 30)) throw std::invalid_argument(v);
    return int(x);
  } catch (const std::logic_error&) {
    usage(flag + " " + v + ": expected an integer >= " + std::to_string(lo));
  }
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--version") {
      std::cout << VISREUSE_EMBREE_VERSION << " (Embree " << RTC_VERSION_STRING << ")\n";
      std::exit(0);
    } else if (k == "--scene") a.scene = value();
    else if (k == "--method") a.method = value();
    else if (k == "--out") a.out = value();
    else if (k == "--frames") a.frames = positive(k, value(), 1);
    else if (k == "--spp") a.spp = positive(k, value(), 1);
    else if (k == "--seed") a.seed = positive(k, value(), 0);
    else if (k == "--threads") a.threads = positive(k, value(), 1);
    else if (k == "--raw-ray-baseline") a.rawRayBaseline = true;
    else if (k == "--set") {
      std::string kv = value();
      auto eq = kv.find('=');
      if (eq == std::string::npos) usage("--set " + kv + ": expected key=value");
      a.sets.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    } else usage("unknown argument " + k);
  }
  if (a.scene.empty() || a.method.empty() || a.out.empty()) usage("--scene, --method and --out are required");
  return a;
}

std::string frameName(int f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%04d.exr", f);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  Args args = parse(argc, argv);
  RenderSettings settings;
  if (!parseMethod(args.method, settings.params.method)) usage("unknown method '" + args.method + "'");
  configureMethod(settings.params);
  for (auto& kv : args.sets) {
    try {
      applySetting(settings.params, kv.first, kv.second);
    } catch (const std::invalid_argument& e) {
      usage(e.what());
    }
  }
  if (args.threads > 0) omp_set_num_threads(args.threads);

  SceneData scene;
  try {
    scene = readScene(args.scene);
  } catch (const std::exception& e) {
    std::cerr << "visreuse-embree: " << e.what() << "\n";
    return 3;
  }
  settings.seed = uint32_t(args.seed);
  settings.frames = args.frames > 0 ? args.frames : scene.frames;
  settings.spp = args.spp;
  settings.rawRayBaseline = args.rawRayBaseline;

  json record;
  record["backend"] = "embree";
  record["backend_version"] = std::string(VISREUSE_EMBREE_VERSION) + " (Embree " + RTC_VERSION_STRING + ")";
  record["method"] = args.method;
  record["seed"] = args.seed;
  record["spp"] = settings.params.method == Method::Reference ? settings.spp : 1;
  record["frames"] = settings.frames;
  record["resolution"] = {scene.width, scene.height};
  record["scene_hash"] = scene.sceneHash;
  record["threads"] = omp_get_max_threads();
  json sets = json::object();
  for (auto& kv : args.sets) sets[kv.first] = kv.second;
  record["set"] = sets;
  record["frame_files"] = json::array();
  record["timings"] = json::array();

  const std::vector<std::pair<std::string, std::string>> attributes = {
      {"visreuse:backend", "embree"}, {"visreuse:method", args.method},
      {"visreuse:seed", std::to_string(args.seed)}, {"visreuse:params", sets.dump()}};
  try {
    renderSequence(scene, settings, [&](int f, const FrameImage& img, const FrameStats& stats) {
      const std::string name = frameName(f);
      auto attrs = attributes;
      attrs.emplace_back("visreuse:frame", std::to_string(f));
      writeFrameExr(args.out + "/" + name, img, attrs);
      json t;
      t["frame"] = f;
      json ms = json::object(), rays = json::object();
      double total = 0;
      for (auto& p : stats.ms) { ms[p.first] = p.second; total += p.second; }
      ms["total"] = total;
      for (auto& r : stats.rays) rays[r.first] = r.second;
      t["ms"] = ms;
      t["rays"] = rays;
      t["shadow_rays"] = stats.totalShadowRays();
      t["rays_per_pixel"] = double(stats.totalShadowRays()) / (double(img.width) * img.height);
      t["light_path_rays"] = stats.lightPathRays;
      if (stats.rawRayMs >= 0) t["raw_ray_ms"] = stats.rawRayMs;
      record["frame_files"].push_back(name);
      record["timings"].push_back(t);
    });
  } catch (const std::exception& e) {
    std::cerr << "visreuse-embree: render failed: " << e.what() << "\n";
    return 4;
  }
  std::ofstream(args.out + "/render.json") << record.dump(1) << "\n";
  return 0;
}
