// The bad inputs of the reliability review, each through the binary: exit 2,
// one stderr line naming the file (or flag) and the key, within 2 s of CPU
// time and 500 MB of resident memory (the process's own, from wait4). CPU
// time, not wall time: ctest runs other tests beside these on a shared
// machine; wall time is only bounded loosely (10 s) against a hang. Before
// the bounds, the scene spacing ran 32 s to 7 GB and died in bad_alloc, the
// model size asked libtorch for 384 GB, and the other files were accepted.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/app/bounded_runner.h"

namespace calica {
namespace {

class BoundedInput : public BoundedRunner {
 protected:
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

  // A safetensors file: one F32 tensor of 4 elements, `extra` bytes after it.
  std::string Model(const std::string& name, const std::string& config_yaml, size_t extra) const {
    nlohmann::json header;
    header["w"] = {{"dtype", "F32"}, {"shape", {4}}, {"data_offsets", {0, 16}}};
    header["__metadata__"] = {{"format", "calica-net/1"}, {"config_yaml", config_yaml}};
    const std::string json = header.dump();
    std::string bytes(8, '\0');
    for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((json.size() >> (8 * i)) & 0xff);
    return Write(name, bytes + json + std::string(16 + extra, '\0'));
  }
};

TEST_F(BoundedInput, AbsurdSceneDensity) {
  const std::string scene = Write("dense.yaml", "scene: city\ncity:\n  tree_spacing_m: 1e-9\n");
  ExpectBounded({"sim", "--scene", scene, "--frames", "1", "--out", dir_ / "seq"}, {scene, "city.tree_spacing_m"});
  EXPECT_FALSE(fs::exists(dir_ / "seq"));
}

TEST_F(BoundedInput, KittiCalibrationThatIsNotARotation) {
  const std::string p2 = "P2: 700 0 600 0 0 700 180 0 0 0 1 0\n";
  const std::string zero_tr = Write("zero_tr.txt", p2 + "R0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: 0 0 0 0 0 0 0 0 0 0 0 0\n");
  ExpectBounded({"info", zero_tr}, {zero_tr, "Tr_velo_to_cam", "not a rotation matrix"});
  const std::string zero_r0 = Write("zero_r0.txt", p2 + "R0_rect: 0 0 0 0 0 0 0 0 0\nTr_velo_to_cam: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  ExpectBounded({"info", zero_r0}, {zero_r0, "R0_rect", "not a rotation matrix"});
  fs::create_directories(dir_ / "day");
  const std::string velo = Write("day/calib_velo_to_cam.txt", "R: 0 0 0 0 0 0 0 0 0\nT: 0 0 0\n");
  ExpectBounded({"info", velo}, {velo, "key R", "not a rotation matrix"});
}

TEST_F(BoundedInput, CalibJsonDuplicateKeyOverflowAndDomain) {
  const std::string body = R"("camera": "02", "width": 1242, "height": 375, "f": 700, "cx": 600, "cy": 180,
                              "cam_from_lidar": {"q": [1, 0, 0, 0], "t": [0, 0, 0]})";
  const std::string dup = Write("dup.json", "{" + body + R"(, "xi": 0, "xi": 0.5})");
  ExpectBounded({"info", dup}, {dup, "duplicate key \"xi\""});
  const std::string big = Write("big.json", "{" + body + R"(, "xi": 1e400})");
  ExpectBounded({"info", big}, {big, "invalid JSON"});
  const std::string xi = Write("xi5.json", "{" + body + R"(, "xi": 5})");
  ExpectBounded({"info", xi}, {xi, "xi must be <= 3"});
}

TEST_F(BoundedInput, SafetensorsWithTrailingBytesInInfoAndTheLoader) {
  const std::string m = Model("trailing.safetensors", "name: x\n", 3);
  ExpectBounded({"info", m}, {m, "3 trailing bytes"});
#if CALICA_TEST_HAVE_NET
  const std::string kitti = std::string(CALICA_KITTI_ROOT) + "/object/training";
  if (!fs::exists(kitti)) GTEST_SKIP() << "no KITTI samples";
  ExpectBounded({"calibrate", "--model", m, "--data", kitti, "--frames", "0:1", "--out", dir_ / "r.json"}, {m, "3 trailing bytes"});
#endif
}

TEST_F(BoundedInput, ModelWithAnAbsurdInputSize) {
#if !CALICA_TEST_HAVE_NET
  GTEST_SKIP() << "built without the network";
#else
  const std::string m = Model("huge.safetensors", "name: x\nmodel:\n  input_width: 1000000000\n", 0);
  ExpectBounded({"info", m}, {m, "model.input_width"});
  const std::string kitti = std::string(CALICA_KITTI_ROOT) + "/object/training";
  if (!fs::exists(kitti)) GTEST_SKIP() << "no KITTI samples";
  ExpectBounded({"calibrate", "--model", m, "--data", kitti, "--frames", "0:1", "--out", dir_ / "r.json"}, {m, "model.input_width"});
  EXPECT_FALSE(fs::exists(dir_ / "r.json"));
#endif
}

}  // namespace
}  // namespace calica
