// The one bound on thread counts that come from outside (CLI flags such as
// --threads, config keys such as train.threads): at most kThreadsPerCore x
// the cores (std::thread::hardware_concurrency(); 1 when unknown), and never
// less than kMinThreadBound. Beyond it a command exits 2 naming the flag and
// the bound (DESIGN.md "Errors").
#pragma once

#include <algorithm>
#include <string>
#include <thread>

namespace calica {

constexpr int kThreadsPerCore = 4;
constexpr int kMinThreadBound = 4;

// The largest thread count any option accepts on this machine.
inline int MaxThreads() {
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  return std::max(kMinThreadBound, kThreadsPerCore * cores);
}

// "" when `threads` is in [1, MaxThreads()] (or 0 with zero_means_default),
// else one line naming `what` (the flag or key) and the bound.
inline std::string CheckThreadCount(const std::string& what, long long threads, bool zero_means_default = false) {
  const int bound = MaxThreads();
  if (threads == 0 && zero_means_default) return "";
  if (threads >= 1 && threads <= bound) return "";
  return what + ": " + std::to_string(threads) + " threads is outside [" + (zero_means_default ? "0" : "1") + ", " +
         std::to_string(bound) + "] (at most " + std::to_string(kThreadsPerCore) + " x " +
         std::to_string(std::max(1u, std::thread::hardware_concurrency())) + " cores)";
}

}  // namespace calica
