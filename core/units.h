// Angle constants shared by every layer. Angles inside calica are radians;
// degrees appear only at the edges (files, reports, command-line options,
// scene YAML), converted with these two factors.
#pragma once

namespace calica {

inline constexpr double kPi = 3.14159265358979323846;  // the same double as M_PI
inline constexpr double kRadPerDeg = kPi / 180.0;       // degrees -> radians
inline constexpr double kDegPerRad = 180.0 / kPi;       // radians -> degrees

}  // namespace calica
