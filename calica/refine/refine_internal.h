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

// Coordinate descent of IntensityNid over (ln g, pitch, yaw, roll) around
// `from` (xi, t held); *nid: the NID at the returned theta.
Calibration NidDescent(const std::vector<RefineFrame>& frames, const Calibration& from, const RefineOptions& o, double* nid);

}  // namespace calica::refine_internal
