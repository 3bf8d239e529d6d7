// safetensors header reader (format: github.com/huggingface/safetensors
// README) and dataset folder detection/listing on synthetic folders.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "tests/core/error_of.h"
#include "tests/core/temp_dir.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"
#include "core/safetensors.h"

namespace calica {
namespace {

namespace fs = std::filesystem;

// Scratch folders named calica_ds_<pid>_<test>.
struct TempDir : testing_util::TempDir {
  TempDir() : testing_util::TempDir("calica_ds_") {}
};

using testing_util::ErrorOf;

// A safetensors file written by the format's definition: u64 LE header
// length, JSON header, data buffer.
void WriteSafetensors(const std::string& path, const std::string& header, size_t data_bytes) {
  std::string bytes(8, '\0');
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  bytes += header + std::string(data_bytes, '\0');
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(Safetensors, ReadsTensorsAndMetadata) {
  TempDir dir;
  // F32 [2, 3] = 24 bytes, then BF16 [4] = 8 bytes.
  WriteSafetensors(dir / "m.safetensors",
                   R"({"w": {"dtype": "F32", "shape": [2, 3], "data_offsets": [0, 24]},
                      "b": {"dtype": "BF16", "shape": [4], "data_offsets": [24, 32]},
                      "__metadata__": {"calica_version": "0.1.0", "theta0": "kitti"}})",
                   32);
  const SafetensorsHeader h = ReadSafetensorsHeader(dir / "m.safetensors");
  ASSERT_EQ(h.tensors.size(), 2u);
  EXPECT_EQ(h.tensors[0].name, "w");  // data-offset order
  EXPECT_EQ(h.tensors[0].shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(h.tensors[1].dtype, "BF16");
  EXPECT_EQ(h.NumParameters(), 10);
  EXPECT_EQ(h.metadata.at("calica_version"), "0.1.0");
  // A scalar (shape []) has one element.
  WriteSafetensors(dir / "s.safetensors", R"({"s": {"dtype": "F64", "shape": [], "data_offsets": [0, 8]}})", 8);
  EXPECT_EQ(ReadSafetensorsHeader(dir / "s.safetensors").NumParameters(), 1);
}

TEST(Safetensors, CorruptFilesAreInputErrors) {
  TempDir dir;
  const std::string p = dir / "bad.safetensors";
  std::ofstream(p, std::ios::binary) << "abc";
  EXPECT_NE(ErrorOf([&] { ReadSafetensorsHeader(p); }).find("too short"), std::string::npos);
  WriteSafetensors(p, "{}", 0);
  {  // header length larger than the file
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.put('\x7f');
  }
  EXPECT_NE(ErrorOf([&] { ReadSafetensorsHeader(p); }).find(p + ":byte 0: header length 127 does not fit"), std::string::npos);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"w": {"dtype": "F32", "shape": [2)", "invalid JSON"},
      {R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}, "w": {"dtype": "F32", "shape": [2], "data_offsets": [8, 16]}})",
       "duplicate key \"w\""},
      {R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", "8 trailing bytes after the last tensor"},
      {R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [8, 16]}})", "gap in the data buffer before tensor w"},
      {R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 80]}})", "outside the data buffer"},
      {R"({"w": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})", "shape and dtype need 12"},
      {R"({"w": {"dtype": "Q4", "shape": [2], "data_offsets": [0, 8]}})", "unknown dtype"},
      {R"({"w": {"dtype": "F32", "shape": [-2], "data_offsets": [0, 8]}})", "non-negative integers"},
      {R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
           "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})", "overlaps"},
      {R"({"w": {"dtype": "F32", "shape": [2]}})", "needs dtype, shape and data_offsets"},
      {R"({"__metadata__": {"x": 1}})", "metadata values must be strings"},
      {R"([1, 2])", "not a JSON object"},
  };
  for (const auto& [header, reason] : cases) {
    WriteSafetensors(p, header, 16);
    const std::string e = ErrorOf([&] { ReadSafetensorsHeader(p); });
    EXPECT_NE(e.find(reason), std::string::npos) << header << " -> " << e;
    EXPECT_EQ(e.rfind(p, 0), 0u) << e;  // starts with the path
  }
}

// A tiny scene of 3 points in front of the camera and an image, written
// with the core writers into each layout.
Calibration Theta() {
  Calibration t;
  t.width = 64;
  t.height = 48;
  t.f = 50;
  t.cx = 31.5;
  t.cy = 23.5;
  // Lidar x forward -> camera z forward (KITTI axes).
  Eigen::Matrix<double, 3, 4> m;
  m << 0, -1, 0, 0.1, 0, 0, -1, -0.2, 1, 0, 0, -0.3;
  t.cam_from_lidar = Rigid3d::FromMatrix(m);
  return t;
}

void WriteFrame(const fs::path& image_dir, const fs::path& cloud_dir, const std::string& id) {
  fs::create_directories(image_dir);
  fs::create_directories(cloud_dir);
  WritePng((image_dir / (id + ".png")).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  WriteVelodyneBin((cloud_dir / (id + ".bin")).string(), {{10, 0, 0, 0.5f}, {10, 1, 0, 0.5f}, {10, 0, 1, 0.5f}});
}

TEST(Dataset, DetectsAndListsEveryLayout) {
  TempDir dir;
  const Calibration theta = Theta();
  // KITTI raw day with one drive (calib in the day folder); a frame with no
  // cloud is not listed.
  const fs::path day = dir.path() / "2011_09_26";
  const fs::path drive = day / "2011_09_26_drive_0001_sync";
  WriteKittiRawCalib(day.string(), theta);
  for (const char* id : {"0000000000", "0000000001"})
    WriteFrame(drive / "image_02/data", drive / "velodyne_points/data", id);
  WritePng((drive / "image_02/data/0000000002.png").string(), cv::Mat(48, 64, CV_8UC3));
  EXPECT_EQ(DetectDataset(day.string()), DatasetKind::kKittiRawDay);
  EXPECT_EQ(DetectDataset(drive.string()), DatasetKind::kKittiRawDrive);
  for (const fs::path& p : {day, drive}) {
    const Dataset ds = OpenDataset(p.string());
    ASSERT_EQ(ds.frames.size(), 2u) << p;
    EXPECT_EQ(ds.frames[1].id, "0000000001");
    EXPECT_EQ(ds.frames[1].index, 1);
    EXPECT_EQ(fs::path(ds.frames[1].cloud_path), drive / "velodyne_points/data/0000000001.bin");
    EXPECT_NEAR(ds.frames[0].nominal.f, 50, 1e-12);
    ASSERT_TRUE(ds.frames[0].truth.has_value());  // KITTI: its own calibration
  }
  // calica sequence: calib_usm.json (with xi) + truth CSV per frame.
  const fs::path seq = dir.path() / "seq";
  Calibration usm = theta;
  usm.xi = 0.4;
  WriteKittiRawCalib(seq.string(), theta);
  WriteCalibUsmJson((seq / "calib_usm.json").string(), usm);
  for (const char* id : {"0000000000", "0000000001", "0000000002"})
    WriteFrame(seq / "image_02/data", seq / "velodyne_points/data", id);
  std::vector<TruthRow> rows;
  for (int i = 0; i < 3; ++i) {
    Calibration t = usm;
    t.f = 50 + i;
    rows.push_back({i, 0.1 * i, t});
  }
  WriteCalibrationTruthCsv((seq / "calibration_truth.csv").string(), rows);
  EXPECT_EQ(DetectDataset(seq.string()), DatasetKind::kCalicaSequence);
  const Dataset s = OpenDataset(seq.string());
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.frames[2].nominal.xi, 0.4);
  ASSERT_TRUE(s.frames[2].truth.has_value());
  EXPECT_EQ(s.frames[2].truth->f, 52);
  // KITTI object split; image size from the PNG.
  const fs::path obj = dir.path() / "training";
  WriteFrame(obj / "image_2", obj / "velodyne", "000007");
  fs::create_directories(obj / "calib");
  WriteKittiObjectCalib((obj / "calib/000007.txt").string(), theta);
  EXPECT_EQ(DetectDataset(obj.string()), DatasetKind::kKittiObject);
  const Dataset o = OpenDataset(obj.string());
  ASSERT_EQ(o.frames.size(), 1u);
  EXPECT_EQ(o.frames[0].nominal.width, 64);
  EXPECT_EQ(o.frames[0].nominal.height, 48);
  // Each frame's points project into its image with its theta.
  for (const Dataset* ds : {&s, &o})
    for (const auto& f : ds->frames)
      for (const auto& p : ReadVelodyneBin(f.cloud_path)) {
        const auto uv = f.nominal.ProjectLidarPoint(p.position());
        ASSERT_TRUE(uv && f.nominal.InImage(*uv));
      }
  // Not a dataset.
  EXPECT_FALSE(DetectDataset((dir.path() / "nothing").string()).has_value());
  fs::create_directories(dir.path() / "empty");
  EXPECT_NE(ErrorOf([&] { OpenDataset((dir.path() / "empty").string()); }).find("not a calica sequence or KITTI folder"),
            std::string::npos);
  // A drive whose day calibration lacks P_rect_02 names that file.
  WriteFileAtomically((day / "calib_cam_to_cam.txt").string(), "R_rect_00: 1 0 0 0 1 0 0 0 1\n");
  EXPECT_EQ(ErrorOf([&] { OpenDataset(drive.string()); }), (day / "calib_cam_to_cam.txt").string() + ":key P_rect_02: missing key P_rect_02");
}

}  // namespace
}  // namespace calica
