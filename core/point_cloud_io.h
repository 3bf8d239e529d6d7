// Lidar point clouds: KITTI Velodyne .bin, PCD and PLY (read by calica's own
// strict parsers, written through PCL).
//
// A LidarCloud holds points in the Lidar frame (x forward, y left, z up) in
// metres, with the reflectance in [0, 1] as KITTI stores it. Every reader
// rejects NaN/Inf (InputError naming the file and point index), so no NaN
// enters the pipeline from a file. Writers are atomic (temporary + rename).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace calica {

struct LidarPoint {
  float x = 0, y = 0, z = 0;  // [m], Lidar frame
  float reflectance = 0;      // KITTI: [0, 1]
  Eigen::Vector3d position() const { return Eigen::Vector3d(x, y, z); }
};
using LidarCloud = std::vector<LidarPoint>;

// KITTI .bin: N x (float32 x, y, z, reflectance), little-endian, no header.
// Throws InputError for an unreadable or empty file, a size that is not a
// multiple of 16 bytes (naming the size), or a non-finite value (naming the
// point index).
LidarCloud ReadVelodyneBin(const std::string& path);
// Number of points from the file size alone (same size checks, no NaN check).
size_t VelodyneBinPointCount(const std::string& path);
void WriteVelodyneBin(const std::string& path, const LidarCloud& cloud);

// PCD / PLY with fields x y z intensity (pcl::PointXYZI; intensity holds the
// reflectance). PCD is written binary, PLY binary little-endian.
// Readers: x, y, z (float or double, any order) are required, intensity is
// optional (any numeric type, converted to float as is; absent -> 0), other
// fields are skipped. PCD: DATA ascii, binary and binary_compressed (LZF);
// POINTS must equal WIDTH*HEIGHT and be > 0. PLY: format ascii,
// binary_little_endian and binary_big_endian 1.0; element vertex must be the
// first element (later ones, e.g. face, are ignored) and has no list
// properties; element vertex 0 reads as an empty cloud. A header or data that
// disagrees with the file (too few bytes, values or lines), an unknown header
// line, or a non-finite x/y/z/intensity is an InputError naming the line or
// byte; nothing larger than the file is allocated on the header's word.
LidarCloud ReadPcd(const std::string& path);
void WritePcd(const std::string& path, const LidarCloud& cloud);
LidarCloud ReadPly(const std::string& path);
void WritePly(const std::string& path, const LidarCloud& cloud);

// Dispatch on the extension (.bin, .pcd, .ply); InputError for others.
LidarCloud ReadPointCloud(const std::string& path);

}  // namespace calica
