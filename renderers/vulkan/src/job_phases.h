// Where a job's time goes outside its frame timings (render.json `job_ms`): the host's wall and
// CPU milliseconds of each set-up and output step (buffers, pipelines, descriptor sets, the EXR
// writes, ...), summed over the job. CPU is the process's (all threads): on a CPU device the
// driver's own work for a step runs on them too.
#pragma once
#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace vr {

class JobPhases {
 public:
  // Starts timing a step; the next start() or stop() ends it. Steps of one name add up.
  void start(const std::string& name);
  void stop();
  // {"wall": {step: ms, ...}, "cpu": {step: ms, ...}} in the order first started.
  nlohmann::json record() const;

 private:
  struct Step {
    std::string name;
    double wallMs = 0, cpuMs = 0;
  };
  std::vector<Step> steps_;
  int open_ = -1;
  std::chrono::steady_clock::time_point wall0_;
  double cpu0_ = 0;
};

// Times one step for the life of a scope.
class PhaseScope {
 public:
  PhaseScope(JobPhases* phases, const std::string& name) : phases_(phases) {
    if (phases_) phases_->start(name);
  }
  ~PhaseScope() {
    if (phases_) phases_->stop();
  }
  PhaseScope(const PhaseScope&) = delete;
  PhaseScope& operator=(const PhaseScope&) = delete;

 private:
  JobPhases* phases_;
};

}  // namespace vr
