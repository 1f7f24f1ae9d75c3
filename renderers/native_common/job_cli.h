// What every native backend binary shares around its renderer: the job's command line
// (`--scene DIR --method ID --out DIR [--frames N] [--spp N] [--seed S] [--set k=v]...
// [--raw-ray-baseline]`, exit code 2 on a bad one), the job list (`--scene DIR --jobs FILE`:
// many jobs of one scene in one process), the method parameters it selects, and the
// render.json record with its per-frame timings and the EXR header attributes.
#pragma once
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "restir_params.h"
#include "scene_io.h"

namespace vr {

struct JobArgs {
  std::string scene, method, out;
  std::string jobs;    // --jobs FILE: a job list instead of --method/--out (see runJobList)
  std::string id;      // a listed job's id, echoed in its status line
  int frames = -1, spp = 256;
  long long seed = 0;
  bool rawRayBaseline = false;
  // --paced (with --jobs): after each job's status line, wait for a line on stdin before the next
  // job ("next"; end of input stops the list), so the caller can record a finished job while
  // nothing renders beside it and times the frames of the next on idle cores.
  bool paced = false;
  // --serve (with --paced): after the list, a status line with id "" and status "listed", then
  // the next list as one line on stdin, {"scene": DIR, "jobs": FILE}; end of input ends the
  // process. What a backend keeps across jobs (Vulkan: its device and pipelines) then serves
  // every list of a batch worker, not one.
  bool serve = false;
  std::vector<std::pair<std::string, std::string>> sets;
};

struct JobProgram {
  std::string name;    // e.g. "visreuse-embree", the prefix of every message
  std::string usage;   // the usage text printed after an argument error
  // A backend's own flags: return true when `flag` is one; `value()` takes its argument.
  std::function<bool(const std::string& flag, const std::function<std::string()>& value)> extraFlag;
  // True (asked after every flag is read) when the command names no job, e.g. a query of the
  // device: then --scene, --method and --out are not required.
  std::function<bool()> noJob;
  // The backend does not instance: the scene's instance tables are expanded to copies on load.
  bool instancesAsCopies = false;
  [[noreturn]] void fail(const std::string& why) const;   // message + usage, exit 2
};

JobArgs parseJobArgs(int argc, char** argv, const JobProgram& program);
// The method and --set parameters (docs/spec.md's switches applied); exits 2 on a bad one.
RestirParams jobParams(const JobArgs& args, const JobProgram& program);

using json = nlohmann::json;
using Attributes = std::vector<std::pair<std::string, std::string>>;

// render.json's common part; the backend adds its own keys (device, threads, ...).
// What a render of the job needs besides the scene: the same for every native backend.
struct RenderSettings {
  RestirParams params;
  uint32_t seed = 0;
  int frames = 1;
  int spp = 256;                 // reference only
  bool rawRayBaseline = false;   // also time the frame's shadow rays traced bare
};

// Checks the parameters (exit 2 on a bad one), reads the job's scene (the interchange), creates
// --out and fills the settings from the arguments (frames: the scene's range unless --frames).
// Returns 0, or 3 (bad interchange) with the reason printed.
int loadJob(const JobArgs& args, const JobProgram& program, SceneData& scene, RenderSettings& settings);

// The job list mode: FILE is a JSON array of {"id", "method", "out", "seed", "spp", "frames",
// "params": {key: value}, "raw_ray_baseline"} (all but method and out optional; frames null or
// absent: the scene's range). The scene is read once; each job is checked and rendered by
// `render` (which throws on failure) into its own out folder. Around each job one line goes to
// stdout, flushed: `visreuse-job {"id": ID, "status": "started"}`, then `... "status": "ok"}` or
// `... "status": "failed", "reason": TEXT}`, so a caller can tell which job a crash hit. A failed
// job does not stop the others. Returns 0 (all ok), 4 (some failed), 3 (bad interchange) or 2
// (unreadable job list).
using JobRender = std::function<void(const JobArgs& job, const SceneData& scene, const RenderSettings& settings)>;
int runJobList(const JobArgs& common, const JobProgram& program, const JobRender& render);

// Creates --out (and its parents), as the Python plugin does; a failure shows at the first write.
void createOutputFolder(const JobArgs& args);

json startRecord(const std::string& backend, const std::string& version, const JobArgs& args,
                 const SceneData& scene, const RestirParams& params, int frames);
Attributes frameAttributes(const std::string& backend, const JobArgs& args, int frame);
std::string frameName(int frame);
// One timings[] entry; ms and rays in pass order.
json frameTiming(int frame, const std::vector<std::pair<std::string, double>>& ms,
                 const std::vector<std::pair<std::string, uint64_t>>& rays, int width, int height,
                 uint64_t lightPathRays);

}  // namespace vr
