// KITTI Velodyne .bin: ReadPointCloud -> ReadVelodyneBin, and the size-only
// VelodyneBinPointCount (`calica info`).
#include "fuzz/fuzz_point_cloud.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  calica::fuzz::FuzzPointCloud(data, size, "0000000000.bin");
  calica::fuzz::Expect([&] {
    CALICA_CHECK(calica::VelodyneBinPointCount(calica::fuzz::InputDir() + "/0000000000.bin") * 16 == size);
  });
  return 0;
}
