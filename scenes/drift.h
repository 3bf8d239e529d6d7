// Drift profiles: the true calibration theta(t) of a sequence around its
// nominal theta0, the ground truth the validator scores.
//
// A deviation is d = (df [px], dxi, r [rad], t [m]) in the correction
// convention of core/calibration.h, r a rotation vector (axis * angle, camera
// frame; at these angles its components equal roll, pitch, yaw to second order):
//   f* = f0 + df,  xi* = xi0 + dxi,
//   cam_from_lidar* = delta * cam_from_lidar0,  delta = (QuaternionFromRotationVector(r), t),
// so `CorrectionBetween(theta0, theta*(frame))` gives back (df, dxi, delta).
// A profile is a sum of components, each a function of the frame index:
//   random-walk  per-parameter rates [unit / sqrt(s)], Gaussian increments
//                reflected at the limits;
//   thermal      A * sin(2 pi t / period + phase): mostly f, a little
//                rotation (per-axis weights and phase from the seed);
//   shock        a step of the given magnitudes at `frame` (a pothole),
//                rotation about a seeded axis, translation along a seeded
//                direction;
//   ramp         a linear change from 0 at start_frame to the magnitudes at
//                end_frame, constant after.
// The sum is clamped to `limits` per parameter (per axis for r and t; xi*
// also stays >= 0). Defaults lie within the paper's ranges (f +-100 px,
// xi +-0.48, R +-2 deg per axis, t +-0.2 m per axis). Every random choice
// comes from RandomStream(seed, frame, component, purpose): same spec and
// seed -> identical theta(t), whatever frames are asked for and in which order.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/theta_tangent.h"

namespace calica {

// Magnitudes of one parameter group: f [px], xi, rotation [deg], translation [m].
struct DriftMagnitudes {
  double f_px = 0.0;
  double xi = 0.0;
  double rot_deg = 0.0;
  double trans_m = 0.0;
};

// One row each in the drift-kind table of scenes/drift.cc (which lists the
// files a new kind touches).
enum class DriftKind { kRandomWalk, kThermal, kShock, kRamp };
const char* DriftKindName(DriftKind kind);  // "random-walk", "thermal", "shock", "ramp"
const std::vector<DriftKind>& AllDriftKinds();  // in enum order

struct DriftComponent {
  DriftKind kind = DriftKind::kRandomWalk;
  // random-walk: rates per sqrt(second); thermal: amplitudes; shock / ramp:
  // the size of the step / of the change.
  DriftMagnitudes magnitude;
  double period_s = 60.0;  // thermal
  int frame = -1;          // shock: the frame of the step (-1: frames / 2)
  int start_frame = 0;     // ramp
  int end_frame = -1;      // ramp (-1: the last frame)
};

struct DriftSpec {
  std::string name = "none";  // for reports: the profile name or file
  std::vector<DriftComponent> components;
  DriftMagnitudes limits{100.0, 0.48, 2.0, 0.2};
};

// The default component of a kind (the magnitudes used by a bare name).
DriftComponent DefaultDriftComponent(DriftKind kind);

// "none", a kind name, a sum of kind names ("thermal+shock"), or a YAML file
// (ending in .yaml/.yml):
//   limits: {f_px: 100, xi: 0.48, rot_deg: 2, trans_m: 0.2}
//   components:
//     - {profile: shock, frame: 40, f_px: 20, xi: 0.0, rot_deg: 1.5, trans_m: 0.08}
//     - {profile: thermal, period_s: 60, f_px: 25, rot_deg: 0.15}
// Unknown names: ConfigError; bad files: InputError naming file, line, key.
DriftSpec LoadDriftSpec(const std::string& name_or_yaml_path);
DriftSpec ParseDriftSpec(const std::string& yaml_text, const std::string& source);
std::string DriftSpecYaml(const DriftSpec& spec);

// The deviation of a frame from theta0: df, dxi, rotation vector [rad], t [m]
// (core/theta_tangent.h).
using DriftDeviation = ThetaTangent;

// Deviations of frames 0 .. frames-1 (frame i at time i * period_s).
std::vector<DriftDeviation> EvaluateDrift(const DriftSpec& spec, const Calibration& theta0, int frames,
                                          double period_s, uint64_t seed);
// The true calibration of each frame: ApplyCorrection(theta0, deviation).
std::vector<Calibration> DriftedCalibrations(const DriftSpec& spec, const Calibration& theta0, int frames,
                                             double period_s, uint64_t seed);

}  // namespace calica
