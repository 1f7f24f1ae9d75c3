#include "job_cli.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>

namespace vr {
namespace {

int integerFlag(const JobProgram& program, const std::string& flag, const std::string& v, int lo) {
  try {
    size_t used = 0;
    long long x = std::stoll(v, &used);
    if (used != v.size() || x < lo || x > (1 << 30)) throw std::invalid_argument(v);
    return int(x);
  } catch (const std::logic_error&) {
    program.fail(flag + " " + v + ": expected an integer >= " + std::to_string(lo));
  }
}

}  // namespace

void JobProgram::fail(const std::string& why) const {
  std::cerr << name << ": " << why << "\n" << usage;
  std::exit(2);
}

JobArgs parseJobArgs(int argc, char** argv, const JobProgram& program) {
  JobArgs a;
  for (int i = 1; i < argc; ++i) {
    std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) program.fail(k + " needs a value");
      return argv[++i];
    };
    if (k == "--scene") a.scene = value();
    else if (k == "--method") a.method = value();
    else if (k == "--out") a.out = value();
    else if (k == "--frames") a.frames = integerFlag(program, k, value(), 1);
    else if (k == "--spp") a.spp = integerFlag(program, k, value(), 1);
    else if (k == "--seed") a.seed = integerFlag(program, k, value(), 0);
    else if (k == "--raw-ray-baseline") a.rawRayBaseline = true;
    else if (k == "--set") {
      std::string kv = value();
      auto eq = kv.find('=');
      if (eq == std::string::npos) program.fail("--set " + kv + ": expected key=value");
      a.sets.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    } else if (!(program.extraFlag && program.extraFlag(k, value))) {
      program.fail("unknown argument " + k);
    }
  }
  if (program.noJob && program.noJob()) return a;
  if (a.scene.empty() || a.method.empty() || a.out.empty()) program.fail("--scene, --method and --out are required");
  return a;
}

RestirParams jobParams(const JobArgs& args, const JobProgram& program) {
  RestirParams p;
  if (!configureMethod(args.method, p)) program.fail("unknown method '" + args.method + "'");
  for (auto& kv : args.sets) {
    try {
      applySetting(p, kv.first, kv.second);
    } catch (const std::invalid_argument& e) {
      program.fail(e.what());
    }
  }
  return p;
}

static json setsObject(const JobArgs& args) {
  json sets = json::object();
  for (auto& kv : args.sets) sets[kv.first] = kv.second;
  return sets;
}

json startRecord(const std::string& backend, const std::string& version, const JobArgs& args,
                 const SceneData& scene, const RestirParams& params, int frames) {
  json record;
  record["backend"] = backend;
  record["backend_version"] = version;
  record["method"] = args.method;
  record["seed"] = args.seed;
  record["spp"] = params.reference ? args.spp : 1;
  record["frames"] = frames;
  record["resolution"] = {scene.width, scene.height};
  record["scene_hash"] = scene.sceneHash;
  record["set"] = setsObject(args);
  record["resolved"] = describeParams(params);
  record["frame_files"] = json::array();
  record["timings"] = json::array();
  return record;
}

Attributes frameAttributes(const std::string& backend, const JobArgs& args, int frame) {
  return {{"visreuse:backend", backend}, {"visreuse:method", args.method},
          {"visreuse:seed", std::to_string(args.seed)}, {"visreuse:params", setsObject(args).dump()},
          {"visreuse:frame", std::to_string(frame)}};
}

std::string frameName(int frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%04d.exr", frame);
  return buf;
}

json frameTiming(int frame, const std::vector<std::pair<std::string, double>>& ms,
                 const std::vector<std::pair<std::string, uint64_t>>& rays, int width, int height,
                 uint64_t lightPathRays) {
  json t, m = json::object(), r = json::object();
  double total = 0;
  uint64_t shadow = 0;
  for (auto& p : ms) { m[p.first] = p.second; total += p.second; }
  m["total"] = total;
  for (auto& p : rays) { r[p.first] = p.second; shadow += p.second; }
  t["frame"] = frame;
  t["ms"] = m;
  t["rays"] = r;
  t["shadow_rays"] = shadow;
  t["rays_per_pixel"] = double(shadow) / (double(width) * height);
  t["light_path_rays"] = lightPathRays;
  return t;
}

void createOutputFolder(const JobArgs& args) {
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
}

int loadJob(const JobArgs& args, const JobProgram& program, SceneData& scene, RenderSettings& settings) {
  settings.params = jobParams(args, program);   // bad parameters first (exit 2), before any file is read
  try {
    scene = readScene(args.scene);
  } catch (const std::exception& e) {
    std::cerr << program.name << ": " << e.what() << "\n";
    return 3;
  }
  createOutputFolder(args);
  settings.seed = uint32_t(args.seed);
  settings.frames = args.frames > 0 ? args.frames : scene.frames;
  settings.spp = args.spp;
  settings.rawRayBaseline = args.rawRayBaseline;
  return 0;
}

}  // namespace vr
