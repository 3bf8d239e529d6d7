// A calica sequence written in the folder layouts of other people's tools
// (DESIGN.md "Data layout"): `calica sim --layout` and `calica convert`.
//
//   calica          OUT/ = SEQ: calib_cam_to_cam.txt, calib_velo_to_cam.txt,
//                   image_02/data/N10.png, velodyne_points/data/N10.bin,
//                   depth_02/data/N10.exr                (what calica always wrote)
//   kitti-raw       OUT/DATE/calib_{cam_to_cam,velo_to_cam,imu_to_velo}.txt
//                   OUT/DATE/DATE_drive_DDDD_sync/ = SEQ:
//                     image_02/{timestamps.txt, data/N10.png}
//                     velodyne_points/{timestamps{,_start,_end}.txt, data/N10.bin}
//                     oxts/{dataformat.txt, timestamps.txt, data/N10.txt}
//                     depth_02/data/N10.exr
//   kitti-odometry  OUT/sequences/DD/ = SEQ: calib.txt (P0..P3, Tr), times.txt,
//                     image_2/N6.png, velodyne/N6.bin, depth_2/N6.exr
//                   OUT/poses/DD.txt   (camera-0 poses relative to frame 0)
// Every layout keeps calica's truth in SEQ, where KITTI tools ignore it:
// calib_usm.json, calibration_truth.csv, poses.txt (world_from_lidar),
// scene.yaml. The KITTI files are derived from those alone (times from
// calibration_truth.csv, the ego trajectory from poses.txt, the nominal
// theta from calib_usm.json as the pinhole of the same central magnification,
// the IMU mount kVeloFromImu, geodetic origin GeoOrigin()), so converting a
// sequence to another layout and back gives identical files.
// With `pcd`, each sweep is also written as PCD (x y z intensity) to
// velodyne_points/pcd/ (calica, kitti-raw) or velodyne_pcd/ (odometry).
#pragma once

#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/rigid3.h"

namespace calica {

enum class SequenceLayout { kCalica, kKittiRaw, kKittiOdometry };
// "calica", "kitti-raw", "kitti-odometry"; ConfigError naming the choices.
SequenceLayout ParseSequenceLayout(const std::string& name);
const char* SequenceLayoutName(SequenceLayout layout);

struct LayoutOptions {
  SequenceLayout layout = SequenceLayout::kCalica;
  std::string date = "2026_01_01";  // kitti-raw day folder (YYYY_MM_DD); timestamps start at its 12:00:00 UTC
  int drive = 1;                    // kitti-raw drive (0..9999) / odometry sequence (0..99)
  bool pcd = false;                 // also write PCD sweeps
  std::string Check() const;        // empty when valid, else the message naming the option
};

// The IMU mount written to calib_imu_to_velo.txt and used for oxts: KITTI's
// 2011_09_26 mount rounded to centimetres (rotation identity).
Rigid3d VeloFromImu();

// The sequence folder (what `--data` takes) that `layout` puts under `out`.
std::string SequenceFolder(const std::string& out, const LayoutOptions& options);

// Unix time [ns] of a sequence time [s] in `date` (12:00:00 UTC + t).
int64_t LayoutUnixNs(const std::string& date, double time_s);

// Writes the calica sequence at `source` (any of the three layouts, or a base
// folder holding one) under `out` in options.layout. The sequence folder is
// built beside its final place and renamed into it; an existing one is
// replaced only if it is a calica sequence. kitti-raw's day-level calib files
// are shared by the drives of a day: if they exist with other contents the
// conversion stops (InputError naming the file) before anything is written.
// `move_files` renames the frame files instead of copying them (the source is
// left incomplete; `calica sim` uses it on its own work folder).
// Throws InputError when `source` is not a calica sequence or lacks a file.
void ConvertSequence(const std::string& source, const std::string& out, const LayoutOptions& options,
                     bool move_files = false);

}  // namespace calica
