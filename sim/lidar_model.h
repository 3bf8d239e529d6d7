// Spinning multi-beam Lidar models (Velodyne-like), loaded from per-laser
// tables in assets/lidars/<name>.yaml (degrees in the files, radians here).
//
// Firing model: one revolution has `columns_per_revolution` firing instants
// (columns). Lasers are grouped in `num_blocks` blocks; column c fires every
// laser of block (c mod num_blocks). So the rays of one sweep are
//   sum over columns c of |block(c mod num_blocks)|
// (NumRaysPerSweep()); e.g. the HDL-64E table: 4167 columns x 32 lasers =
// 133 344 rays, upper and lower blocks alternating, a 0.0864 deg azimuth step
// between columns and 0.173 deg between two firings of the same laser.
//
// Column geometry in the Lidar frame (x forward, y left, z up): the head
// turns clockwise seen from above, starting behind the vehicle:
//   azimuth(c) = pi - 2 pi (c + 0.5) / columns_per_revolution   (+ laser offset)
// and fires at time_offset(c) = -azimuth(c) / (2 pi rotation_hz) relative to
// the sweep's reference time, at which the head faces forward (azimuth 0),
// as KITTI triggers its cameras. Laser direction: (cos e cos a, cos e sin a, sin e).
// All lasers fire from the Lidar origin (per-laser origin offsets of a few cm
// are not modelled).
#pragma once

#include <string>
#include <vector>

namespace calica {

struct LidarLaser {
  double elevation_rad = 0.0;       // above the x-y plane, positive up
  double azimuth_offset_rad = 0.0;  // added to the column azimuth
  int block = 0;                    // firing block, in [0, num_blocks)
};

struct LidarModel {
  std::string name;
  std::vector<LidarLaser> lasers;  // index = laser id (ring) in the output
  int columns_per_revolution = 0;
  int num_blocks = 1;
  double rotation_hz = 10.0;
  double min_range_m = 0.9;   // returns closer than this are dropped
  double max_range_m = 120.0; // no return beyond this
  double range_noise_sigma_m = 0.02;
  // Return-energy model (see lidar.h): a return is detected iff
  // rho_eff * cos_term / r^2 >= min_energy [1/m^2].
  double min_energy = 4.0e-6;
  double attenuation_per_m = 0.004;  // reflectance *= exp(-attenuation_per_m * r)
  double retro_gain = 3.0;           // rho_eff = min(1, retro_gain * rho) for retro-reflective materials
  double random_dropout = 0.0;       // probability of losing a detectable return (noise on only)

  // Empty when valid, else the first problem, naming the field.
  std::string Check() const;
  // Lasers of each block, in table order.
  std::vector<std::vector<int>> BlockLasers() const;
  // Rays per sweep (see above); the exact output point count is this minus
  // the rays without a return (lidar.h: LidarSweep counters).
  long NumRaysPerSweep() const;
};

// Loads a table; throws InputError (path, line, reason) on a malformed file
// (a well-formed file whose model fails Check() included).
LidarModel LoadLidarModel(const std::string& path);

// `name_or_path`: a file path ending in .yaml, or a table name looked up as
// <assets>/lidars/<name>.yaml, where <assets> is $CALICA_ASSETS_DIR if set,
// else the source tree's assets/ folder. Names shipped: hdl64e (default,
// KITTI), hdl32e, vlp16, os1_128.
LidarModel LidarModelByName(const std::string& name_or_path);
std::string LidarAssetsDir();

}  // namespace calica
