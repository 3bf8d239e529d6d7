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

bool HasOdometryLayout(const fs::path& p) {
  return IsFile(p / "calib.txt") && (IsDir(p / "image_2") || IsDir(p / "image_3")) && IsDir(p / "velodyne");
}

bool IsDayName(const std::string& name) {  // YYYY_MM_DD
  if (name.size() != 10 || name[4] != '_' || name[7] != '_') return false;
  for (size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (name[i] < '0' || name[i] > '9') return false;
  return true;
}

std::vector<fs::path> DrivesOfDay(const fs::path& day) {
  std::vector<fs::path> drives;
  if (!IsDir(day)) return drives;
  for (const auto& e : fs::directory_iterator(day))
    if (e.is_directory() && HasRawDriveLayout(e.path())) drives.push_back(e.path());
  std::sort(drives.begin(), drives.end());
  return drives;
}

// The kind of `p` itself (not looking into a base folder).
std::optional<DatasetKind> DetectOwn(const fs::path& p) {
  if (!IsDir(p)) return std::nullopt;
  if (IsFile(p / "calib_usm.json")) return DatasetKind::kCalicaSequence;
  if (HasRawDriveLayout(p)) return DatasetKind::kKittiRawDrive;
  if (HasOdometryLayout(p)) return DatasetKind::kKittiOdometry;
  if (IsDir(p / "calib") && (IsDir(p / "image_2") || IsDir(p / "image_3")) && IsDir(p / "velodyne"))
    return DatasetKind::kKittiObject;
  if (IsFile(p / "calib_cam_to_cam.txt") || IsFile(p / "calib_velo_to_cam.txt") || !DrivesOfDay(p).empty())
    return DatasetKind::kKittiRawDay;
  return std::nullopt;
}

// Drives of a KITTI raw base (its YYYY_MM_DD day folders) or sequences of an
// odometry base (sequences/NN), in name order.
std::vector<fs::path> BaseMembers(const fs::path& p) {
  std::vector<fs::path> members;
  if (!IsDir(p)) return members;
  if (IsDir(p / "sequences")) {
    for (const auto& e : fs::directory_iterator(p / "sequences"))
      if (e.is_directory() && HasOdometryLayout(e.path())) members.push_back(e.path());
  } else {
    for (const auto& e : fs::directory_iterator(p))
      if (e.is_directory() && IsDayName(e.path().filename().string()))
        for (const auto& drive : DrivesOfDay(e.path())) members.push_back(drive);
  }
  std::sort(members.begin(), members.end());
  return members;
}

// The raw calib files of a drive: in the folder, else in its parent day.
fs::path RawCalibDir(const fs::path& drive) {
  if (IsFile(drive / "calib_cam_to_cam.txt")) return drive;
  return drive.parent_path();
}

// Where the frames of a folder lie, per layout.
struct FrameFolders {
  fs::path images, clouds, depths;
  const char* layout;
};

FrameFolders FoldersOf(const fs::path& root, const std::string& camera) {
  if (HasOdometryLayout(root))
    return {root / (camera == "02" ? "image_2" : "image_3"), root / "velodyne",
            root / (camera == "02" ? "depth_2" : "depth_3"), "kitti-odometry"};
  return {root / ("image_" + camera) / "data", root / "velodyne_points" / "data", root / ("depth_" + camera) / "data",
          IsFile(root / "calib_cam_to_cam.txt") ? "calica" : "kitti-raw"};
}

// Appends the frames of `folders`; truth: per frame index of the dataset
// (nullptr: the nominal theta is the truth, as for KITTI's own files).
void AddFrames(const FrameFolders& folders, const Calibration& theta,
               const std::vector<std::optional<Calibration>>* truth, Dataset* out) {
  const auto images = FilesByStem(folders.images, ".png");
  const auto clouds = FilesByStem(folders.clouds, ".bin");
  const auto depths = FilesByStem(folders.depths, ".exr");
  for (const auto& [stem, image] : images) {
    const auto it = clouds.find(stem);
    if (it == clouds.end()) continue;
    DatasetFrame f;
    f.index = static_cast<int>(out->frames.size());
    f.id = stem;
    f.image_path = image;
    f.cloud_path = it->second;
    if (const auto d = depths.find(stem); d != depths.end()) f.depth_path = d->second;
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

// A folder with calica's truth (any of the three file layouts): nominal from
// calib_usm.json, truth from calibration_truth.csv (rows keyed by frame
// index, DESIGN.md: row i belongs to frame i).
void AddCalicaSequence(const fs::path& root, const std::string& camera, Dataset* ds) {
  Calibration nominal = ReadCalibUsmJson((root / "calib_usm.json").string());
  if (nominal.camera != camera)
    throw InputError((root / "calib_usm.json").string(), "key camera",
                     "sequence has camera " + nominal.camera + ", asked for " + camera);
  std::vector<std::optional<Calibration>> truth;
  const fs::path csv = root / "calibration_truth.csv";
  if (IsFile(csv)) {
    std::map<int, Calibration> by_frame;
    for (const TruthRow& row : ReadCalibrationTruthCsv(csv.string(), nominal)) by_frame[row.frame] = row.theta;
    const int n = by_frame.empty() ? 0 : by_frame.rbegin()->first + 1;
    std::vector<std::optional<Calibration>> rows(n);
    for (const auto& [frame, theta] : by_frame) rows[frame] = theta;
    // Indices continue across the members of a day.
    truth.resize(ds->frames.size());
    truth.insert(truth.end(), rows.begin(), rows.end());
  }
  const size_t first = ds->frames.size();
  AddFrames(FoldersOf(root, camera), nominal, &truth, ds);
  // poses.txt (DESIGN.md): row i is frame i of this member.
  if (const fs::path poses = root / "poses.txt"; IsFile(poses)) {
    const std::vector<Rigid3d> rows = ReadPoses(poses.string());
    for (size_t k = first; k < ds->frames.size(); ++k)
      if (k - first < rows.size()) ds->frames[k].world_from_lidar = rows[k - first];
  }
}
}  // namespace

const char* DatasetKindName(DatasetKind kind) {
  switch (kind) {
    case DatasetKind::kCalicaSequence: return "calica_sequence";
    case DatasetKind::kKittiRawDrive: return "kitti_raw_drive";
    case DatasetKind::kKittiRawDay: return "kitti_raw_day";
    case DatasetKind::kKittiOdometry: return "kitti_odometry";
    case DatasetKind::kKittiObject: return "kitti_object";
  }
  return "unknown";
}

std::string ResolveDatasetFolder(const std::string& path) {
  const fs::path p(path);
  if (DetectOwn(p)) return path;
  const auto members = BaseMembers(p);
  if (members.size() == 1) return members[0].string();
  if (members.size() > 1) {
    std::string names;
    for (const auto& m : members) names += (names.empty() ? "" : ", ") + m.lexically_relative(p).string();
    throw InputError(path, "", "holds " + std::to_string(members.size()) + " drives or sequences (" + names +
                                   "); pass one of them");
  }
  return path;
}

std::optional<DatasetKind> DetectDataset(const std::string& path_text) {
  const fs::path p(path_text);
  if (const auto own = DetectOwn(p)) return own;
  const auto members = BaseMembers(p);
  if (members.size() == 1) return DetectOwn(members[0]);
  return std::nullopt;
}

Dataset OpenDataset(const std::string& path, const std::string& camera) {
  CheckKittiCamera(camera);
  const std::string folder = ResolveDatasetFolder(path);
  const auto kind = DetectOwn(folder);
  if (!kind)
    throw InputError(path, "", IsDir(path) ? "not a calica sequence or KITTI folder (no calib_usm.json, "
                                             "image_02/ + velodyne_points/, calib.txt + image_2/ + velodyne/, "
                                             "calib/ + image_2/ + velodyne/)"
                                           : "no such folder");
  Dataset ds;
  ds.kind = *kind;
  ds.root = folder;
  ds.camera = camera;
  const fs::path root(folder);
  switch (*kind) {
    case DatasetKind::kCalicaSequence:
      AddCalicaSequence(root, camera, &ds);
      ds.layout = FoldersOf(root, camera).layout;
      break;
    case DatasetKind::kKittiRawDrive: {
      const Calibration theta = RawTheta(RawCalibDir(root), camera);
      AddFrames(FoldersOf(root, camera), theta, nullptr, &ds);
      ds.layout = "kitti-raw";
      break;
    }
    case DatasetKind::kKittiRawDay: {
      ds.layout = "kitti-raw";
      const auto drives = DrivesOfDay(root);
      if (drives.empty()) break;  // a calibration-only day folder has no frames
      for (const auto& drive : drives) {
        if (IsFile(drive / "calib_usm.json")) {
          AddCalicaSequence(drive, camera, &ds);
          continue;
        }
        const Calibration theta = RawTheta(IsFile(drive / "calib_cam_to_cam.txt") ? drive : root, camera);
        AddFrames(FoldersOf(drive, camera), theta, nullptr, &ds);
      }
      break;
    }
    case DatasetKind::kKittiOdometry: {
      ds.layout = "kitti-odometry";
      const FrameFolders folders = FoldersOf(root, camera);
      const auto images = FilesByStem(folders.images, ".png");
      if (images.empty()) break;
      const cv::Size size = ReadPngSize(images.begin()->second);
      const Calibration theta =
          ThetaFromKittiOdometry(KittiCalibFile::Read((root / "calib.txt").string()), camera, size.width, size.height);
      AddFrames(folders, theta, nullptr, &ds);
      break;
    }
    case DatasetKind::kKittiObject: {
      ds.layout = "kitti-object";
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
