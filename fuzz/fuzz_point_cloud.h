// The body of the three point-cloud targets: ReadPointCloud on a file with
// the extension that selects the reader (.bin, .pcd, .ply).
#pragma once

#include <cmath>

#include "core/point_cloud_io.h"
#include "fuzz/fuzz_input.h"

namespace calica::fuzz {

inline void FuzzPointCloud(const uint8_t* data, size_t size, const char* file_name) {
  const std::string path = WriteInput(data, size, file_name);
  Expect([&] {
    for (const LidarPoint& p : ReadPointCloud(path))  // documented: no NaN/Inf from a file
      CALICA_CHECK(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.reflectance));
  });
}

}  // namespace calica::fuzz
