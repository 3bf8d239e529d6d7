// KITTI calibration and pose files (raw devkit and object benchmark formats).
//
// Formats (see ../shared/data/kitti/docs/raw_data_devkit_readme.txt):
//  - raw `calib_cam_to_cam.txt`: "key: values" lines, S_rect_0X (width height),
//    R_rect_00 (3x3, row-major), P_rect_0X (3x4, row-major), calib_time (text);
//  - raw `calib_velo_to_cam.txt`: R (3x3) and T (3) of cam0_from_velo;
//  - object `calib/NNNNNN.txt`: P0..P3 (3x4), R0_rect (3x3), Tr_velo_to_cam and
//    Tr_imu_to_velo (3x4, b_from_a despite the "a_to_b" KITTI names).
// KITTI projection: y = P_rect_0X * R_rect_00 * [R|T]_velo_to_cam * x_velo.
//
// theta from KITTI (DESIGN.md): P_rect_0X = K [I | b] with K = [f 0 cx; 0 f cy;
// 0 0 1] and b = K^-1 P.col(3) the stereo baseline of camera X in the rectified
// frame, so  cam_from_lidar = (R_rect_00 R, R_rect_00 T + b), xi = 0, k = 0.
//
// Files are parsed lazily: KittiCalibFile keeps key -> tokens with line
// numbers; asking for a key that is missing, non-numeric or has the wrong
// number of values throws InputError(path, "line N" or "key K", reason).
// Writers are atomic (temporary file + rename) and print 17 significant digits
// so that numbers read back bit-exactly.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/rigid3.h"

namespace calica {

// A parsed "key: value value ..." file.
class KittiCalibFile {
 public:
  // Throws InputError for an unreadable or empty file, a non-blank line
  // without ':' or a duplicate key (each naming the line).
  static KittiCalibFile Read(const std::string& path);
  // Parses `text` as if it were the file `path` (for tests and in-memory use).
  static KittiCalibFile Parse(const std::string& text, const std::string& path);

  const std::string& path() const { return path_; }
  bool Has(const std::string& key) const { return entries_.count(key) > 0; }
  std::vector<std::string> Keys() const;
  // The raw text after "key:" (trimmed); throws if missing.
  std::string Text(const std::string& key) const;
  // Exactly `count` finite numbers; throws naming file, line and key otherwise.
  std::vector<double> Numbers(const std::string& key, int count) const;
  template <int Rows, int Cols>
  Eigen::Matrix<double, Rows, Cols> Matrix(const std::string& key) const {
    const std::vector<double> v = Numbers(key, Rows * Cols);
    Eigen::Matrix<double, Rows, Cols> m;
    for (int r = 0; r < Rows; ++r)
      for (int c = 0; c < Cols; ++c) m(r, c) = v[r * Cols + c];  // row-major in the file
    return m;
  }

 private:
  struct Entry {
    int line = 0;
    std::string text;
    std::vector<std::string> tokens;
  };
  const Entry& Find(const std::string& key) const;
  std::string path_;
  std::map<std::string, Entry> entries_;
};

// KITTI camera id "02" or "03" (colour cameras); throws ConfigError otherwise.
void CheckKittiCamera(const std::string& camera);

// InputError(file, "key KEY", ...) unless r is a rotation: max |R^T R - I|
// and |det R - 1| <= 1e-4 (KITTI prints 7 significant digits, ~1e-6).
void CheckKittiRotation(const KittiCalibFile& file, const std::string& key, const Eigen::Matrix3d& r);

// theta of `camera` from the raw day calibration. Width/height from S_rect_0X.
// Throws InputError if P_rect_0X is not of the form K [I | b] with fx == fy
// (relative 1e-9) or if a needed key is missing/malformed.
Calibration ThetaFromKittiRaw(const KittiCalibFile& cam_to_cam, const KittiCalibFile& velo_to_cam,
                              const std::string& camera);
// Reads both files of a raw day folder (or a drive folder carrying them).
Calibration ReadKittiRawTheta(const std::string& cam_to_cam_path, const std::string& velo_to_cam_path,
                              const std::string& camera);

// theta of `camera` from an object calib file (P2/P3, R0_rect,
// Tr_velo_to_cam); the object format has no image size, pass the image's.
Calibration ThetaFromKittiObject(const KittiCalibFile& calib, const std::string& camera, int width, int height);

// The inverse for a nominal theta with xi = 0 and k = 0 (throws ConfigError
// otherwise): writes `dir/calib_cam_to_cam.txt` and `dir/calib_velo_to_cam.txt`
// with R_rect_0X = I, P_rect_00..03 = [K | 0] (no stereo baseline: the
// translation lives in T) and S_rect_0X = width height, so that
// ThetaFromKittiRaw(..., theta.camera) returns theta (to ~1e-15) and KITTI
// tools that expect all four P_rect keys can load the files.
void WriteKittiRawCalib(const std::string& dir, const Calibration& theta);
// The two files' contents (what WriteKittiRawCalib writes), and raw
// `calib_imu_to_velo.txt` (R, T of velo_from_imu).
std::string KittiCamToCamText(const Calibration& theta);
std::string KittiVeloToCamText(const Calibration& theta);
std::string KittiImuToVeloText(const Rigid3d& velo_from_imu);
// The KITTI pinhole of a theta: the same central magnification f / (1 + xi)
// (USM: u ~ f x / ((1 + xi) z) near the axis), xi = 0, k = 0; what KITTI's
// files (and a ROS CameraInfo) can hold of a USM camera.
Calibration KittiPinhole(const Calibration& theta);
// Object format: P0..P3 = [K | 0], R0_rect = I, Tr_velo_to_cam = [R | t],
// Tr_imu_to_velo = velo_from_imu (identity unless given).
void WriteKittiObjectCalib(const std::string& path, const Calibration& theta,
                           const Rigid3d& velo_from_imu = Rigid3d());

// Odometry benchmark `calib.txt`: P0..P3 (3x4) and Tr (3x4, rectified
// cam0_from_velo). theta of camera "02" (P2) or "03" (P3); no image size in
// the file, pass the image's.
Calibration ThetaFromKittiOdometry(const KittiCalibFile& calib, const std::string& camera, int width, int height);
// P0..P3 = [K | 0], Tr = cam_from_lidar, for a pinhole nominal theta (xi = 0,
// k = 0, else ConfigError), so that ThetaFromKittiOdometry returns theta.
void WriteKittiOdometryCalib(const std::string& path, const Calibration& theta);

// KITTI raw timestamps: "YYYY-MM-DD HH:MM:SS.fffffffff" (UTC, nanoseconds),
// one line per frame in `timestamps*.txt`.
std::string KittiTimestamp(int64_t unix_ns);
void WriteKittiTimestamps(const std::string& path, const std::vector<int64_t>& unix_ns);

// ---------------------------------------------------------------------------
// Poses.

// `poses.txt` (KITTI odometry layout): one line per frame, 12 numbers, the
// row-major 3x4 world_from_lidar. Rotations are re-orthonormalised through
// the quaternion. Throws InputError naming the line.
std::vector<Rigid3d> ReadPoses(const std::string& path);
void WritePoses(const std::string& path, const std::vector<Rigid3d>& world_from_lidar);

// One oxts/data/NNNNNNNNNN.txt record: the 30 values of the devkit readme in
// order (lat, lon [deg], alt [m], roll, pitch, yaw [rad], vn, ve, ...).
struct OxtsRecord {
  std::array<double, 30> values{};
  double lat_deg() const { return values[0]; }
  double lon_deg() const { return values[1]; }
  double alt_m() const { return values[2]; }
  double roll() const { return values[3]; }
  double pitch() const { return values[4]; }
  double yaw() const { return values[5]; }
};
OxtsRecord ReadOxtsRecord(const std::string& path);
// All records of an oxts folder (its data/*.txt in name order).
std::vector<OxtsRecord> ReadOxtsFolder(const std::string& oxts_dir);

// The devkit's convertOxtsToPose: Mercator projection with the scale
// s = cos(lat_0) of the FIRST record (er = 6378137 m):
//   x = s * er * lon * pi / 180,  y = s * er * log(tan(pi (90 + lat) / 360)),
//   z = alt,  R = Rz(yaw) Ry(pitch) Rx(roll),
// expressed relative to the first pose: returns world_from_imu with
// world = the IMU frame of record 0 (so element 0 is the identity).
std::vector<Rigid3d> OxtsToPoses(const std::vector<OxtsRecord>& records);

// Where world (east, north, up) = (x, y, z) meets the earth: the geodetic
// position of the first pose.
struct GeoOrigin {
  double lat_deg = 49.011;  // Karlsruhe, where KITTI was recorded
  double lon_deg = 8.4165;
  double alt_m = 115.0;
};
// The inverse of OxtsToPoses for an IMU trajectory world_from_imu(t_i) with
// world = ENU: lat/lon by the inverse Mercator projection with the scale of
// `origin` (pose 0 lands on origin exactly, so OxtsToPoses gives the poses
// back relative to pose 0); roll, pitch, yaw from R = Rz Ry Rx; velocities,
// accelerations (kinematic, without gravity) and body rates by central
// differences of the poses (one-sided at the ends, zero for a single pose);
// f/l/u components in the heading-only (level) frame, x/y/z in the body frame;
// accuracies 0 and the status fields of a good RTK fix (4 12 5 5 6).
std::vector<OxtsRecord> PosesToOxts(const std::vector<Rigid3d>& world_from_imu, const std::vector<double>& times_s,
                                    const GeoOrigin& origin = GeoOrigin());
// One record per file: 25 numbers (17 significant digits) and 5 integers.
void WriteOxtsRecord(const std::string& path, const OxtsRecord& record);
// The devkit's oxts/dataformat.txt (30 lines).
const char* OxtsDataFormat();

}  // namespace calica
