// KITTI object calib/NNNNNN.txt: KittiCalibFile::Read, then theta for both
// colour cameras as core/dataset.cc and `calica info` derive it.
#include "core/kitti_io.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "000000.txt");
  fuzz::Expect([&] {
    const KittiCalibFile file = KittiCalibFile::Read(path);
    for (const std::string& key : file.Keys()) CALICA_CHECK(file.Has(key));
    for (const char* camera : {"02", "03"})
      fuzz::Expect([&] { ThetaFromKittiObject(file, camera, 1242, 375).Validate(); });
    fuzz::Expect([&] { ThetaFromKittiObject(file, "02", 0, 0); });  // `calica info` without an image
  });
  return 0;
}
