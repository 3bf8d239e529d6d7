// A refinement (calica/refine/refine.h) as the tracker's measurement in the
// loop (validation/runner.cc): what enters the filter and how often each
// frame's data enter it.
#pragma once

#include "calica/refine/refine.h"
#include "calica/tracker/prediction.h"
#include "core/calibration.h"
#include "validation/suite.h"

namespace calica {

// How many solves each frame's data enter (>= 1): window / every where the
// windows overlap (every < window), else 1; 1 with refinement off. The loop
// multiplies the measurement's covariance by it, so that each frame counts
// once, and the tracker's outlier reset waits ceil(reuse) times as many
// windows.
double RefineReuse(const RefineLoop& loop);

// A refinement as a tracker measurement (tracker.h: z = CorrectionBetween
// of the belief and the measured theta, R from the sigmas). A group the
// window did not observe gets a sigma of 1e3 (rad, m, px, -): the tracker's
// uncertainty gate leaves that group alone. The full covariance goes with
// it, in the tracker's tangent at the belief (TangentCovariance), times
// `reuse` (RefineReuse).
Prediction MeasurementFromRefine(const RefineResult& r, const Calibration& belief, double reuse);

}  // namespace calica
