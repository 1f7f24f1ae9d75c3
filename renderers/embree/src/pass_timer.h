// Wall-clock time of a pass, appended to the frame's stats when it goes out of scope, and the
// CPU time all the process's threads spent in it (what a shared machine's load does not inflate).
#pragma once
#include <time.h>

#include <chrono>
#include <string>

#include "frame_loop.h"

namespace vr {

class PassTimer {
 public:
  PassTimer(FrameStats& stats, std::string name)
      : stats_(stats), name_(std::move(name)), start_(Clock::now()), cpuStart_(processCpuMs()) {}
  ~PassTimer() {
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
    stats_.ms.emplace_back(name_, ms);
    stats_.cpuMs.emplace_back(name_, processCpuMs() - cpuStart_);
  }
  static double processCpuMs() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
  }

 private:
  using Clock = std::chrono::steady_clock;
  FrameStats& stats_;
  std::string name_;
  Clock::time_point start_;
  double cpuStart_;
};

}  // namespace vr
