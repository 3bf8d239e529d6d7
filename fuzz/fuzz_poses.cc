// poses.txt (KITTI odometry layout): ReadPoses.
#include <Eigen/Geometry>
#include <cmath>

#include "core/kitti_io.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "poses.txt");
  fuzz::Expect([&] {
    for (const Rigid3d& pose : ReadPoses(path)) {
      // Documented: rotations re-orthonormalised, values finite.
      CALICA_CHECK(pose.translation.allFinite());
      CALICA_CHECK(std::abs(pose.rotation.norm() - 1.0) < 1e-9);
    }
  });
  return 0;
}
