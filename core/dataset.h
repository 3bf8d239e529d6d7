// Dataset folders: what a path is, and its frames.
//
// Recognised layouts (DESIGN.md "Data layout", KITTI devkits):
//  - calica sequence: calib_usm.json and calibration_truth.csv (calica's
//    truth) beside the frames of one of three file layouts:
//      calica          SEQ/{calib_*.txt, image_02/data, velodyne_points/data}
//      kitti-raw       DATE/DATE_drive_NNNN_sync/ with calib_*.txt in DATE/
//      kitti-odometry  sequences/NN/{calib.txt, times.txt, image_2, velodyne}
//  - KITTI raw drive: <day>_drive_NNNN_sync/ with image_0X/data/*.png and
//    velodyne_points/data/*.bin; calib_*.txt in the folder or its parent day;
//  - KITTI raw day: a folder with calib_cam_to_cam.txt and/or *_sync drives
//    (a drive that carries calica's truth keeps it);
//  - KITTI odometry sequence: calib.txt, image_2/ (image_3/), velodyne/;
//  - KITTI object split: calib/, image_2/ (image_3/), velodyne/;
//  - a KITTI raw base (YYYY_MM_DD/ day folders) or odometry base
//    (sequences/NN/) holding exactly one drive or sequence opens as that one.
// Frames are the file stems present for both image and cloud, in name order.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/rigid3.h"

namespace calica {

enum class DatasetKind { kCalicaSequence, kKittiRawDrive, kKittiRawDay, kKittiOdometry, kKittiObject };
const char* DatasetKindName(DatasetKind kind);  // "calica_sequence", "kitti_raw_drive", ...

struct DatasetFrame {
  int index = 0;            // position in the dataset's frame list
  std::string id;           // file stem, e.g. "0000000001" or "000114"
  std::string image_path;
  std::string cloud_path;   // KITTI .bin
  std::string depth_path;   // calica's true depth EXR of the frame; empty if none
  // The folder's nominal theta for this frame (calib_usm.json or the KITTI
  // files); what a calibrator believes without --believed.
  Calibration nominal;
  // The known true theta: calibration_truth.csv row of a sequence, the KITTI
  // calibration (xi = 0) for KITTI; nullopt when unknown.
  std::optional<Calibration> truth;
  // The rig's pose (poses.txt's world_from_lidar, row i for frame i) where
  // the folder has one (calica sequences); nullopt otherwise.
  std::optional<Rigid3d> world_from_lidar;
};

struct Dataset {
  DatasetKind kind = DatasetKind::kCalicaSequence;
  std::string root;         // the folder opened (a base resolves to its one member)
  // File layout: "calica", "kitti-raw", "kitti-odometry" or "kitti-object".
  std::string layout = "calica";
  std::string camera = "02";
  std::vector<DatasetFrame> frames;
};

// nullopt when `path` is none of the layouts (or not a folder). A base folder
// is detected as the kind of its one member.
std::optional<DatasetKind> DetectDataset(const std::string& path);
// The single drive or sequence folder inside a KITTI raw or odometry base
// folder; `path` itself when it is not a base. Throws InputError for a base
// with several members (naming them) so that the user picks one.
std::string ResolveDatasetFolder(const std::string& path);

// Detects and lists; throws InputError if `path` is not a recognised folder
// or a calibration file it needs is missing or malformed (naming that file).
// `camera` is "02" or "03".
Dataset OpenDataset(const std::string& path, const std::string& camera = "02");

}  // namespace calica
