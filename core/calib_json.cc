#include "core/calib_json.h"

#include <cerrno>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"

namespace calica {

namespace {

// A quaternion as read, unit to double precision: one whose norm is within
// 4 ulp of 1 was written from a unit quaternion and is kept bit for bit
// (normalising it again may change its last bits, so a theta written and
// read back would differ from the one that was written); others normalised.
Eigen::Quaterniond UnitAsWritten(const Eigen::Quaterniond& q) {
  if (std::abs(q.squaredNorm() - 1.0) <= 4 * std::numeric_limits<double>::epsilon()) return q;
  return q.normalized();
}

using Json = nlohmann::json;

std::string KeyName(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

const Json& Member(const Json& j, const std::string& key, const std::string& path, const std::string& where) {
  if (!j.is_object()) throw InputError(path, "key " + (where.empty() ? "(root)" : where), "expected a JSON object");
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(path, "key " + KeyName(where, key), "missing key " + KeyName(where, key));
  return *it;
}

double Number(const Json& j, const std::string& name, const std::string& path) {
  if (!j.is_number()) throw InputError(path, "key " + name, name + " must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw InputError(path, "key " + name, name + " must be finite");
  return v;
}

template <size_t N>
std::array<double, N> Numbers(const Json& j, const std::string& name, const std::string& path) {
  if (!j.is_array() || j.size() != N)
    throw InputError(path, "key " + name, name + " must be an array of " + std::to_string(N) + " numbers");
  std::array<double, N> out;
  for (size_t i = 0; i < N; ++i) out[i] = Number(j[i], name + "[" + std::to_string(i) + "]", path);
  return out;
}

int PositiveInt(const Json& j, const std::string& name, const std::string& path) {
  if (!j.is_number_integer() || j.get<int64_t>() <= 0 || j.get<int64_t>() > (1 << 20))
    throw InputError(path, "key " + name, name + " must be a positive integer");
  return j.get<int>();
}

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

}  // namespace

nlohmann::ordered_json RigidToJson(const Rigid3d& b_from_a) {
  const Eigen::Quaterniond& q = b_from_a.rotation;
  const Eigen::Vector3d& t = b_from_a.translation;
  nlohmann::ordered_json j;
  j["q"] = {q.w(), q.x(), q.y(), q.z()};
  j["t"] = {t.x(), t.y(), t.z()};
  return j;
}

nlohmann::ordered_json CalibrationToJson(const Calibration& theta) {
  const std::string reason = theta.Validate();
  if (!reason.empty()) throw ConfigError("cannot write calibration as JSON: " + reason);
  nlohmann::ordered_json j;
  j["camera"] = theta.camera;
  j["width"] = theta.width;
  j["height"] = theta.height;
  const bool usm = theta.model == CameraModelId::kUsm;
  if (!usm) j["model"] = CameraModelName(theta.model);
  j["f"] = theta.f;
  if (usm) j["xi"] = theta.xi;
  j["cx"] = theta.cx;
  j["cy"] = theta.cy;
  j["k"] = {theta.k[0], theta.k[1], theta.k[2], theta.k[3]};
  j["cam_from_lidar"] = RigidToJson(theta.cam_from_lidar);
  return j;
}

Calibration CalibrationFromJson(const Json& j, const std::string& path, const std::string& where) {
  Calibration theta;
  const Json& camera = Member(j, "camera", path, where);
  if (!camera.is_string()) throw InputError(path, "key " + KeyName(where, "camera"), "camera must be a string such as \"02\"");
  theta.camera = camera.get<std::string>();
  theta.width = PositiveInt(Member(j, "width", path, where), KeyName(where, "width"), path);
  theta.height = PositiveInt(Member(j, "height", path, where), KeyName(where, "height"), path);
  if (j.contains("model")) {
    const Json& model = j["model"];
    const auto id = model.is_string() ? CameraModelFromName(model.get<std::string>()) : std::nullopt;
    if (!id)
      throw InputError(path, "key " + KeyName(where, "model"), "model must be one of: " + CameraModelNames());
    theta.model = *id;
  }
  const bool has_xi = CameraModelHasXi(theta.model);
  if (!has_xi && j.contains("xi"))
    throw InputError(path, "key " + KeyName(where, "xi"),
                     "camera model " + CameraModelName(theta.model) + " has no xi (only USM has)");
  for (const char* key : {"f", "xi", "cx", "cy"}) {
    if (!has_xi && std::string(key) == "xi") continue;
    const double v = Number(Member(j, key, path, where), KeyName(where, key), path);
    if (std::string(key) == "f") theta.f = v;
    if (std::string(key) == "xi") theta.xi = v;
    if (std::string(key) == "cx") theta.cx = v;
    if (std::string(key) == "cy") theta.cy = v;
  }
  if (!(theta.f > 0)) throw InputError(path, "key " + KeyName(where, "f"), "f must be > 0");
  if (theta.xi < 0) throw InputError(path, "key " + KeyName(where, "xi"), "xi must be >= 0");
  if (j.contains("k")) theta.k = Numbers<4>(j["k"], KeyName(where, "k"), path);
  const std::string ext = KeyName(where, "cam_from_lidar");
  const Json& e = Member(j, "cam_from_lidar", path, where);
  const auto q = Numbers<4>(Member(e, "q", path, ext), ext + ".q", path);
  const auto t = Numbers<3>(Member(e, "t", path, ext), ext + ".t", path);
  const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  if (std::abs(quat.norm() - 1.0) > 1e-6)
    throw InputError(path, "key " + ext + ".q", "quaternion [w, x, y, z] must have unit norm (got " + Num(quat.norm()) + ")");
  theta.cam_from_lidar.rotation = UnitAsWritten(quat);
  theta.cam_from_lidar.translation = Eigen::Vector3d(t[0], t[1], t[2]);
  // The domain bounds (xi, f, image size) of core/calibration.h.
  if (const std::string why = theta.Validate(); !why.empty())
    throw InputError(path, where.empty() ? "" : "key " + where, "invalid calibration: " + why);
  return theta;
}

Calibration ReadCalibUsmJson(const std::string& path) {
  const std::string text = ReadFileBytes(path);
  if (Trim(text).empty()) throw InputError(path, "", "empty file, expected a calibration JSON object");
  return CalibrationFromJson(ParseJsonStrict(text, path), path);
}

void WriteCalibUsmJson(const std::string& path, const Calibration& theta) {
  WriteFileAtomically(path, CalibrationToJson(theta).dump(2) + "\n");
}

std::vector<TruthRow> ReadCalibrationTruthCsv(const std::string& path, const Calibration& nominal) {
  const std::string text = ReadFileBytes(path);
  if (Trim(text).empty()) throw InputError(path, "", "empty file, expected header " + std::string(kTruthCsvHeader));
  std::istringstream in(text);
  std::string line;
  int number = 0;
  std::vector<std::string> columns;
  std::vector<TruthRow> rows;
  while (std::getline(in, line)) {
    ++number;
    line = Trim(line);
    if (line.empty()) continue;
    if (columns.empty()) {
      if (line != kTruthCsvHeader)
        throw InputError(path, "line " + std::to_string(number), "expected header " + std::string(kTruthCsvHeader));
      columns = SplitComma(line);
      continue;
    }
    const auto cells = SplitComma(line);
    if (cells.size() != columns.size())
      throw InputError(path, "line " + std::to_string(number),
                       "expected " + std::to_string(columns.size()) + " values, got " + std::to_string(cells.size()));
    double v[13];
    for (size_t i = 0; i < 13; ++i) {
      const std::string cell = Trim(cells[i]);
      char* end = nullptr;
      errno = 0;
      v[i] = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size() || errno == ERANGE || !std::isfinite(v[i]))
        throw InputError(path, "line " + std::to_string(number),
                         "column " + columns[i] + ": '" + cell.substr(0, 40) + "' is not a finite number");
    }
    TruthRow row;
    if (v[0] != std::floor(v[0]) || v[0] < 0 || v[0] > 1e9)
      throw InputError(path, "line " + std::to_string(number), "column frame: must be a non-negative integer");
    row.frame = static_cast<int>(v[0]);
    row.time_s = v[1];
    row.theta = nominal;
    row.theta.f = v[2];
    row.theta.xi = v[3];
    row.theta.cx = v[4];
    row.theta.cy = v[5];
    const Eigen::Quaterniond q(v[6], v[7], v[8], v[9]);
    if (std::abs(q.norm() - 1.0) > 1e-6)
      throw InputError(path, "line " + std::to_string(number), "columns qw..qz: quaternion must have unit norm");
    row.theta.cam_from_lidar.rotation = UnitAsWritten(q);
    row.theta.cam_from_lidar.translation = Eigen::Vector3d(v[10], v[11], v[12]);
    const std::string reason = row.theta.Validate();
    if (!reason.empty()) throw InputError(path, "line " + std::to_string(number), reason);
    rows.push_back(row);
  }
  if (columns.empty()) throw InputError(path, "", "missing header");
  return rows;
}

void WriteCalibrationTruthCsv(const std::string& path, const std::vector<TruthRow>& rows) {
  std::string s = std::string(kTruthCsvHeader) + "\n";
  for (const TruthRow& r : rows) {
    const std::string reason = r.theta.Validate();
    if (!reason.empty() || !std::isfinite(r.time_s))
      throw ConfigError("cannot write " + path + ": frame " + std::to_string(r.frame) + ": " +
                        (reason.empty() ? "non-finite time" : reason));
    const Eigen::Quaterniond& q = r.theta.cam_from_lidar.rotation;
    const Eigen::Vector3d& t = r.theta.cam_from_lidar.translation;
    const double v[] = {r.time_s, r.theta.f, r.theta.xi, r.theta.cx, r.theta.cy, q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()};
    s += std::to_string(r.frame);
    for (double x : v) s += "," + Num(x);
    s += "\n";
  }
  WriteFileAtomically(path, s);
}

nlohmann::ordered_json CalibrationErrorsToJson(const CalibrationErrors& e) {
  return {{"rot_axis_mean_deg", e.rot_axis_mean_deg}, {"rot_geodesic_deg", e.rot_geodesic_deg},
          {"trans_axis_mean_m", e.trans_axis_mean_m}, {"trans_norm_m", e.trans_norm_m},
          {"f_err_px", e.f_err_px},                   {"xi_err", e.xi_err},
          {"field_rms_px", e.field_rms_px},           {"overlay_rms_px", e.overlay_rms_px}};
}

void CalibrationErrorSums::Add(const CalibrationErrors& e) {
  sum.rot_geodesic_deg += e.rot_geodesic_deg;
  sum.rot_axis_deg += e.rot_axis_deg;
  sum.rot_axis_mean_deg += e.rot_axis_mean_deg;
  sum.trans_norm_m += e.trans_norm_m;
  sum.trans_axis_m += e.trans_axis_m;
  sum.trans_axis_mean_m += e.trans_axis_mean_m;
  sum.f_err_px += e.f_err_px;
  sum.xi_err += e.xi_err;
  sum.field_rms_px += e.field_rms_px;
  sum.overlay_rms_px += e.overlay_rms_px;
  ++n;
}

CalibrationErrors CalibrationErrorSums::Mean() const {
  if (n == 0) return CalibrationErrors();
  CalibrationErrors m = sum;
  m.rot_geodesic_deg /= n, m.rot_axis_deg /= n, m.rot_axis_mean_deg /= n;
  m.trans_norm_m /= n, m.trans_axis_m /= n, m.trans_axis_mean_m /= n;
  m.f_err_px /= n, m.xi_err /= n, m.field_rms_px /= n, m.overlay_rms_px /= n;
  return m;
}

void CalibrationErrorSums::WriteMeans(nlohmann::ordered_json* j) const {
  const nlohmann::ordered_json means = CalibrationErrorsToJson(Mean());
  for (const auto& [key, value] : means.items()) (*j)[key] = n ? value : nlohmann::ordered_json(nullptr);
}

}  // namespace calica
