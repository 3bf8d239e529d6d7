// Wall-clock helpers for the timings that calica reports.
#pragma once

#include <chrono>

namespace calica {

// Milliseconds elapsed since t0 on the steady clock.
inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace calica
