#include "job_phases.h"

#include "gpu_submit.h"

namespace vr {

void JobPhases::start(const std::string& name) {
  stop();
  size_t i = 0;
  while (i < steps_.size() && steps_[i].name != name) ++i;
  if (i == steps_.size()) steps_.push_back({name});
  open_ = int(i);
  wall0_ = std::chrono::steady_clock::now();
  cpu0_ = processCpuMs();
}

void JobPhases::stop() {
  if (open_ < 0) return;
  steps_[size_t(open_)].wallMs += hostMs(wall0_);
  steps_[size_t(open_)].cpuMs += processCpuMs() - cpu0_;
  open_ = -1;
}

nlohmann::json JobPhases::record() const {
  nlohmann::json wall = nlohmann::json::object(), cpu = nlohmann::json::object();
  for (const Step& s : steps_) {
    wall[s.name] = s.wallMs;
    cpu[s.name] = s.cpuMs;
  }
  return {{"wall", wall}, {"cpu", cpu}};
}

}  // namespace vr
