// theta as JSON (calib_usm.json, --believed files, results, reports) and the
// per-frame truth table calibration_truth.csv. Formats: DESIGN.md "Data layout".
//
//   {"camera": "02", "width": 1242, "height": 375, "f": 1067.9, "xi": 0.48,
//    "cx": 609.6, "cy": 172.9, "k": [0, 0, 0, 0],
//    "cam_from_lidar": {"q": [w, x, y, z], "t": [x, y, z]}}
//
// That is a USM theta (no "model" key: every calib_usm.json of a USM camera
// reads and writes as it always has). Another model of the camera-model
// table carries its name and no "xi"; "k" holds its coefficients
// (CameraModelDistortionInfo):
//   {"camera": "02", "width": 1242, "height": 375, "model": "KANNALA_BRANDT",
//    "f": 400, "cx": 620.5, "cy": 187, "k": [k1, k2, k3, k4], "cam_from_lidar": ...}
// A "model": "USM" key is accepted on reading.
//
// Units: f, cx, cy in pixels, t in metres, q a unit quaternion (w first).
// Readers throw InputError naming the file and the key ("key cam_from_lidar.q")
// or the line; numbers are written with round-trip precision.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"

namespace calica {

// Keys in DESIGN.md order. `theta` must be valid (Calibration::Validate);
// throws ConfigError otherwise (JSON cannot hold NaN).
nlohmann::ordered_json CalibrationToJson(const Calibration& theta);
// A rigid transform as {"q": [w, x, y, z], "t": [x, y, z]} (cam_from_lidar's form).
nlohmann::ordered_json RigidToJson(const Rigid3d& b_from_a);
// `path` and `where` (a key prefix such as "frames[3].believed") only name
// the place in error messages. "k" is optional (default 0); the quaternion
// must have unit norm to 1e-6 and is then normalised (one within 4 ulp of unit
// norm is kept as written, so that a theta written and read back is bit-identical).
Calibration CalibrationFromJson(const nlohmann::json& j, const std::string& path, const std::string& where = "");

Calibration ReadCalibUsmJson(const std::string& path);
void WriteCalibUsmJson(const std::string& path, const Calibration& theta);

// ComputeErrors' result with DESIGN.md's error keys, in this order:
// rot_axis_mean_deg, rot_geodesic_deg, trans_axis_mean_m, trans_norm_m,
// f_err_px, xi_err, field_rms_px, overlay_rms_px (RESULT.json, report.json).
nlohmann::ordered_json CalibrationErrorsToJson(const CalibrationErrors& e);

// Sums of CalibrationErrors over samples (the per-axis vectors included).
struct CalibrationErrorSums {
  CalibrationErrors sum;
  int n = 0;
  void Add(const CalibrationErrors& e);
  CalibrationErrors Mean() const;  // element-wise; all zero without a sample
  // The means under CalibrationErrorsToJson's keys, set in *j (null without a sample).
  void WriteMeans(nlohmann::ordered_json* j) const;
};

// One row of calibration_truth.csv:
//   frame,time_s,f,xi,cx,cy,qw,qx,qy,qz,tx,ty,tz
// camera, width, height and k are not in the table; the reader takes them from
// `nominal` (the sequence's calib_usm.json).
struct TruthRow {
  int frame = 0;
  double time_s = 0;
  Calibration theta;
};
inline constexpr const char* kTruthCsvHeader = "frame,time_s,f,xi,cx,cy,qw,qx,qy,qz,tx,ty,tz";
std::vector<TruthRow> ReadCalibrationTruthCsv(const std::string& path, const Calibration& nominal);
void WriteCalibrationTruthCsv(const std::string& path, const std::vector<TruthRow>& rows);

}  // namespace calica
