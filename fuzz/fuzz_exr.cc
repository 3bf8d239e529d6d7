// EXR (depth_02/data/*.exr, through OpenEXR): ReadExr of all channels as
// `calica info` reads it.
#include "core/image_io.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "0000000000.exr");
  fuzz::Expect([&] {
    const ExrImage exr = ReadExr(path);
    for (const auto& [name, mat] : exr.channels)  // documented: CV_32FC1 of width x height
      CALICA_CHECK(mat.type() == CV_32FC1 && mat.cols == exr.width && mat.rows == exr.height);
  });
  return 0;
}
