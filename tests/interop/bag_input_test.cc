// Bad ROS 1 bags (label badinput: also run in the ASan/UBSan tree): each
// fault of a driver's bag is an InputError naming the bag and the topic, and
// the bag's words are checked against its size before rosbag or
// roscpp_serialization allocates on them (interop/bag_bounds.h).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "core/error.h"
#include "interop/bag_bounds.h"
#include "interop/rosbag_io.h"
#include "tests/app/bounded_runner.h"
#include "tests/interop/third_party_bag.h"

namespace calica {
namespace {

using testing_util::BagSpec;
using testing_util::WriteThirdPartyBag;

class BagInput : public BoundedRunner {
 protected:
  BagReadOptions Options() const {
    BagReadOptions o;
    o.topics = {"/cam/image", "/velodyne_points", "/cam/info"};
    return o;
  }
  // ExtractBag of a bag written with `spec` throws an InputError with every part.
  void ExpectExtractError(const BagSpec& spec, const BagReadOptions& options, const std::vector<std::string>& parts) const {
    WriteThirdPartyBag(dir_ / "bad.bag", spec);
    ExpectErrorOf(dir_ / "bad.bag", options, parts);
  }
  void ExpectErrorOf(const std::string& bag, const BagReadOptions& options, const std::vector<std::string>& parts) const {
    try {
      ExtractBag(bag, options, dir_ / "out");
      ADD_FAILURE() << "no error for " << bag;
    } catch (const InputError& e) {
      for (const std::string& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  }
};

TEST_F(BagInput, DriverFaultsNameTheTopic) {
  BagReadOptions missing = Options();
  missing.topics.image = "/nope";
  ExpectExtractError(BagSpec(), missing, {"bad.bag", "topic /nope", "no messages", "/cam/image"});
  BagSpec wrong_type;
  wrong_type.cloud_as_string = true;
  ExpectExtractError(wrong_type, Options(), {"topic /velodyne_points", "has type std_msgs/String"});
  BagSpec unsorted;
  unsorted.image_times = {1.0, 1.2, 1.1};
  ExpectExtractError(unsorted, Options(), {"topic /cam/image", "go back at message 2"});
  BagSpec unpaired;
  unpaired.cloud_times = {1.0, 1.2};
  ExpectExtractError(unpaired, Options(), {"topic /cam/image", "no cloud on /velodyne_points", "--pair-tolerance"});
  BagSpec no_tf;
  no_tf.tf = false;
  ExpectExtractError(no_tf, Options(), {"topic /tf_static", "'velodyne' to 'camera_optical'", "--believed"});
  // With --believed the same bag extracts, the believed theta as nominal.
  BagReadOptions believed = Options();
  Calibration theta;
  theta.width = 64, theta.height = 48, theta.f = 50, theta.cx = 32, theta.cy = 24;
  believed.fallback = theta;
  EXPECT_EQ(ExtractBag(dir_ / "bad.bag", believed, dir_ / "ok"), 3);
}

TEST_F(BagInput, LengthsBeyondTheFileAreRefusedBeforeAllocation) {
  WriteThirdPartyBag(dir_ / "ok.bag", BagSpec());
  const std::string good = Slurp(dir_ / "ok.bag");
  auto patched = [&](const std::string& name, size_t at, uint32_t value) {
    std::string bytes = good;
    std::memcpy(&bytes[at], &value, 4);
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
    return dir_ / name;
  };
  // The image's data array: its length 64 * 48 * 3 = 9216, then the pixels (200, 100, 10).
  const uint32_t image_bytes = 64 * 48 * 3;
  std::string prefix(4, '\0');
  std::memcpy(&prefix[0], &image_bytes, 4);
  const size_t image_len_at = good.find(prefix + "\xc8\x64\x0a");
  ASSERT_NE(image_len_at, std::string::npos);
  ExpectErrorOf(patched("image.bag", image_len_at, 0xfffffff0u), Options(),
                {"image.bag", "image data of 4294967280 x 1 bytes runs past"});
  // The chunk's declared uncompressed size (the first "size=" field).
  const size_t size_at = good.find("size=");
  ASSERT_NE(size_at, std::string::npos);
  ExpectErrorOf(patched("chunk.bag", size_at + 5, 0xfffffff0u), Options(), {"chunk.bag", "chunk of 4294967280 bytes"});
  ExpectErrorOf(patched("chunk2.bag", size_at + 5, 1000), Options(), {"chunk2.bag", "uncompressed chunk size differs"});
  // The first record's header length, through the binary: bounded in time and memory.
  ExpectBounded({"info", patched("header.bag", 13, 0x7ffffff0u)}, {"header.bag", "byte 17", "record header of 2147483632 bytes"});
  std::ofstream(dir_ / "junk.bag") << "#ROSBAG V2.0\nnot really";
  ExpectBounded({"info", dir_ / "junk.bag"}, {"junk.bag", "not a ROS 1 bag"});
  std::ofstream(dir_ / "v1.bag") << "#ROSRECORD V1.2\n";
  ExpectBounded({"info", dir_ / "v1.bag"}, {"v1.bag", "bag format 2.0"});
  // fuzz_rosbag's finding (2026-12-24): an index entry whose offset points
  // past its chunk; rosbag read there and crashed (SEGV in readHeaderFromBuffer).
  ExpectBounded({"info", std::string(CALICA_SOURCE_DIR) + "/fuzz/corpus/fuzz_rosbag/finding-index-offset.bag"},
                {"finding-index-offset.bag", "index entry offset 4160696791", "is not a message of connection 2"});
  // The good bag passes the same walk.
  EXPECT_NO_THROW(CheckBagBounds(dir_ / "ok.bag"));
}

}  // namespace
}  // namespace calica
