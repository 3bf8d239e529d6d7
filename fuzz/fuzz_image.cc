// Camera images as a sequence is read: ReadPngSize (core/dataset.cc lists a
// KITTI split by the IHDR size), then ReadImage with that expected size
// (calica/net/data.cc); when the header is unreadable, ReadImage without one
// (`calica info`). cv::imread sniffs the format, so any codec OpenCV was
// built with is reachable.
#include <optional>

#include "core/image_io.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "0000000000.png");
  std::optional<cv::Size> expected;
  fuzz::Expect([&] { expected = ReadPngSize(path); });
  fuzz::Expect([&] {
    const cv::Mat image = ReadImage(path, expected);
    CALICA_CHECK(!image.empty() && (!expected || image.size() == *expected));
  });
  return 0;
}
