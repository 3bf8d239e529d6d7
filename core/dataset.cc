#include "core/dataset.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include "core/calib_json.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/kitti_io.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// stem -> path of the files with `ext` in `dir` (empty if no folder).
std::map<std::string, std::string> FilesByStem(const fs::path& dir, const std::string& ext) {
  std::map<std::string, std::string> out;
  if (!IsDir(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ext) continue;
    const std::string stem = e.path().stem().string();
    if (!stem.empty() && stem[0] == '.') continue;  // temporary files of atomic writes
    out[stem] = e.path().string();
  }
  return out;
}

bool HasRawDriveLayout(const fs::path& p) {
  return (IsDir(p / "image_02") || IsDir(p / "image_03")) && IsDir(p / "velodyne_points");
}

std::vector<fs::path> DrivesOfDay(const fs::path& day) {
  std::vector<fs::path> drives;
  if (!IsDir(day)) return drives;
  for (const auto& e : fs::directory_iterator(day))
    if (e.is_directory() && HasRawDriveLayout(e.path())) drives.push_back(e.path());
  std::sort(drives.begin(), drives.end());
  return drives;
}

// The raw calib files of a drive: in the folder, else in its parent day.
fs::path RawCalibDir(const fs::path& drive) {
  if (IsFile(drive / "calib_cam_to_cam.txt")) return drive;
  return drive.parent_path();
}

void AddRawDriveFrames(const fs::path& drive, const std::string& camera, const Calibration& theta,
                       const std::vector<std::optional<Calibration>>* truth, Dataset* out) {
  const auto images = FilesByStem(drive / ("image_" + camera) / "data", ".png");
  const auto clouds = FilesByStem(drive / "velodyne_points" / "data", ".bin");
  for (const auto& [stem, image] : images) {
    const auto it = clouds.find(stem);
    if (it == clouds.end()) continue;
    DatasetFrame f;
    f.index = static_cast<int>(out->frames.size());
    f.id = stem;
    f.image_path = image;
    f.cloud_path = it->second;
    f.nominal = theta;
    if (truth) {
      if (static_cast<size_t>(f.index) < truth->size()) f.truth = (*truth)[f.index];
    } else {
      f.truth = theta;
    }
    out->frames.push_back(std::move(f));
  }
}

Calibration RawTheta(const fs::path& calib_dir, const std::string& camera) {
  return ReadKittiRawTheta((calib_dir / "calib_cam_to_cam.txt").string(), (calib_dir / "calib_velo_to_cam.txt").string(),
                           camera);
}

}  // namespace

const char* DatasetKindName(DatasetKind kind) {
  switch (kind) {
    case DatasetKind::kCalicaSequence: return "calica_sequence";
    case DatasetKind::kKittiRawDrive: return "kitti_raw_drive";
    case DatasetKind::kKittiRawDay: return "kitti_raw_day";
    case DatasetKind::kKittiObject: return "kitti_object";
  }
  return "unknown";
}

std::optional<DatasetKind> DetectDataset(const std::string& path_text) {
  const fs::path p(path_text);
  if (!IsDir(p)) return std::nullopt;
  if (IsFile(p / "calib_usm.json")) return DatasetKind::kCalicaSequence;
  if (HasRawDriveLayout(p)) return DatasetKind::kKittiRawDrive;
  if (IsDir(p / "calib") && (IsDir(p / "image_2") || IsDir(p / "image_3")) && IsDir(p / "velodyne"))
    return DatasetKind::kKittiObject;
  if (IsFile(p / "calib_cam_to_cam.txt") || IsFile(p / "calib_velo_to_cam.txt") || !DrivesOfDay(p).empty())
    return DatasetKind::kKittiRawDay;
  return std::nullopt;
}

Dataset OpenDataset(const std::string& path, const std::string& camera) {
  CheckKittiCamera(camera);
  const auto kind = DetectDataset(path);
  if (!kind)
    throw InputError(path, "", IsDir(path) ? "not a calica sequence or KITTI folder (no calib_usm.json, "
                                             "image_02/ + velodyne_points/, calib/ + image_2/ + velodyne/)"
                                           : "no such folder");
  Dataset ds;
  ds.kind = *kind;
  ds.root = path;
  ds.camera = camera;
  const fs::path root(path);
  switch (*kind) {
    case DatasetKind::kCalicaSequence: {
      Calibration nominal = ReadCalibUsmJson((root / "calib_usm.json").string());
      if (nominal.camera != camera)
        throw InputError((root / "calib_usm.json").string(), "key camera",
                         "sequence has camera " + nominal.camera + ", asked for " + camera);
      std::vector<std::optional<Calibration>> truth;
      const fs::path csv = root / "calibration_truth.csv";
      if (IsFile(csv)) {
        std::map<int, Calibration> by_frame;
        for (const TruthRow& row : ReadCalibrationTruthCsv(csv.string(), nominal)) by_frame[row.frame] = row.theta;
        // Rows are keyed by frame index (DESIGN.md: row i belongs to frame i).
        const int n = by_frame.empty() ? 0 : by_frame.rbegin()->first + 1;
        truth.resize(n);
        for (const auto& [frame, theta] : by_frame) truth[frame] = theta;
      }
      AddRawDriveFrames(root, camera, nominal, &truth, &ds);
      break;
    }
    case DatasetKind::kKittiRawDrive: {
      const Calibration theta = RawTheta(RawCalibDir(root), camera);
      AddRawDriveFrames(root, camera, theta, nullptr, &ds);
      break;
    }
    case DatasetKind::kKittiRawDay: {
      const auto drives = DrivesOfDay(root);
      if (drives.empty()) break;  // a calibration-only day folder has no frames
      const Calibration theta = RawTheta(root, camera);
      for (const auto& drive : drives)
        AddRawDriveFrames(drive, camera, IsFile(drive / "calib_cam_to_cam.txt") ? RawTheta(drive, camera) : theta,
                          nullptr, &ds);
      break;
    }
    case DatasetKind::kKittiObject: {
      const auto images = FilesByStem(root / (camera == "02" ? "image_2" : "image_3"), ".png");
      const auto clouds = FilesByStem(root / "velodyne", ".bin");
      const auto calibs = FilesByStem(root / "calib", ".txt");
      for (const auto& [stem, image] : images) {
        if (!clouds.count(stem) || !calibs.count(stem)) continue;
        const cv::Size size = ReadPngSize(image);
        DatasetFrame f;
        f.index = static_cast<int>(ds.frames.size());
        f.id = stem;
        f.image_path = image;
        f.cloud_path = clouds.at(stem);
        f.nominal = ThetaFromKittiObject(KittiCalibFile::Read(calibs.at(stem)), camera, size.width, size.height);
        f.truth = f.nominal;
        ds.frames.push_back(std::move(f));
      }
      break;
    }
  }
  return ds;
}

}  // namespace calica
