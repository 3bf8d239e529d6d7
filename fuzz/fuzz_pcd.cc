// PCD : ReadPointCloud -> ReadPcd.
#include "fuzz/fuzz_point_cloud.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  calica::fuzz::FuzzPointCloud(data, size, "cloud.pcd");
  return 0;
}
