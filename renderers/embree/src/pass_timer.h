// Wall-clock time of a pass, appended to the frame's stats when it goes out of scope.
#pragma once
#include <chrono>
#include <string>

#include "frame_loop.h"

namespace vr {

class PassTimer {
 public:
  PassTimer(FrameStats& stats, std::string name) : stats_(stats), name_(std::move(name)), start_(Clock::now()) {}
  ~PassTimer() {
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
    stats_.ms.emplace_back(name_, ms);
  }

 private:
  using Clock = std::chrono::steady_clock;
  FrameStats& stats_;
  std::string name_;
  Clock::time_point start_;
};

}  // namespace vr
