// The calibration set theta of DESIGN.md and the correction/error conventions.
//
//   theta = (model, f, xi, cx, cy, k1 k2 p1 p2, cam_from_lidar)
//   model: a row of the camera-model table (core/camera_models.h); USM (the
//   net's model) by default. f, cx, cy mean the same for every model (its
//   params start [f, cx, cy]); xi exists for USM only (0 otherwise); k holds
//   the model's distortion coefficients (kDistortionInfo says which).
//   believed theta_b, true theta*:
//     cam_from_lidar* = delta * cam_from_lidar_b   (delta on the camera side)
//     df = f* - f_b,  dxi = xi* - xi_b
//   errors: E = cam_from_lidar_pred * (cam_from_lidar*)^-1
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "core/camera_models.h"
#include "core/rigid3.h"

namespace calica {

// The domain of every theta calica reads, writes or predicts (Validate()).
// Image sides up to 16384 px (the scene reader's bound); f up to 1e5 px (a
// 16384 px image at f = 1e5 spans 9 deg: beyond any lens here). xi up to 3:
// the USM needs xi >= 0, and xi > 1 already images more than a hemisphere
// (fisheye calibrations with the Mei model give xi of about 1-2), so a larger
// value is a typo or a corrupt file, not a lens.
inline constexpr int kMaxImageSidePx = 16384;
inline constexpr double kMaxFocalPx = 1e5;
inline constexpr double kMaxXi = 3.0;

struct Calibration {
  std::string camera = "02";  // KITTI camera id
  CameraModelId model = CameraModelId::kUsm;
  int width = 1242;
  int height = 375;
  double f = 721.5377;
  double xi = 0.0;
  double cx = 609.5593;
  double cy = 172.854;
  // The model's distortion coefficients, unused ones 0 (USM and
  // PINHOLE_RADTAN: k1 k2 p1 p2; KANNALA_BRANDT: k1 k2 k3 k4).
  std::array<double, 4> k = {0, 0, 0, 0};
  Rigid3d cam_from_lidar;

  // The model's parameter vector (AssembleCameraParams); entries past
  // CameraModelNumParams(model) are 0.
  CameraParams Params() const;
  // The reverse: f, cx, cy, xi (USM) and k from a vector of `model`'s layout.
  void SetParams(const double* params);
  // [f, cx, cy, xi, k1, k2, p1, p2]: the USM-only paths (the net, its
  // labels, tests of the USM); aborts unless model is USM.
  std::array<double, UsmModel::kNumParams> UsmParams() const;
  std::optional<Eigen::Vector2d> ProjectLidarPoint(const Eigen::Vector3d& point_in_lidar) const;
  bool InImage(const Eigen::Vector2d& uv) const {
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
  }
  // Empty when valid, else the reason: a model outside the table, a
  // non-finite value, a quaternion of norm off 1 by more than 1e-6, f
  // outside (0, kMaxFocalPx], xi outside [0, kMaxXi] (USM) or not 0 (other
  // models), a k beyond the model's kNumDistortion not 0, an image side
  // outside [1, kMaxImageSidePx].
  std::string Validate() const;
};

// What the network predicts: theta* = Apply(theta_b, correction). dxi only
// applies to models with xi (USM); for the others xi stays 0.
struct Correction {
  double df = 0.0;
  double dxi = 0.0;
  Rigid3d delta;  // cam_from_lidar* = delta * cam_from_lidar_b
};

Calibration ApplyCorrection(const Calibration& believed, const Correction& correction);
// The correction that takes `believed` to `truth` (intrinsics other than f, xi
// are taken from truth).
Correction CorrectionBetween(const Calibration& believed, const Calibration& truth);

// Uniform deviation ranges (the paper's label ranges by default).
struct DeviationRanges {
  double f_px = 100.0;
  double xi = 0.48;
  double rot_deg = 2.0;  // per axis (roll, pitch, yaw of delta)
  double trans_m = 0.2;  // per axis
  std::string Check() const;  // empty when valid
};

// Draws a correction uniformly within the ranges: df, dxi, each Euler angle
// and each translation component independently. `key` selects the stream
// (see random.h: HashKey(seed, frame, index, purpose)).
Correction SampleDeviation(const DeviationRanges& ranges, uint64_t key);
// SampleDeviation with dxi reflected (dxi -> -dxi) where xi0 + dxi would be
// negative, so the deviated xi stays >= 0 and |dxi| within the range.
Correction SampleDeviationFrom(const DeviationRanges& ranges, double xi0, uint64_t key);

struct CalibrationErrors {
  double rot_geodesic_deg = 0;
  Eigen::Vector3d rot_axis_deg = Eigen::Vector3d::Zero();  // |roll|, |pitch|, |yaw| of E
  double rot_axis_mean_deg = 0;
  double trans_norm_m = 0;
  Eigen::Vector3d trans_axis_m = Eigen::Vector3d::Zero();  // |t_E| per axis
  double trans_axis_mean_m = 0;
  double f_err_px = 0;
  double xi_err = 0;
  // Image-space errors (DESIGN.md): on a 33 x 13 grid of pixels spanning the
  // true image, corners included. field_rms_px: each pixel unprojected with
  // the true intrinsics, projected with the predicted ones (intrinsics alone).
  // overlay_rms_px: the points at 10 m and 30 m along those unit rays, taken
  // to the Lidar frame with the true cam_from_lidar and projected with the
  // whole predicted theta. RMS displacement [px]; points that do not project
  // are skipped; the image diagonal when none projects (never NaN).
  double field_rms_px = 0;
  double overlay_rms_px = 0;
};

CalibrationErrors ComputeErrors(const Calibration& predicted, const Calibration& truth);
// The image-space part of ComputeErrors alone; overlay_rms_px may be
// nullptr (the field alone: the tracker's flag, the scoring's).
void ImageSpaceErrors(const Calibration& predicted, const Calibration& truth, double* field_rms_px,
                      double* overlay_rms_px);

}  // namespace calica
