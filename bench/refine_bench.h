// `calica bench refine`: the cost of geometric refinement (calica/refine/refine.h)
// on a rendered window. A `calica sim` sequence of the scene is written to a
// scratch folder; its frames are turned into RefineFrames (timed per frame:
// Canny, sub-pixel distance field, Lidar edge points) and one window theta is
// refined from the first frame's truth moved by a fixed deviation (timed per
// window: global start + local solves + covariance), each `repetitions` times.
#pragma once

#include <string>

namespace calica {

struct RefineBenchOptions {
  std::string scene = "city";
  int window = 10;
  int repetitions = 5;
  int threads = 1;
  std::string scratch_dir;  // the sequence is written here and removed afterwards
};

// Returns the report (medians in ms, the solution's errors); throws
// ConfigError for bad options.
std::string RunRefineBench(const RefineBenchOptions& options);

}  // namespace calica
