// A single-pass estimate of theta with its uncertainty and gates: what the
// temporal tracker (tracker.h) takes. CaLiCaNet's Predictor
// (calica/net/predictor.h) makes it; so do the validator's stand-in
// predictors. Torch-free.
//
// Uncertainty. The log-variance head gives, per parameter group, ln of the
// expected squared error in label-range units (calica/net/net.h, model.cc's NLL):
//   [0] the scale output s (ln of the centre-magnification ratio g_true/g_b
//       over labels.scale_range, g = f / (1 + xi)),
//   [1] dxi / ranges.xi,
//   [2] the geodesic rotation angle / ranges.rot_deg (in radians),
//   [3] the per-axis translation / ranges.trans_m (mean over the 3 axes).
// Physical 1-sigma values (first-order propagation, s and dxi independent;
// u_k the model's calibration factors, uncertainty.sigma_scale, 1 unless
// `calica train --fit-sigma` fitted them):
//   sigma_ln_g    = u_scale * exp(lv0 / 2) * scale_range
//   sigma_xi      = u_xi * exp(lv1 / 2) * ranges.xi
//   f = g * (1 + xi) with g = g_b * exp(s * scale_range), so
//   sigma_f_px^2  = (f * sigma_ln_g)^2 + (g * sigma_xi)^2,
//   cov(f, xi)    = g * sigma_xi^2          (corr_f_xi = cov / (sigma_f sigma_xi))
//   sigma_rot_rad = u_rot * exp(lv2 / 2) * ranges.rot_deg * pi / 180   (RMS geodesic angle;
//                   per axis divide by sqrt(3) for an isotropic error)
//   sigma_trans_m = u_trans * exp(lv3 / 2) * ranges.trans_m            (per axis)
// For a model variant that does not predict a group (model.variant
// "intrinsic" / "extrinsic") that group's correction is zero and its sigmas
// are meaningless; predicts_intrinsics / predicts_extrinsics say so.
#pragma once

#include <Eigen/Core>

#include "core/calibration.h"

namespace calica {

struct Prediction {
  Calibration believed;    // the theta the depth image was built with
  // believed -> predicted exactly: predicted = ApplyCorrection(believed,
  // correction); a predicted xi below 0 is projected onto xi = 0 at the
  // predicted centre magnification f / (1 + xi) (CorrectionFromOutputs;
  // DESIGN.md: xi < 0 is outside the USM).
  Correction correction;
  Calibration predicted;
  bool predicts_intrinsics = true, predicts_extrinsics = true;

  // Predicted 1-sigma, physical units (see the header comment).
  double sigma_f_px = 0, sigma_xi = 0, corr_f_xi = 0;
  double sigma_ln_g = 0;      // of the centre magnification g = f / (1 + xi)
  double sigma_rot_rad = 0;   // RMS geodesic angle
  double sigma_trans_m = 0;   // per axis

  // Optional: the estimate's full covariance over the tangent (df, dxi, w, v)
  // of core/theta_tangent.h at `predicted` [px, -, rad, m], where the
  // estimator has one whose groups are correlated (the geometric
  // refinement: xi with t_z, rotation with translation). The tracker then
  // takes the correlations from it and the per-axis sigmas from its
  // diagonal; a coordinate with zero variance (a group the estimator held)
  // takes the sigmas above. Without it (has_covariance false) the groups
  // are independent.
  bool has_covariance = false;
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();

  // Depth gates of the model's config (NetGateConfig). With gates.enabled =
  // false nothing is measured (0) and both pass.
  int sift_keypoints = 0;
  double iou = 0;
  bool passed_sift = true, passed_iou = true;
  bool passed_gates() const { return passed_sift && passed_iou; }

  // The caller has evidence independent of this prediction that the mount
  // has stepped (the validator's refinement loop: the net saw a rotation
  // jump and the refinement started from the net's theta confirmed it). A
  // rotation or translation group that fails the outlier test is then reset
  // and updated at once instead of after TrackerOptions::outlier_reset_frames
  // outliers running. The intrinsics keep their own test: a rotation jump is
  // no evidence that the lens changed.
  bool confirmed_step = false;

  double prep_ms = 0;  // input preparation (SIFT, IoU, depth image)
  double net_ms = 0;   // forward pass + decoding (the first call of a Predictor
                       // runs an untimed warm-up pass first: kernel selection)
};

}  // namespace calica
