// Pieces of Refine() that its three files share (refine.cc: the solve;
// refine_frame.cc: RefineFrame construction; refine_intensity.cc: the
// intensity cue). Not part of the API.
#pragma once

#include <vector>

#include "calica/refine/refine.h"
#include "core/calibration.h"

namespace calica::refine_internal {

// Angle [rad] between a line direction `angle` and the centre direction of
// orientation bin `bin` (bins are kRefineOrientationBins equal sectors of
// [0, pi)), modulo pi: in [0, pi/2].
double AngleToBin(double angle, int bin);

// The orientation bin whose centre is nearest to the direction (dx, dy).
int NearestBin(double dx, double dy);

// The edge residuals [px] of frame `fi` on pyramid level `level` at
// x = (omega[3], t[3], g, xi) around `base` (omega: a rotation applied on the
// camera side after base's; base gives cx, cy, k and the size; the bins taken
// at base), and their Jacobian d r / d x (row-major, 8 per residual): the
// solve's analytic one, or with `autodiff` Ceres' Jets through the camera
// model's templates. For the test that checks one against the other.
void EdgeResiduals(const std::vector<RefineFrame>& frames, size_t fi, int level, const Calibration& base, const double* x,
                   bool autodiff, std::vector<double>* residuals, std::vector<double>* jacobian);

// Coordinate descent of IntensityNid over (ln g, pitch, yaw, roll) around
// `from` (xi, t held); *nid: the NID at the returned theta.
Calibration NidDescent(const std::vector<RefineFrame>& frames, const Calibration& from, const RefineOptions& o, double* nid);

}  // namespace calica::refine_internal
