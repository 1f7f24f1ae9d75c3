#include "job_cli.h"

#include "instances.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <fstream>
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
    else if (k == "--jobs") a.jobs = value();
    else if (k == "--raw-ray-baseline") a.rawRayBaseline = true;
    else if (k == "--paced") a.paced = true;
    else if (k == "--serve") a.serve = true;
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
  if (!a.jobs.empty()) {
    if (a.scene.empty()) program.fail("--jobs needs --scene");
    if (!a.method.empty() || !a.out.empty()) program.fail("--jobs takes the methods and outputs from its list, not --method/--out");
    return a;
  }
  if (a.scene.empty() || a.method.empty() || a.out.empty()) program.fail("--scene, --method and --out are required");
  return a;
}

namespace {

// The method and its --set parameters; throws std::invalid_argument naming the bad one.
RestirParams checkedParams(const JobArgs& args) {
  RestirParams p;
  if (!configureMethod(args.method, p)) throw std::invalid_argument("unknown method '" + args.method + "'");
  for (auto& kv : args.sets) applySetting(p, kv.first, kv.second);
  return p;
}

std::string settingText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  return v.dump();
}

// One entry of a job list on top of the command line's common flags; throws on a bad entry.
JobArgs listedJob(const json& entry, const JobArgs& common) {
  if (!entry.is_object()) throw std::invalid_argument("a job must be an object");
  JobArgs a = common;
  a.jobs.clear();
  a.id = entry.contains("id") ? settingText(entry["id"]) : "";
  a.method = entry.at("method").get<std::string>();
  a.out = entry.at("out").get<std::string>();
  if (a.out.empty()) throw std::invalid_argument("job " + a.id + ": empty out");
  a.seed = entry.value("seed", 0LL);
  a.spp = entry.value("spp", 256);
  a.frames = entry.contains("frames") && !entry["frames"].is_null() ? entry["frames"].get<int>() : -1;
  if (a.seed < 0 || a.spp < 1 || (a.frames != -1 && a.frames < 1))
    throw std::invalid_argument("job " + a.id + ": seed >= 0, spp >= 1 and frames >= 1 expected");
  a.rawRayBaseline = entry.value("raw_ray_baseline", common.rawRayBaseline);
  a.sets.clear();
  if (entry.contains("params"))
    for (auto& kv : entry["params"].items()) a.sets.emplace_back(kv.key(), settingText(kv.value()));
  return a;
}

void statusLine(const std::string& id, const std::string& status, const std::string& reason = "") {
  json line = {{"id", id}, {"status", status}};
  if (!reason.empty()) line["reason"] = reason;
  std::cout << "visreuse-job " << line.dump() << std::endl;   // endl: flushed, a crash loses nothing
}

// --paced: the caller's go-ahead for the next job; false at the end of its input.
bool nextJobWanted() {
  std::string line;
  return bool(std::getline(std::cin, line));
}

}  // namespace

RestirParams jobParams(const JobArgs& args, const JobProgram& program) {
  try {
    return checkedParams(args);
  } catch (const std::invalid_argument& e) {
    program.fail(e.what());
  }
}

namespace {

int runOneList(const JobArgs& common, const JobProgram& program, const JobRender& render) {
  json list;
  try {
    std::ifstream in(common.jobs);
    if (!in) throw std::runtime_error("cannot open");
    list = json::parse(in);
    if (!list.is_array()) throw std::runtime_error("expected a JSON array of jobs");
  } catch (const std::exception& e) {
    std::cerr << program.name << ": --jobs " << common.jobs << ": " << e.what() << "\n";
    return 2;
  }
  SceneData scene;
  try {
    scene = readScene(common.scene);
    if (program.instancesAsCopies) expandInstances(scene);
  } catch (const std::exception& e) {
    std::cerr << program.name << ": " << e.what() << "\n";
    return 3;
  }
  int failed = 0;
  for (size_t i = 0; i < list.size(); ++i) {
    std::string id = list[i].is_object() && list[i].contains("id") ? settingText(list[i]["id"]) : std::to_string(i);
    statusLine(id, "started");
    try {
      JobArgs job = listedJob(list[i], common);
      RenderSettings settings;
      settings.params = checkedParams(job);
      createOutputFolder(job);
      settings.seed = uint32_t(job.seed);
      settings.frames = job.frames > 0 ? job.frames : scene.frames;
      settings.spp = job.spp;
      settings.rawRayBaseline = job.rawRayBaseline;
      render(job, scene, settings);
      statusLine(id, "ok");
    } catch (const std::exception& e) {
      ++failed;
      statusLine(id, "failed", e.what());
    }
    if (common.paced && i + 1 < list.size() && !nextJobWanted()) break;
  }
  return failed ? 4 : 0;
}

// --serve's next list: false at the end of input or on a line that names none.
bool nextList(const JobProgram& program, JobArgs& common) {
  std::string line;
  if (!std::getline(std::cin, line)) return false;
  try {
    json next = json::parse(line);
    common.scene = next.at("scene").get<std::string>();
    common.jobs = next.at("jobs").get<std::string>();
    return true;
  } catch (const std::exception& e) {
    std::cerr << program.name << ": --serve: expected {\"scene\": DIR, \"jobs\": FILE}, got " << line << " ("
              << e.what() << ")\n";
    return false;
  }
}

}  // namespace

int runJobList(const JobArgs& first, const JobProgram& program, const JobRender& render) {
  JobArgs common = first;
  while (true) {
    const int code = runOneList(common, program, render);
    // An unreadable list or scene ends the process (2, 3): its caller fails the list's jobs.
    if (!(common.serve && common.paced) || code == 2 || code == 3) return code;
    statusLine("", "listed");
    if (!nextList(program, common)) return code;
  }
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
    if (program.instancesAsCopies) expandInstances(scene);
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
