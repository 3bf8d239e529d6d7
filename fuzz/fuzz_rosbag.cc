// ROS 1 bags (rosbag_storage, then calica's message decoding): ExtractBag
// and BagInfo, as `calica calibrate --data X.bag` and `calica info X.bag`.
#include <filesystem>

#include "core/dataset.h"
#include "fuzz/fuzz_input.h"
#include "interop/rosbag_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "input.bag");
  fuzz::Expect([&] { BagInfo(path); });
  const std::string out = fuzz::InputDir() + "/extracted";
  std::error_code ec;
  std::filesystem::remove_all(out, ec);
  fuzz::Expect([&] {
    const int frames = ExtractBag(path, BagReadOptions(), out);
    // Documented: what it extracted is a sequence OpenDataset reads, one frame per pair.
    CALICA_CHECK(frames > 0);
    CALICA_CHECK(OpenDataset(out).frames.size() == static_cast<size_t>(frames));
  });
  return 0;
}
