#include "core/kitti_io.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <filesystem>
#include <sstream>

#include <Eigen/Geometry>

#include "core/atomic_file.h"
#include "core/error.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> SplitWhitespace(const std::string& s) {
  std::istringstream ss(s);
  std::vector<std::string> out;
  std::string tok;
  while (ss >> tok) out.push_back(tok);
  return out;
}

// strtod with full-token and finiteness checks (strtod accepts "nan"/"inf").
bool ParseDouble(const std::string& token, double* value) {
  if (token.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

std::string Line(int line) { return "line " + std::to_string(line); }

// A short printable excerpt of file content for an error message (the app
// promises one line; binary junk must not reach the terminal).
std::string Excerpt(const std::string& s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  return out;
}

// 17 significant digits: every double reads back bit-exactly.
std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

template <typename Derived>
std::string Row(const Eigen::MatrixBase<Derived>& m) {
  std::string s;
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) s += (s.empty() ? "" : " ") + Num(m(r, c));
  return s;
}

Eigen::Matrix<double, 3, 4> ProjectionMatrix(const Calibration& theta) {
  Eigen::Matrix<double, 3, 4> p = Eigen::Matrix<double, 3, 4>::Zero();
  p << theta.f, 0, theta.cx, 0, 0, theta.f, theta.cy, 0, 0, 0, 1, 0;
  return p;
}

void CheckNominalPinhole(const Calibration& theta, const std::string& what) {
  const std::string reason = theta.Validate();
  if (!reason.empty()) throw ConfigError(what + ": invalid calibration: " + reason);
  if (theta.xi != 0.0 || theta.k != std::array<double, 4>{0, 0, 0, 0})
    throw ConfigError(what + ": KITTI calibration files hold a pinhole camera only (xi = 0, k = 0); "
                             "store xi in calib_usm.json");
}

// theta from K [I | b] (P), the rectifying rotation and cam0_from_velo.
Calibration ThetaFromProjection(const KittiCalibFile& file, const std::string& p_key,
                                const Eigen::Matrix<double, 3, 4>& p, const Eigen::Matrix3d& rect_from_cam0,
                                const Eigen::Matrix3d& velo_r, const Eigen::Vector3d& velo_t) {
  const Eigen::Matrix3d k = p.leftCols<3>();
  const double fx = k(0, 0), fy = k(1, 1);
  const bool form_ok = k(0, 1) == 0 && k(1, 0) == 0 && k(2, 0) == 0 && k(2, 1) == 0 && k(2, 2) == 1 && fx > 0;
  if (!form_ok) throw InputError(file.path(), "key " + p_key, "not of the form K [I | b] with K = [f 0 cx; 0 f cy; 0 0 1]");
  if (std::abs(fx - fy) > 1e-9 * std::abs(fx))
    throw InputError(file.path(), "key " + p_key, "fx != fy (" + Num(fx) + " vs " + Num(fy) + "): pixels are not square");
  Calibration theta;
  theta.f = fx;
  theta.cx = k(0, 2);
  theta.cy = k(1, 2);
  theta.xi = 0.0;
  theta.k = {0, 0, 0, 0};
  const Eigen::Vector3d b = k.inverse() * p.col(3);  // baseline in the rectified frame
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = rect_from_cam0 * velo_r;
  m.col(3) = rect_from_cam0 * velo_t + b;
  theta.cam_from_lidar = Rigid3d::FromMatrix(m);
  return theta;
}

// theta of `camera` from a per-sequence/per-frame file with P2/P3 and the
// 3x4 cam0_from_velo `tr_key` (object: Tr_velo_to_cam after R0_rect;
// odometry: Tr, already rectified); the file has no image size.
Calibration ThetaFromPAndTr(const KittiCalibFile& calib, const std::string& camera, int width, int height,
                            const Eigen::Matrix3d& rect_from_cam0, const std::string& tr_key) {
  CheckKittiCamera(camera);
  const std::string p_key = camera == "02" ? "P2" : "P3";
  const auto p = calib.Matrix<3, 4>(p_key);
  const auto tr = calib.Matrix<3, 4>(tr_key);
  CheckKittiRotation(calib, tr_key, tr.leftCols<3>());
  Calibration theta = ThetaFromProjection(calib, p_key, p, rect_from_cam0, tr.leftCols<3>(), tr.col(3));
  theta.camera = camera;
  theta.width = width;
  theta.height = height;
  if (const std::string why = theta.Validate(); !why.empty())
    throw InputError(calib.path(), "key " + p_key, "invalid calibration: " + why);
  return theta;
}

int ImageSize(const KittiCalibFile& file, const std::string& key, int index) {
  const double v = file.Numbers(key, 2)[index];
  if (v < 1 || v > 1e6 || v != std::floor(v))
    throw InputError(file.path(), "key " + key, "image size must be a positive integer, got " + Num(v));
  return static_cast<int>(v);
}

}  // namespace

// ---------------------------------------------------------------------------
// KittiCalibFile

KittiCalibFile KittiCalibFile::Read(const std::string& path) { return Parse(ReadFileBytes(path), path); }

KittiCalibFile KittiCalibFile::Parse(const std::string& text, const std::string& path) {
  KittiCalibFile file;
  file.path_ = path;
  if (Trim(text).empty()) throw InputError(path, "", "empty file, expected KITTI 'key: values' lines");
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string trimmed = Trim(line);
    if (trimmed.empty()) continue;  // KITTI files may have blank lines (2011_09_28)
    const auto colon = trimmed.find(':');
    if (colon == std::string::npos || colon == 0)
      throw InputError(path, Line(number), "expected 'key: values', got '" + Excerpt(trimmed) + "'");
    const std::string key = Trim(trimmed.substr(0, colon));
    if (key.find_first_of(" \t") != std::string::npos || key.find('\0') != std::string::npos)
      throw InputError(path, Line(number), "malformed key '" + Excerpt(key) + "'");
    auto it = file.entries_.find(key);
    if (it != file.entries_.end())
      throw InputError(path, Line(number), "duplicate key " + key + " (first at line " + std::to_string(it->second.line) + ")");
    Entry e;
    e.line = number;
    e.text = Trim(trimmed.substr(colon + 1));
    e.tokens = SplitWhitespace(e.text);
    file.entries_.emplace(key, std::move(e));
  }
  return file;
}

std::vector<std::string> KittiCalibFile::Keys() const {
  std::vector<std::string> keys;
  for (const auto& kv : entries_) keys.push_back(kv.first);
  return keys;
}

const KittiCalibFile::Entry& KittiCalibFile::Find(const std::string& key) const {
  const auto it = entries_.find(key);
  if (it == entries_.end()) throw InputError(path_, "key " + key, "missing key " + key);
  return it->second;
}

std::string KittiCalibFile::Text(const std::string& key) const { return Find(key).text; }

std::vector<double> KittiCalibFile::Numbers(const std::string& key, int count) const {
  const Entry& e = Find(key);
  if (static_cast<int>(e.tokens.size()) != count)
    throw InputError(path_, Line(e.line), "key " + key + ": expected " + std::to_string(count) + " numbers, got " +
                                              std::to_string(e.tokens.size()));
  std::vector<double> values(count);
  for (int i = 0; i < count; ++i)
    if (!ParseDouble(e.tokens[i], &values[i]))
      throw InputError(path_, Line(e.line), "key " + key + ": value " + std::to_string(i + 1) + " '" +
                                                Excerpt(e.tokens[i]) + "' is not a finite number");
  return values;
}

// KITTI prints its rotations to 7 significant digits, so R^T R = I and
// det R = 1 hold to ~1e-6; 1e-4 leaves room for other tools' rounding and
// still rejects a scaled, sheared or reflected matrix (a zero matrix would
// otherwise become a 180 deg rotation through the quaternion conversion).
constexpr double kRotationTolerance = 1e-4;

void CheckKittiRotation(const KittiCalibFile& file, const std::string& key, const Eigen::Matrix3d& r) {
  const double orthonormal = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = r.determinant();
  if (!(orthonormal <= kRotationTolerance) || !(std::abs(det - 1.0) <= kRotationTolerance))
    throw InputError(file.path(), "key " + key,
                     "not a rotation matrix (max |R^T R - I| = " + Num(orthonormal) + ", det = " + Num(det) +
                         "; tolerance 1e-4)");
}

void CheckKittiCamera(const std::string& camera) {
  if (camera != "02" && camera != "03") throw ConfigError("camera must be \"02\" or \"03\", got \"" + camera + "\"");
}

// ---------------------------------------------------------------------------
// theta <-> KITTI

Calibration ThetaFromKittiRaw(const KittiCalibFile& cam_to_cam, const KittiCalibFile& velo_to_cam,
                              const std::string& camera) {
  CheckKittiCamera(camera);
  const std::string p_key = "P_rect_" + camera;
  const auto p = cam_to_cam.Matrix<3, 4>(p_key);
  const Eigen::Matrix3d r_rect = cam_to_cam.Matrix<3, 3>("R_rect_00");
  const Eigen::Matrix3d r = velo_to_cam.Matrix<3, 3>("R");
  const Eigen::Vector3d t = velo_to_cam.Matrix<3, 1>("T");
  CheckKittiRotation(cam_to_cam, "R_rect_00", r_rect);
  CheckKittiRotation(velo_to_cam, "R", r);
  Calibration theta = ThetaFromProjection(cam_to_cam, p_key, p, r_rect, r, t);
  theta.camera = camera;
  theta.width = ImageSize(cam_to_cam, "S_rect_" + camera, 0);
  theta.height = ImageSize(cam_to_cam, "S_rect_" + camera, 1);
  if (const std::string why = theta.Validate(); !why.empty())
    throw InputError(cam_to_cam.path(), "key " + p_key, "invalid calibration: " + why);
  return theta;
}

Calibration ReadKittiRawTheta(const std::string& cam_to_cam_path, const std::string& velo_to_cam_path,
                              const std::string& camera) {
  return ThetaFromKittiRaw(KittiCalibFile::Read(cam_to_cam_path), KittiCalibFile::Read(velo_to_cam_path), camera);
}

Calibration ThetaFromKittiObject(const KittiCalibFile& calib, const std::string& camera, int width, int height) {
  const Eigen::Matrix3d r_rect = calib.Matrix<3, 3>("R0_rect");
  CheckKittiRotation(calib, "R0_rect", r_rect);
  return ThetaFromPAndTr(calib, camera, width, height, r_rect, "Tr_velo_to_cam");
}

Calibration KittiPinhole(const Calibration& theta) {
  Calibration pinhole = theta;
  pinhole.f = theta.f / (1.0 + (CameraModelHasXi(theta.model) ? theta.xi : 0.0));
  pinhole.xi = 0.0;
  pinhole.k = {0, 0, 0, 0};
  return pinhole;
}

std::string KittiCamToCamText(const Calibration& theta) {
  CheckKittiCamera(theta.camera);
  CheckNominalPinhole(theta, "KittiCamToCamText");
  const Eigen::Matrix<double, 3, 4> p = ProjectionMatrix(theta);
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  const std::string size = Num(theta.width) + " " + Num(theta.height);
  std::string cam;
  cam += "calib_time: written by calica (nominal theta, rectified pinhole)\n";
  cam += "corner_dist: 0\n";
  const Eigen::Matrix3d k = p.leftCols<3>();
  for (const char* id : {"00", "01", "02", "03"}) {
    const std::string s(id);
    // The unrectified camera (S, K, D, R, T) equals the rectified one: calica
    // renders no stereo rig, and KITTI's D cannot hold xi.
    cam += "S_" + s + ": " + size + "\n";
    cam += "K_" + s + ": " + Row(k) + "\n";
    cam += "D_" + s + ": 0 0 0 0 0\n";
    cam += "R_" + s + ": " + Row(identity) + "\n";
    cam += "T_" + s + ": 0 0 0\n";
    cam += "S_rect_" + s + ": " + size + "\n";
    cam += "R_rect_" + s + ": " + Row(identity) + "\n";
    cam += "P_rect_" + s + ": " + Row(p) + "\n";
  }
  return cam;
}

std::string KittiVeloToCamText(const Calibration& theta) {
  const Eigen::Matrix<double, 3, 4> m = theta.cam_from_lidar.ToMatrix();
  std::string velo;
  velo += "calib_time: written by calica\n";
  velo += "R: " + Row(Eigen::Matrix3d(m.leftCols<3>())) + "\n";
  velo += "T: " + Row(Eigen::Vector3d(m.col(3))) + "\n";
  velo += "delta_f: 0 0\n";
  velo += "delta_c: 0 0\n";
  return velo;
}

std::string KittiImuToVeloText(const Rigid3d& velo_from_imu) {
  const Eigen::Matrix<double, 3, 4> m = velo_from_imu.ToMatrix();
  std::string s = "calib_time: written by calica\n";
  s += "R: " + Row(Eigen::Matrix3d(m.leftCols<3>())) + "\n";
  s += "T: " + Row(Eigen::Vector3d(m.col(3))) + "\n";
  return s;
}

void WriteKittiRawCalib(const std::string& dir, const Calibration& theta) {
  CheckKittiCamera(theta.camera);
  CheckNominalPinhole(theta, "WriteKittiRawCalib");
  const std::string cam = KittiCamToCamText(theta), velo = KittiVeloToCamText(theta);
  std::error_code ec;
  fs::create_directories(dir, ec);
  WriteFileAtomically((fs::path(dir) / "calib_cam_to_cam.txt").string(), cam);
  WriteFileAtomically((fs::path(dir) / "calib_velo_to_cam.txt").string(), velo);
}

void WriteKittiObjectCalib(const std::string& path, const Calibration& theta, const Rigid3d& velo_from_imu) {
  CheckNominalPinhole(theta, "WriteKittiObjectCalib");
  const std::string p = Row(ProjectionMatrix(theta));
  std::string s;
  for (int i = 0; i < 4; ++i) s += "P" + std::to_string(i) + ": " + p + "\n";
  s += "R0_rect: " + Row(Eigen::Matrix3d::Identity()) + "\n";
  s += "Tr_velo_to_cam: " + Row(theta.cam_from_lidar.ToMatrix()) + "\n";
  s += "Tr_imu_to_velo: " + Row(velo_from_imu.ToMatrix()) + "\n";
  WriteFileAtomically(path, s);
}

// ---------------------------------------------------------------------------
// Poses

std::vector<Rigid3d> ReadPoses(const std::string& path) {
  const std::string text = ReadFileBytes(path);
  if (Trim(text).empty()) throw InputError(path, "", "empty file, expected 12 numbers per line");
  std::istringstream in(text);
  std::string line;
  std::vector<Rigid3d> poses;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty()) continue;
    if (tokens.size() != 12)
      throw InputError(path, Line(number), "expected 12 numbers (3x4 world_from_lidar), got " + std::to_string(tokens.size()));
    Eigen::Matrix<double, 3, 4> m;
    for (int i = 0; i < 12; ++i) {
      double v;
      if (!ParseDouble(tokens[i], &v))
        throw InputError(path, Line(number), "value " + std::to_string(i + 1) + " '" + Excerpt(tokens[i]) + "' is not a finite number");
      m(i / 4, i % 4) = v;
    }
    const Eigen::Matrix3d r = m.leftCols<3>();
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 || r.determinant() < 0)
      throw InputError(path, Line(number), "rotation part is not a rotation matrix");
    poses.push_back(Rigid3d::FromMatrix(m));
  }
  return poses;
}

void WritePoses(const std::string& path, const std::vector<Rigid3d>& world_from_lidar) {
  std::string s;
  for (const Rigid3d& pose : world_from_lidar) s += Row(pose.ToMatrix()) + "\n";
  WriteFileAtomically(path, s);
}

OxtsRecord ReadOxtsRecord(const std::string& path) {
  const std::string text = ReadFileBytes(path);
  const auto tokens = SplitWhitespace(text);
  if (tokens.empty()) throw InputError(path, "", "empty file, expected 30 oxts values");
  if (tokens.size() != 30) throw InputError(path, Line(1), "expected 30 oxts values, got " + std::to_string(tokens.size()));
  OxtsRecord r;
  for (int i = 0; i < 30; ++i)
    if (!ParseDouble(tokens[i], &r.values[i]))
      throw InputError(path, Line(1), "value " + std::to_string(i + 1) + " '" + Excerpt(tokens[i]) + "' is not a finite number");
  return r;
}

std::vector<OxtsRecord> ReadOxtsFolder(const std::string& oxts_dir) {
  const fs::path data = fs::path(oxts_dir) / "data";
  std::error_code ec;
  if (!fs::is_directory(data, ec)) throw InputError(oxts_dir, "", "no data/ folder with oxts records");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(data))
    if (e.path().extension() == ".txt") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<OxtsRecord> records;
  for (const auto& f : files) records.push_back(ReadOxtsRecord(f));
  return records;
}

std::vector<Rigid3d> OxtsToPoses(const std::vector<OxtsRecord>& records) {
  std::vector<Rigid3d> poses;
  if (records.empty()) return poses;
  constexpr double kEarthRadius = 6378137.0;  // devkit latToScale / latlonToMercator
  const double scale = std::cos(records[0].lat_deg() * M_PI / 180.0);
  Rigid3d first_inv;
  for (size_t i = 0; i < records.size(); ++i) {
    const OxtsRecord& r = records[i];
    const Eigen::Vector3d t(scale * kEarthRadius * r.lon_deg() * M_PI / 180.0,
                            scale * kEarthRadius * std::log(std::tan(M_PI * (90.0 + r.lat_deg()) / 360.0)), r.alt_m());
    const Eigen::Quaterniond q = Eigen::AngleAxisd(r.yaw(), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(r.pitch(), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(r.roll(), Eigen::Vector3d::UnitX());
    const Rigid3d mercator_from_imu(q, t);
    if (i == 0) first_inv = mercator_from_imu.Inverse();
    poses.push_back(first_inv * mercator_from_imu);
  }
  return poses;
}

// ---------------------------------------------------------------------------
// Odometry benchmark, IMU mount, timestamps and oxts (writers of kitti-raw /
// kitti-odometry layouts).

Calibration ThetaFromKittiOdometry(const KittiCalibFile& calib, const std::string& camera, int width, int height) {
  return ThetaFromPAndTr(calib, camera, width, height, Eigen::Matrix3d::Identity(), "Tr");
}

void WriteKittiOdometryCalib(const std::string& path, const Calibration& theta) {
  CheckNominalPinhole(theta, "WriteKittiOdometryCalib");
  const std::string p = Row(ProjectionMatrix(theta));
  std::string s;
  for (int i = 0; i < 4; ++i) s += "P" + std::to_string(i) + ": " + p + "\n";
  s += "Tr: " + Row(theta.cam_from_lidar.ToMatrix()) + "\n";
  WriteFileAtomically(path, s);
}

std::string KittiTimestamp(int64_t unix_ns) {
  const int64_t seconds = unix_ns >= 0 ? unix_ns / 1000000000 : -((-unix_ns + 999999999) / 1000000000);
  const int64_t nanos = unix_ns - seconds * 1000000000;
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm utc{};
  gmtime_r(&t, &utc);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02d %02d:%02d:%02d.%09lld", utc.tm_year + 1900, utc.tm_mon + 1, utc.tm_mday,
                utc.tm_hour, utc.tm_min, utc.tm_sec, static_cast<long long>(nanos));
  return buf;
}

void WriteKittiTimestamps(const std::string& path, const std::vector<int64_t>& unix_ns) {
  std::string s;
  for (const int64_t t : unix_ns) s += KittiTimestamp(t) + "\n";
  WriteFileAtomically(path, s);
}

namespace {

// Rotation R = Rz(yaw) Ry(pitch) Rx(roll) -> (roll, pitch, yaw), the devkit's
// convention; pitch in [-pi/2, pi/2].
Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return Eigen::Vector3d(roll, pitch, yaw);
}

// Angle-axis vector of a rotation matrix (rad).
Eigen::Vector3d LogRotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

}  // namespace

std::vector<OxtsRecord> PosesToOxts(const std::vector<Rigid3d>& enu_from_imu, const std::vector<double>& times_s,
                                    const GeoOrigin& origin) {
  if (enu_from_imu.size() != times_s.size()) throw ConfigError("PosesToOxts: one time per pose needed");
  constexpr double kEarthRadius = 6378137.0;
  const size_t n = enu_from_imu.size();
  std::vector<OxtsRecord> out(n);
  if (n == 0) return out;
  const double scale = std::cos(origin.lat_deg * M_PI / 180.0);
  const double mx0 = scale * kEarthRadius * origin.lon_deg * M_PI / 180.0;
  const double my0 = scale * kEarthRadius * std::log(std::tan(M_PI * (90.0 + origin.lat_deg) / 360.0));
  const Eigen::Vector3d p0 = enu_from_imu[0].translation;
  // Central differences inside, one-sided at the ends; zero for one frame.
  auto derivative = [&](const std::function<Eigen::Vector3d(size_t)>& f, size_t i) -> Eigen::Vector3d {
    if (n < 2) return Eigen::Vector3d::Zero();
    const size_t a = i == 0 ? 0 : i - 1, b = i + 1 == n ? n - 1 : i + 1;
    const double dt = times_s[b] - times_s[a];
    return dt > 0 ? Eigen::Vector3d((f(b) - f(a)) / dt) : Eigen::Vector3d::Zero();
  };
  std::vector<Eigen::Vector3d> velocity(n);
  for (size_t i = 0; i < n; ++i) velocity[i] = derivative([&](size_t k) { return enu_from_imu[k].translation; }, i);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix3d r = enu_from_imu[i].rotation.toRotationMatrix();
    const Eigen::Vector3d p = enu_from_imu[i].translation - p0;
    const Eigen::Vector3d accel = derivative([&](size_t k) { return velocity[k]; }, i);
    Eigen::Vector3d omega = Eigen::Vector3d::Zero();  // body rates
    if (n >= 2) {
      const size_t a = i == 0 ? 0 : i - 1, b = i + 1 == n ? n - 1 : i + 1;
      const double dt = times_s[b] - times_s[a];
      if (dt > 0)
        omega = LogRotation(enu_from_imu[a].rotation.toRotationMatrix().transpose() *
                            enu_from_imu[b].rotation.toRotationMatrix()) / dt;
    }
    const Eigen::Vector3d rpy = RollPitchYaw(r);
    // Level frame of the devkit's f/l/u: the body frame rotated by yaw only.
    const Eigen::Matrix3d level = Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d v_level = level.transpose() * velocity[i];
    const Eigen::Vector3d a_body = r.transpose() * accel, a_level = level.transpose() * accel;
    const Eigen::Vector3d w_level = level.transpose() * (r * omega);
    std::array<double, 30>& v = out[i].values;
    const double mx = mx0 + p.x(), my = my0 + p.y();
    v[0] = 360.0 / M_PI * std::atan(std::exp(my / (scale * kEarthRadius))) - 90.0;  // lat
    v[1] = mx * 180.0 / (M_PI * scale * kEarthRadius);                              // lon
    v[2] = origin.alt_m + p.z();
    v[3] = rpy.x(), v[4] = rpy.y(), v[5] = rpy.z();
    v[6] = velocity[i].y(), v[7] = velocity[i].x();              // vn, ve
    v[8] = v_level.x(), v[9] = v_level.y(), v[10] = v_level.z();  // vf, vl, vu
    v[11] = a_body.x(), v[12] = a_body.y(), v[13] = a_body.z();   // ax, ay, az
    v[14] = a_level.x(), v[15] = a_level.y(), v[16] = a_level.z();  // af, al, au
    v[17] = omega.x(), v[18] = omega.y(), v[19] = omega.z();         // wx, wy, wz
    v[20] = w_level.x(), v[21] = w_level.y(), v[22] = w_level.z();   // wf, wl, wu
    v[23] = 0.0, v[24] = 0.0;                                        // posacc, velacc: exact
    v[25] = 4, v[26] = 12, v[27] = 5, v[28] = 5, v[29] = 6;          // navstat numsats posmode velmode orimode
  }
  return out;
}

void WriteOxtsRecord(const std::string& path, const OxtsRecord& record) {
  std::string s;
  for (int i = 0; i < 30; ++i) {
    if (i) s += " ";
    s += i < 25 ? Num(record.values[i]) : std::to_string(static_cast<long long>(std::llround(record.values[i])));
  }
  WriteFileAtomically(path, s + "\n");
}

const char* OxtsDataFormat() {
  return "lat:   latitude of the oxts-unit (deg)\n"
         "lon:   longitude of the oxts-unit (deg)\n"
         "alt:   altitude of the oxts-unit (m)\n"
         "roll:  roll angle (rad),    0 = level, positive = left side up,      range: -pi   .. +pi\n"
         "pitch: pitch angle (rad),   0 = level, positive = front down,        range: -pi/2 .. +pi/2\n"
         "yaw:   heading (rad),       0 = east,  positive = counter clockwise, range: -pi   .. +pi\n"
         "vn:    velocity towards north (m/s)\n"
         "ve:    velocity towards east (m/s)\n"
         "vf:    forward velocity, i.e. parallel to earth-surface (m/s)\n"
         "vl:    leftward velocity, i.e. parallel to earth-surface (m/s)\n"
         "vu:    upward velocity, i.e. perpendicular to earth-surface (m/s)\n"
         "ax:    acceleration in x, i.e. in direction of vehicle front (m/s^2)\n"
         "ay:    acceleration in y, i.e. in direction of vehicle left (m/s^2)\n"
         "az:    acceleration in z, i.e. in direction of vehicle top (m/s^2)\n"
         "af:    forward acceleration (m/s^2)\n"
         "al:    leftward acceleration (m/s^2)\n"
         "au:    upward acceleration (m/s^2)\n"
         "wx:    angular rate around x (rad/s)\n"
         "wy:    angular rate around y (rad/s)\n"
         "wz:    angular rate around z (rad/s)\n"
         "wf:    angular rate around forward axis (rad/s)\n"
         "wl:    angular rate around leftward axis (rad/s)\n"
         "wu:    angular rate around upward axis (rad/s)\n"
         "pos_accuracy:  position accuracy (north/east in m)\n"
         "vel_accuracy:  velocity accuracy (north/east in m/s)\n"
         "navstat:       navigation status (see navstat_to_string)\n"
         "numsats:       number of satellites tracked by primary GPS receiver\n"
         "posmode:       position mode of primary GPS receiver (see gps_mode_to_string)\n"
         "velmode:       velocity mode of primary GPS receiver (see gps_mode_to_string)\n"
         "orimode:       orientation mode of primary GPS receiver (see gps_mode_to_string)\n";
}

}  // namespace calica
