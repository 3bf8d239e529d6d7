#include "interop/kitti_layout.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

// The sidecar files of calica's truth; the first two are required.
const char* const kSidecar[] = {"calib_usm.json", "calibration_truth.csv", "poses.txt", "scene.yaml"};

std::string Numbered(long long n, int digits, const char* extension) {
  char name[48];
  std::snprintf(name, sizeof(name), "%0*lld%s", digits, n, extension);
  return name;
}

// The frame number a stem names ("0000000007" -> 7); the list position if
// the stem is not a number.
long long FrameNumber(const DatasetFrame& f) {
  if (f.id.empty() || f.id.size() > 12 || f.id.find_first_not_of("0123456789") != std::string::npos) return f.index;
  return std::stoll(f.id);
}

bool ParseDate(const std::string& date, std::tm* tm) {
  if (date.size() != 10 || date[4] != '_' || date[7] != '_') return false;
  for (size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (date[i] < '0' || date[i] > '9') return false;
  *tm = std::tm{};
  tm->tm_year = std::stoi(date.substr(0, 4)) - 1900;
  tm->tm_mon = std::stoi(date.substr(5, 2)) - 1;
  tm->tm_mday = std::stoi(date.substr(8, 2));
  tm->tm_hour = 12;
  std::tm check = *tm;
  const std::time_t t = timegm(&check);
  std::tm back{};
  gmtime_r(&t, &back);
  return back.tm_year == tm->tm_year && back.tm_mon == tm->tm_mon && back.tm_mday == tm->tm_mday;
}

void MakeDirs(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "", "cannot create folder: " + ec.message());
}

void Transfer(const std::string& from, const fs::path& to, bool move) {
  std::error_code ec;
  if (move) fs::rename(from, to, ec);
  if (!move || ec) {
    ec.clear();
    fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
  }
  if (ec) throw InputError(to.string(), "", "cannot write: " + ec.message());
}

// A day's calib file is shared by its drives: InputError if `path` exists
// with other bytes than `bytes`.
void CheckShared(const fs::path& path, const std::string& bytes) {
  std::error_code ec;
  if (fs::exists(path, ec) && ReadFileBytes(path.string()) != bytes)
    throw InputError(path.string(), "",
                     "holds another rig's calibration for this day; pick another --kitti-date (KITTI shares the "
                     "calib files of a day among its drives)");
}

// The day-level files of kitti-raw: name -> bytes.
std::vector<std::pair<std::string, std::string>> RawDayFiles(const Calibration& pinhole) {
  return {{"calib_cam_to_cam.txt", KittiCamToCamText(pinhole)},
          {"calib_velo_to_cam.txt", KittiVeloToCamText(pinhole)},
          {"calib_imu_to_velo.txt", KittiImuToVeloText(VeloFromImu())}};
}

}  // namespace

SequenceLayout ParseSequenceLayout(const std::string& name) {
  if (name == "calica") return SequenceLayout::kCalica;
  if (name == "kitti-raw") return SequenceLayout::kKittiRaw;
  if (name == "kitti-odometry") return SequenceLayout::kKittiOdometry;
  throw ConfigError("--layout must be calica, kitti-raw or kitti-odometry (got '" + name + "')");
}

const char* SequenceLayoutName(SequenceLayout layout) {
  switch (layout) {
    case SequenceLayout::kCalica: return "calica";
    case SequenceLayout::kKittiRaw: return "kitti-raw";
    case SequenceLayout::kKittiOdometry: return "kitti-odometry";
  }
  return "unknown";
}

std::string LayoutOptions::Check() const {
  std::tm tm{};
  if (!ParseDate(date, &tm)) return "--kitti-date must be a date YYYY_MM_DD (got '" + date + "')";
  if (layout == SequenceLayout::kKittiOdometry && (drive < 0 || drive > 99))
    return "--kitti-drive must be in [0, 99] for kitti-odometry (a two-digit sequence; got " + std::to_string(drive) + ")";
  if (drive < 0 || drive > 9999) return "--kitti-drive must be in [0, 9999] (got " + std::to_string(drive) + ")";
  return "";
}

Rigid3d VeloFromImu() { return Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.81, 0.32, -0.80)); }

std::string SequenceFolder(const std::string& out, const LayoutOptions& options) {
  const fs::path base(out);
  switch (options.layout) {
    case SequenceLayout::kCalica: return base.string();
    case SequenceLayout::kKittiRaw:
      return (base / options.date / (options.date + "_drive_" + Numbered(options.drive, 4, "") + "_sync")).string();
    case SequenceLayout::kKittiOdometry: return (base / "sequences" / Numbered(options.drive, 2, "")).string();
  }
  return base.string();
}

int64_t LayoutUnixNs(const std::string& date, double time_s) {
  std::tm tm{};
  if (!ParseDate(date, &tm)) throw ConfigError("not a date YYYY_MM_DD: '" + date + "'");
  return static_cast<int64_t>(timegm(&tm)) * 1000000000LL + std::llround(time_s * 1e9);
}

void ConvertSequence(const std::string& source, const std::string& out, const LayoutOptions& options, bool move_files) {
  if (const std::string why = options.Check(); !why.empty()) throw ConfigError(why);
  const fs::path src(ResolveDatasetFolder(source));
  if (!fs::exists(src / "calib_usm.json") || !fs::exists(src / "calibration_truth.csv"))
    throw InputError(source, "",
                     "not a calica sequence (no calib_usm.json + calibration_truth.csv): a KITTI layout is written "
                     "from calica's truth files");
  const Calibration nominal = ReadCalibUsmJson((src / "calib_usm.json").string());
  const Dataset ds = OpenDataset(src.string(), nominal.camera);
  const std::vector<TruthRow> rows = ReadCalibrationTruthCsv((src / "calibration_truth.csv").string(), nominal);
  if (rows.size() < ds.frames.size())
    throw InputError((src / "calibration_truth.csv").string(), "",
                     "has " + std::to_string(rows.size()) + " rows for " + std::to_string(ds.frames.size()) + " frames");
  std::vector<Rigid3d> world_from_lidar;
  if (options.layout != SequenceLayout::kCalica) {
    if (!fs::exists(src / "poses.txt"))
      throw InputError((src / "poses.txt").string(), "", "missing: KITTI layouts derive oxts / odometry poses from it");
    world_from_lidar = ReadPoses((src / "poses.txt").string());
    if (world_from_lidar.size() < ds.frames.size())
      throw InputError((src / "poses.txt").string(), "",
                       "has " + std::to_string(world_from_lidar.size()) + " poses for " +
                           std::to_string(ds.frames.size()) + " frames");
  }
  const Calibration pinhole = KittiPinhole(nominal);
  const std::string cam = nominal.camera;  // "02" or "03"

  const fs::path final_dir = fs::absolute(SequenceFolder(out, options)).lexically_normal();
  if (fs::absolute(src).lexically_normal() == final_dir) throw ConfigError("--out is the source sequence itself");
  const fs::path work = final_dir.parent_path() / ("." + final_dir.filename().string() + ".tmp-" + std::to_string(getpid()));
  std::error_code ec;
  // Day-level files first: a conflict stops before anything is written.
  std::vector<std::pair<std::string, std::string>> day_files;
  if (options.layout == SequenceLayout::kKittiRaw) {
    day_files = RawDayFiles(pinhole);
    for (const auto& [name, bytes] : day_files) CheckShared(final_dir.parent_path() / name, bytes);
  }
  if (fs::exists(final_dir, ec) && !fs::is_empty(final_dir, ec) && !fs::exists(final_dir / "calib_usm.json", ec))
    throw ConfigError("--out: " + final_dir.string() + " exists and is not a calica sequence; refusing to replace it");
  fs::remove_all(work, ec);
  try {
    const bool odometry = options.layout == SequenceLayout::kKittiOdometry;
    const int digits = odometry ? 6 : 10;
    const fs::path images = odometry ? work / ("image_" + cam.substr(1)) : work / ("image_" + cam) / "data";
    const fs::path clouds = odometry ? work / "velodyne" : work / "velodyne_points" / "data";
    const fs::path depths = odometry ? work / ("depth_" + cam.substr(1)) : work / ("depth_" + cam) / "data";
    const fs::path pcds = odometry ? work / "velodyne_pcd" : work / "velodyne_points" / "pcd";
    MakeDirs(images);
    MakeDirs(clouds);
    MakeDirs(depths);
    if (options.pcd) MakeDirs(pcds);
    std::vector<double> times;
    std::vector<Rigid3d> odometry_poses;
    for (const DatasetFrame& f : ds.frames) {
      const long long n = FrameNumber(f);
      if (odometry && n > 999999) throw InputError(f.image_path, "", "frame number beyond the 6 digits of kitti-odometry");
      Transfer(f.image_path, images / Numbered(n, digits, ".png"), move_files);
      if (options.pcd) WritePcd((pcds / Numbered(n, digits, ".pcd")).string(), ReadVelodyneBin(f.cloud_path));
      Transfer(f.cloud_path, clouds / Numbered(n, digits, ".bin"), move_files);
      if (!f.depth_path.empty()) Transfer(f.depth_path, depths / Numbered(n, digits, ".exr"), move_files);
      times.push_back(rows[static_cast<size_t>(f.index)].time_s);
    }
    for (const char* name : kSidecar)
      if (fs::exists(src / name, ec)) Transfer((src / name).string(), work / name, false);

    switch (options.layout) {
      case SequenceLayout::kCalica: WriteKittiRawCalib(work.string(), pinhole); break;
      case SequenceLayout::kKittiRaw: {
        std::vector<int64_t> stamps, start, end;
        const double period = times.size() > 1 ? times[1] - times[0] : 0.1;
        for (double t : times) {
          stamps.push_back(LayoutUnixNs(options.date, t));
          start.push_back(LayoutUnixNs(options.date, t - 0.5 * period));
          end.push_back(LayoutUnixNs(options.date, t + 0.5 * period));
        }
        WriteKittiTimestamps((work / ("image_" + cam) / "timestamps.txt").string(), stamps);
        WriteKittiTimestamps((work / "velodyne_points" / "timestamps.txt").string(), stamps);
        WriteKittiTimestamps((work / "velodyne_points" / "timestamps_start.txt").string(), start);
        WriteKittiTimestamps((work / "velodyne_points" / "timestamps_end.txt").string(), end);
        MakeDirs(work / "oxts" / "data");
        WriteFileAtomically((work / "oxts" / "dataformat.txt").string(), OxtsDataFormat());
        WriteKittiTimestamps((work / "oxts" / "timestamps.txt").string(), stamps);
        std::vector<Rigid3d> world_from_imu;
        const Rigid3d lidar_from_imu = VeloFromImu();
        for (const DatasetFrame& f : ds.frames)
          world_from_imu.push_back(world_from_lidar[static_cast<size_t>(f.index)] * lidar_from_imu);
        const std::vector<OxtsRecord> oxts = PosesToOxts(world_from_imu, times);
        for (size_t i = 0; i < oxts.size(); ++i)
          WriteOxtsRecord((work / "oxts" / "data" / Numbered(FrameNumber(ds.frames[i]), 10, ".txt")).string(), oxts[i]);
        break;
      }
      case SequenceLayout::kKittiOdometry: {
        WriteKittiOdometryCalib((work / "calib.txt").string(), pinhole);
        std::string lines;
        for (double t : times) {
          char buf[32];
          std::snprintf(buf, sizeof(buf), "%.6e\n", t);
          lines += buf;
        }
        WriteFileAtomically((work / "times.txt").string(), lines);
        // Camera-0 poses (camera 0 = the nominal camera: P0 = P2, no baseline)
        // relative to frame 0, as the odometry benchmark's poses/DD.txt.
        std::vector<Rigid3d> cam_poses;
        const Rigid3d lidar_from_cam = pinhole.cam_from_lidar.Inverse();
        Rigid3d first_inv;
        for (size_t i = 0; i < ds.frames.size(); ++i) {
          const Rigid3d world_from_cam = world_from_lidar[static_cast<size_t>(ds.frames[i].index)] * lidar_from_cam;
          if (i == 0) first_inv = world_from_cam.Inverse();
          cam_poses.push_back(first_inv * world_from_cam);
        }
        odometry_poses = cam_poses;
        break;
      }
    }
    for (const auto& [name, bytes] : day_files) {
      CheckShared(final_dir.parent_path() / name, bytes);  // again: a drive written meanwhile
      WriteFileAtomically((final_dir.parent_path() / name).string(), bytes);
    }
    // Swap in: move an old sequence aside, rename, delete the old one.
    const fs::path old = final_dir.parent_path() / ("." + final_dir.filename().string() + ".old-" + std::to_string(getpid()));
    const bool had_old = fs::exists(final_dir, ec);
    if (had_old) fs::rename(final_dir, old);
    fs::rename(work, final_dir);
    if (had_old) fs::remove_all(old, ec);
    if (odometry) {  // BASE/poses/NN.txt, beside sequences/
      const fs::path poses_dir = final_dir.parent_path().parent_path() / "poses";
      MakeDirs(poses_dir);
      WritePoses((poses_dir / (final_dir.filename().string() + ".txt")).string(), odometry_poses);
    }
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(work, ec);
    throw InputError(final_dir.string(), "", std::string("cannot write the sequence: ") + e.what());
  } catch (...) {
    fs::remove_all(work, ec);
    throw;
  }
}

}  // namespace calica
