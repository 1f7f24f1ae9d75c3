// visreuse-vulkan: renders one job of the interchange on a Vulkan device (compute shaders), or a
// list of jobs of one scene on one device (`--scene DIR --jobs FILE`, job_cli.h: runJobList).
//   visreuse-vulkan --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]
//                   [--set key=value]... [--device INDEX|NAME] [--traversal auto|bvh-compute|ray-query]
//                   [--validate] [--raw-ray-baseline]
//   visreuse-vulkan --list-devices | --version | --selected [--device D] [--traversal T]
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
#include "job_cli.h"
#include "scene_io.h"
#include "source_digest.h"
#include "vk_context.h"

using namespace vr;

namespace {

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
                << ", ray query " << (d.rayQuery ? "yes" : "no (lacks " + d.rayQueryMissing + ")") << ")\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: " << e.what() << "\n";
    return 4;
  }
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

// --selected: the device and traversal a render with these flags would use, in one line (the
// plugin adds it to the backend version, so results from other devices are other jobs).
int printSelected(const std::string& device, Traversal traversal) {
  try {
    VulkanContext vk(device, false, traversal);
    std::cout << vk.info.name << "; " << vk.info.driverName << " " << vk.info.driverInfo << "; "
              << traversalName(vk.traversal) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: " << e.what() << "\n";
    return 4;
  }
}

void deviceRecord(const VulkanContext& vk, json& record) {
  record["traversal"] = traversalName(vk.traversal);
  record["device"] = vk.info.name;
  record["device_type"] = vk.info.type;
  record["device_index"] = vk.info.index;
  record["vulkan_api"] = vk.info.apiVersion;
  record["driver"] = {{"name", vk.info.driverName}, {"info", vk.info.driverInfo},
                      {"version", driverVersion(vk.info)}};
  record["ray_query_available"] = vk.info.rayQuery;
  if (!vk.info.rayQuery) record["ray_query_missing"] = vk.info.rayQueryMissing;
  record["threads"] = 1;
}

// A CPU device's per-pass CPU ms (timings[].cpu_ms), with their total and the raw rays' (as Embree's).
json cpuTimings(const GpuFrameStats& stats) {
  json cpu = json::object();
  double total = 0;
  for (auto& p : stats.cpuMs) {
    cpu[p.first] = p.second;
    total += p.second;
  }
  cpu["total"] = total;
  if (stats.rawRayCpuMs >= 0) cpu["raw_rays"] = stats.rawRayCpuMs;
  return cpu;
}

void validationRecord(const VulkanContext& vk, json& record) {
  const ValidationCounts& v = vk.validation;
  record["validation"] = {{"enabled", v.enabled}, {"errors", v.errors}, {"warnings", v.warnings},
                          {"messages", v.firstErrors}};
}

void writeRecord(const JobArgs& job, const json& record) {
  std::ofstream file(job.out + "/render.json");
  file << record.dump(1) << "\n";
  file.close();
  if (!file) throw std::runtime_error("cannot write " + job.out + "/render.json");
}

// Warm-up is not a frame: the pipelines (the driver's shader compilation: lavapipe's LLVM) are
// made before the frames, once a process for each pass and switches; their wall time is it (0
// where every pipeline came from the cache: the look-ups are no warm-up).
void warmupRecord(json& record, int made) {
  const json& wall = record["job_ms"]["wall"];
  const bool paid = made > 0 && wall.contains("pipelines");
  record["warmup"] = {{"ms", paid ? wall["pipelines"].get<double>() : 0.0},
                      {"pipelines_made", made},
                      {"what", "compute pipeline creation (shader compilation) before the frames"}};
}

}  // namespace

int main(int argc, char** argv) {
  const std::string version =
      std::string(VISREUSE_VULKAN_VERSION) + "+src." + sourceDigest() + " (Vulkan compute; bvh-compute, ray-query)";
  std::string device;
  bool validate = false, selected = false;
  Traversal traversal = Traversal::Auto;
  JobProgram program;
  program.name = "visreuse-vulkan";
  // Instance tables become copies on load (recorded by the plugin; the same image); the ray-query
  // traversal still builds one bottom level per prototype (MeshData::prototype).
  program.instancesAsCopies = true;
  program.usage = "usage: visreuse-vulkan --scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S]"
                  " [--set key=value]... [--device INDEX|NAME] [--traversal auto|bvh-compute|ray-query]"
                  " [--validate] [--raw-ray-baseline]\n"
                  "       visreuse-vulkan --list-devices | --version | --selected [--device D] [--traversal T]\n";
  program.extraFlag = [&](const std::string& flag, const std::function<std::string()>& value) {
    if (flag == "--version") {
      std::cout << version << "\n";
      std::exit(0);
    }
    if (flag == "--list-devices") std::exit(listDevices());
    if (flag == "--device") device = value();
    else if (flag == "--traversal") {
      std::string t = value();
      if (!parseTraversal(t, traversal)) {
        std::cerr << "visreuse-vulkan: --traversal " << t << ": expected auto, bvh-compute or ray-query\n";
        std::exit(2);
      }
    } else if (flag == "--selected") selected = true;
    else if (flag == "--validate") validate = true;
    else if (flag == "--threads") value();   // the Embree flag, accepted and meaningless here
    else return false;
    return true;
  };
  program.noJob = [&] { return selected; };   // --selected: only --device and --traversal matter
  JobArgs args = parseJobArgs(argc, argv, program);
  if (selected) return printSelected(device, traversal);

  // The device and its pipelines are made once and shared by every job of a list (lavapipe's
  // start-up and pipeline creation are paid once); the pipelines go before the device.
  std::unique_ptr<VulkanContext> vk;
  std::unique_ptr<PipelineCache> pipelines;
  // One job's frames and its record on the device vk (made by the caller); phases: the job's
  // steps outside its frames, so far.
  auto renderFrames = [&](const JobArgs& job, const SceneData& scene, const RenderSettings& settings, json& record,
                          JobPhases& phases) {
    record = startRecord("vulkan", version, job, scene, settings.params, settings.frames);
    record["traversal_requested"] = traversalName(traversal);
    deviceRecord(*vk, record);
    const int madeBefore = pipelines->made(), reusedBefore = pipelines->reused();
    renderSequenceGpu(*vk, *pipelines, scene, settings, [&](int f, const FrameImage& img, const GpuFrameStats& stats) {
      const std::string name = frameName(f);
      PhaseScope exr(&phases, "exr");
      writeFrameExr(job.out + "/" + name, img, frameAttributes("vulkan", job, f));
      json t = frameTiming(f, stats.ms, stats.rays, img.width, img.height, stats.lightPathRays);
      t["gpu_timestamps"] = stats.gpuTimestamps;
      if (stats.rawRayMs >= 0) t["raw_ray_ms"] = stats.rawRayMs;
      if (!stats.cpuMs.empty()) t["cpu_ms"] = cpuTimings(stats);
      record["frame_files"].push_back(name);
      record["timings"].push_back(t);
    }, &phases);
    record["job_ms"] = phases.record();
    record["pipelines"] = {{"made", pipelines->made() - madeBefore}, {"reused", pipelines->reused() - reusedBefore}};
    warmupRecord(record, pipelines->made() - madeBefore);
  };
  auto renderJob = [&](const JobArgs& job, const SceneData& scene, const RenderSettings& settings) {
    JobPhases phases;
    if (!pipelines) {
      PhaseScope t(&phases, "device");   // the list's first job makes the device
      if (!vk) vk = std::make_unique<VulkanContext>(device, validate, traversal);
      pipelines = std::make_unique<PipelineCache>(*vk);
    }
    const uint64_t errorsBefore = vk->validation.errors;
    json record;
    renderFrames(job, scene, settings, record, phases);
    validationRecord(*vk, record);   // the list's running counts: the device outlives the job
    if (vk->validation.errors > errorsBefore)
      throw std::runtime_error(std::to_string(vk->validation.errors - errorsBefore) + " validation errors");
    writeRecord(job, record);
  };
  if (!args.jobs.empty()) return runJobList(args, program, renderJob);

  RenderSettings settings;
  SceneData scene;
  if (int code = loadJob(args, program, scene, settings)) return code;
  int code = 0;
  json record;
  try {
    // The single job's render.json is written after the teardown, whose messages count too.
    JobPhases phases;
    phases.start("device");
    vk = std::make_unique<VulkanContext>(device, validate, traversal);
    pipelines = std::make_unique<PipelineCache>(*vk);
    phases.stop();
    renderFrames(args, scene, settings, record, phases);
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan: render failed: " << e.what() << "\n";
    code = 4;
  }
  pipelines.reset();
  if (vk) {
    vk->releaseDevice();   // messages of the teardown count too
    validationRecord(*vk, record);
  }
  if (code == 0) {
    try {
      writeRecord(args, record);
    } catch (const std::exception& e) {
      std::cerr << "visreuse-vulkan: " << e.what() << "\n";
      return 4;
    }
    if (record["validation"]["errors"].get<uint64_t>() > 0) {
      std::cerr << "visreuse-vulkan: " << record["validation"]["errors"] << " validation errors\n";
      code = 4;
    }
  }
  return code;
}
