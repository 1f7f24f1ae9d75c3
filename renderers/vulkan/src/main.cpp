// visreuse-vulkan: renders one job of the interchange on a Vulkan device (compute shaders).
//   visreuse-vulkan --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]
//                   [--set key=value]... [--device INDEX|NAME] [--validate] [--raw-ray-baseline]
//   visreuse-vulkan --list-devices | --version
// Exit codes: 0 ok, 2 bad arguments or parameters, 3 bad interchange, 4 render failure
// (no device, Vulkan error, unsupported scene feature, validation errors).
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "exr_output.h"
#include "gpu_frame_loop.h"
#include "scene_io.h"
#include "vk_context.h"

using namespace vr;
using json = nlohmann::json;

namespace {

const char* kTraversal = "bvh-compute";

struct Args {
  std::string scene, method, out, device;
  int frames = -1, spp = 256;
  long long seed = 0;
  bool rawRayBaseline = false, validate = false;
  std::vector<std::pair<std::string, std::string>> sets;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "visreuse-vulkan: " << why << "\n"
            << "usage: visreuse-vulkan --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]"
               " [--set key=value]... [--device INDEX|NAME] [--validate] [--raw-ray-baseline]\n"
               "       visreuse-vulkan --list-devices | --version\n";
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

int listDevices() {
  try {
    auto devices = VulkanContext::listDevices();
    if (devices.empty()) {
      std::cerr << "visreuse-vulkan: no Vulkan device\n";
      return 4;
    }
    for (auto& d : devices)
      std::cout << d.index << ": " << d.name << " (" << d.type << ", Vulkan " << d.apiVersion << ", driver "
                << d.driverName << " " << d.driverInfo << ", compute " << (d.compute ? "yes" : "no")
                << ", ray query " << (d.rayQuery ? "yes" : "no") << ")\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: " << e.what() << "\n";
    return 4;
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
      std::cout << VISREUSE_VULKAN_VERSION << " (Vulkan compute, " << kTraversal << ")\n";
      std::exit(0);
    } else if (k == "--list-devices") std::exit(listDevices());
    else if (k == "--scene") a.scene = value();
    else if (k == "--method") a.method = value();
    else if (k == "--out") a.out = value();
    else if (k == "--frames") a.frames = positive(k, value(), 1);
    else if (k == "--spp") a.spp = positive(k, value(), 1);
    else if (k == "--seed") a.seed = positive(k, value(), 0);
    else if (k == "--device") a.device = value();
    else if (k == "--validate") a.validate = true;
    else if (k == "--raw-ray-baseline") a.rawRayBaseline = true;
    else if (k == "--threads") value();   // the Embree flag, accepted and meaningless here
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

std::string driverVersion(const DeviceInfo& d) {
  // NVIDIA packs 10.8.8.6 bits; everyone else (Mesa included) uses VK_MAKE_VERSION.
  uint32_t v = d.driverVersion;
  char buf[64];
  if (d.vendorId == 0x10DE)
    std::snprintf(buf, sizeof buf, "%u.%u.%u.%u", v >> 22, (v >> 14) & 0xff, (v >> 6) & 0xff, v & 0x3f);
  else
    std::snprintf(buf, sizeof buf, "%u.%u.%u", VK_API_VERSION_MAJOR(v), VK_API_VERSION_MINOR(v), VK_API_VERSION_PATCH(v));
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  Args args = parse(argc, argv);
  GpuRenderSettings settings;
  if (!parseMethod(args.method, settings.params.method)) usage("unknown method '" + args.method + "'");
  configureMethod(settings.params);
  for (auto& kv : args.sets) {
    try {
      applySetting(settings.params, kv.first, kv.second);
    } catch (const std::invalid_argument& e) {
      usage(e.what());
    }
  }

  SceneData scene;
  try {
    scene = readScene(args.scene);
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: " << e.what() << "\n";
    return 3;
  }
  {
    std::error_code ec;
    std::filesystem::create_directories(args.out, ec);   // as the plugin does; a failure shows at the first write
  }
  settings.seed = uint32_t(args.seed);
  settings.frames = args.frames > 0 ? args.frames : scene.frames;
  settings.spp = args.spp;

  json record;
  record["backend"] = "vulkan";
  record["backend_version"] = std::string(VISREUSE_VULKAN_VERSION) + " (Vulkan compute, " + kTraversal + ")";
  record["method"] = args.method;
  record["seed"] = args.seed;
  record["spp"] = settings.params.method == Method::Reference ? settings.spp : 1;
  record["frames"] = settings.frames;
  record["resolution"] = {scene.width, scene.height};
  record["scene_hash"] = scene.sceneHash;
  record["traversal"] = kTraversal;
  json sets = json::object();
  for (auto& kv : args.sets) sets[kv.first] = kv.second;
  record["set"] = sets;
  record["frame_files"] = json::array();
  record["timings"] = json::array();
  if (args.rawRayBaseline)
    record["raw_ray_baseline"] = "not implemented in the Vulkan backend (no raw_ray_ms in timings)";

  const std::vector<std::pair<std::string, std::string>> attributes = {
      {"visreuse:backend", "vulkan"}, {"visreuse:method", args.method},
      {"visreuse:seed", std::to_string(args.seed)}, {"visreuse:params", sets.dump()}};
  int code = 0;
  std::unique_ptr<VulkanContext> vk;
  try {
    vk = std::make_unique<VulkanContext>(args.device, args.validate);
    record["device"] = vk->info.name;
    record["device_type"] = vk->info.type;
    record["device_index"] = vk->info.index;
    record["vulkan_api"] = vk->info.apiVersion;
    record["driver"] = {{"name", vk->info.driverName}, {"info", vk->info.driverInfo},
                        {"version", driverVersion(vk->info)}};
    record["ray_query_available"] = vk->info.rayQuery;
    record["threads"] = 1;
    renderSequenceGpu(*vk, scene, settings, [&](int f, const FrameImage& img, const GpuFrameStats& stats) {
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
      t["gpu_timestamps"] = stats.gpuTimestamps;
      t["rays"] = rays;
      t["shadow_rays"] = stats.totalShadowRays();
      t["rays_per_pixel"] = double(stats.totalShadowRays()) / (double(img.width) * img.height);
      t["light_path_rays"] = stats.lightPathRays;
      record["frame_files"].push_back(name);
      record["timings"].push_back(t);
    });
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: render failed: " << e.what() << "\n";
    code = 4;
  }
  if (vk) {
    vk->releaseDevice();   // messages of the teardown count too
    const ValidationCounts& v = vk->validation;
    record["validation"] = {{"enabled", v.enabled}, {"errors", v.errors}, {"warnings", v.warnings},
                            {"messages", v.firstErrors}};
  }
  if (code == 0) {
    std::ofstream(args.out + "/render.json") << record.dump(1) << "\n";
    if (record.contains("validation") && record["validation"]["errors"].get<uint64_t>() > 0) {
      std::cerr << "visreuse-vulkan: " << record["validation"]["errors"] << " validation errors\n";
      code = 4;
    }
  }
  return code;
}
