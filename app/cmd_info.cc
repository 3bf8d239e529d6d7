// calica info PATH: summarise a dataset folder (calica sequence, KITTI raw
// drive/day, KITTI object split) or one file (.safetensors model, KITTI calib
// .txt, .bin/.pcd/.ply cloud, .png/.exr image, calib_usm.json). Reading is
// done by core/ readers, so a bad file gives their InputError: one line on
// stderr and exit 2 (main.cc).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "app/command.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"
#include "core/safetensors.h"
#include "core/units.h"
#include "interop/rosbag_io.h"
#ifdef CALICA_HAVE_NET
#include "calica/net/config.h"  // a model's config, checked as the loader does
#endif

namespace calica::app {
namespace {

namespace fs = std::filesystem;

// theta in DESIGN.md units: pixels, metres; rotation also in degrees.
void PrintTheta(const Calibration& t, const char* label) {
  const Eigen::Quaterniond& q = t.cam_from_lidar.rotation;
  const Eigen::Vector3d& p = t.cam_from_lidar.translation;
  const Eigen::Vector3d rpy = EulerXYZFromQuaternion(q) * kDegPerRad;
  std::printf("%s (camera %s):\n", label, t.camera.c_str());
  std::printf("  image size [px]: %d x %d\n", t.width, t.height);
  std::printf("  camera model: %s (k: %s)\n", CameraModelName(t.model).c_str(), CameraModelDistortionInfo(t.model).c_str());
  if (CameraModelHasXi(t.model))
    std::printf("  f [px]: %.6f  xi: %.6f  cx [px]: %.6f  cy [px]: %.6f  k: %g %g %g %g\n", t.f, t.xi, t.cx, t.cy, t.k[0],
                t.k[1], t.k[2], t.k[3]);
  else
    std::printf("  f [px]: %.6f  cx [px]: %.6f  cy [px]: %.6f  k: %g %g %g %g\n", t.f, t.cx, t.cy, t.k[0], t.k[1], t.k[2],
                t.k[3]);
  std::printf("  cam_from_lidar q [w x y z]: %.9f %.9f %.9f %.9f\n", q.w(), q.x(), q.y(), q.z());
  std::printf("  cam_from_lidar euler xyz [deg]: %.6f %.6f %.6f\n", rpy.x(), rpy.y(), rpy.z());
  std::printf("  cam_from_lidar t [m]: %.6f %.6f %.6f\n", p.x(), p.y(), p.z());
}

void PrintCloud(const LidarCloud& c) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const auto& p : c) {
    lo = lo.cwiseMin(p.position());
    hi = hi.cwiseMax(p.position());
  }
  std::printf("points: %zu\n", c.size());
  if (!c.empty())
    std::printf("extent [m]: x %.2f..%.2f  y %.2f..%.2f  z %.2f..%.2f\n", lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
}

int InfoDataset(const std::string& path, int max_scans) {
  const Dataset ds = OpenDataset(path, "02");
  std::printf("kind: %s\nlayout: %s\npath: %s\nframes: %zu\n", DatasetKindName(ds.kind), ds.layout.c_str(),
              ds.root.c_str(), ds.frames.size());
  if (ds.frames.empty()) return 0;
  const DatasetFrame& first = ds.frames.front();
  const cv::Mat image = ReadImage(first.image_path);
  std::printf("image size (frame %s): %d x %d, %d channel(s)\n", first.id.c_str(), image.cols, image.rows, image.channels());
  PrintTheta(first.nominal, ("nominal theta, frame " + first.id).c_str());
  // Full reads validate every value; scan an evenly spaced subset of big folders.
  const size_t n = ds.frames.size(), scans = std::min<size_t>(n, static_cast<size_t>(std::max(1, max_scans)));
  size_t lo = SIZE_MAX, hi = 0;
  for (size_t i = 0; i < scans; ++i) {
    const size_t count = ReadVelodyneBin(ds.frames[i * n / scans].cloud_path).size();
    lo = std::min(lo, count);
    hi = std::max(hi, count);
  }
  std::printf("points per scan: %zu..%zu (%zu of %zu scans read)\n", lo, hi, scans, n);
  return 0;
}

int InfoCalibTxt(const std::string& path) {
  const KittiCalibFile file = KittiCalibFile::Read(path);
  const fs::path dir = fs::path(path).parent_path();
  if (file.Has("R") && file.Has("T") && !file.Has("P_rect_02")) {  // calib_velo_to_cam.txt
    const auto r = file.Matrix<3, 3>("R");
    const auto t = file.Matrix<3, 1>("T");
    CheckKittiRotation(file, "R", r);
    std::printf("kind: kitti_raw_velo_to_cam\ncam0_from_velo t [m]: %.6f %.6f %.6f\n", t.x(), t.y(), t.z());
    std::printf("rotation orthonormality error: %.2e\n", (r * r.transpose() - Eigen::Matrix3d::Identity()).norm());
    return 0;
  }
  if (file.Has("P2") || file.Has("Tr_velo_to_cam")) {  // object calib/NNNNNN.txt
    const fs::path image = dir.parent_path() / "image_2" / (fs::path(path).stem().string() + ".png");
    cv::Size size(0, 0);
    if (fs::is_regular_file(image)) size = ReadPngSize(image.string());
    std::printf("kind: kitti_object_calib\n");
    PrintTheta(ThetaFromKittiObject(file, "02", size.width, size.height),
               size.width > 0 ? "theta" : "theta (image size unknown: no ../image_2 PNG)");
    return 0;
  }
  // calib_cam_to_cam.txt; the extrinsics need calib_velo_to_cam.txt beside it.
  const fs::path velo = dir / "calib_velo_to_cam.txt";
  std::printf("kind: kitti_raw_cam_to_cam\n");
  if (fs::is_regular_file(velo)) {
    PrintTheta(ThetaFromKittiRaw(file, KittiCalibFile::Read(velo.string()), "02"), "theta");
  } else {
    const KittiCalibFile identity = KittiCalibFile::Parse("R: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n", "(identity)");
    PrintTheta(ThetaFromKittiRaw(file, identity, "02"), "theta (no calib_velo_to_cam.txt beside it: extrinsics = rectification + baseline only)");
  }
  return 0;
}

int InfoModel(const std::string& path) {
  const SafetensorsHeader h = ReadSafetensorsHeader(path);
#ifdef CALICA_HAVE_NET
  // A calica model's config is checked as the loader checks it (same verdict).
  if (const auto yaml = h.metadata.find("config_yaml"); yaml != h.metadata.end()) {
    try {
      ParseNetConfig(yaml->second, path + ":__metadata__.config_yaml");
    } catch (const ConfigError& e) {
      throw InputError(path, "__metadata__.config_yaml", e.what());
    }
  }
#endif
  std::printf("kind: safetensors\nfile size [bytes]: %llu\ntensors: %zu\nparameters: %lld\n",
              static_cast<unsigned long long>(h.file_bytes), h.tensors.size(), static_cast<long long>(h.NumParameters()));
  for (const auto& [k, v] : h.metadata) std::printf("metadata %s: %s\n", k.c_str(), v.c_str());
  return 0;
}

int RunInfo(const std::string& path, int max_scans) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return InfoDataset(path, max_scans);
  if (!fs::exists(path, ec)) throw InputError(path, "", "no such file or folder");
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".safetensors") return InfoModel(path);
  if (ext == ".bag") {
    std::printf("%s", BagInfo(path).c_str());
    return 0;
  }
  if (ext == ".txt") return InfoCalibTxt(path);
  if (ext == ".json") {
    PrintTheta(ReadCalibUsmJson(path), "theta");
    return 0;
  }
  if (ext == ".bin" || ext == ".pcd" || ext == ".ply") {
    std::printf("kind: point_cloud\n");
    PrintCloud(ReadPointCloud(path));
    return 0;
  }
  if (ext == ".png" || ext == ".jpg") {
    const cv::Mat image = ReadImage(path);
    std::printf("kind: image\nsize: %d x %d, %d channel(s), depth %d bits\n", image.cols, image.rows, image.channels(),
                image.depth() == CV_16U ? 16 : 8);
    return 0;
  }
  if (ext == ".exr") {
    const ExrImage exr = ReadExr(path);
    std::printf("kind: exr\nsize: %d x %d\n", exr.width, exr.height);
    for (const auto& [name, mat] : exr.channels) std::printf("channel: %s\n", name.c_str());
    for (const auto& [name, pose] : exr.poses) {
      const Eigen::Vector3d& t = pose.translation;
      std::printf("pose %s t [m]: %.6f %.6f %.6f\n", name.c_str(), t.x(), t.y(), t.z());
    }
    for (const auto& [name, text] : exr.strings) std::printf("%s: %s\n", name.c_str(), text.c_str());
    return 0;
  }
  throw InputError(path, "", "unknown kind of file (expected a dataset folder, .bag, .safetensors, .txt, .json, .bin, .pcd, .ply, .png or .exr)");
}

}  // namespace

void RegisterInfo(CLI::App& app, Runner& runner) {
  CLI::App* sub = app.add_subcommand("info", "Summarise a sequence, a KITTI folder, a model or a data file");
  auto path = std::make_shared<std::string>();
  auto max_scans = std::make_shared<int>(50);
  sub->add_option("PATH", *path, "Dataset folder or file (.safetensors, KITTI calib .txt, .bin, .png, .exr, .json)")
      ->required();
  sub->add_option("--max-scans", *max_scans, "Read at most this many point clouds for the point count range")
      ->check(CLI::PositiveNumber);
  sub->callback([&runner, path, max_scans] { runner = [path, max_scans] { return RunInfo(*path, *max_scans); }; });
}

}  // namespace calica::app
