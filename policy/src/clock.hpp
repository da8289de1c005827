// Internal: wall-clock timing of the trainer's phases.
#pragma once

#include <chrono>

namespace fmea::policy::internal {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace fmea::policy::internal
