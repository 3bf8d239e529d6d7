// Dataset folders: what a path is, and its frames.
//
// Recognised layouts (DESIGN.md "Data layout", KITTI devkit):
//  - calica sequence: calib_usm.json (+ KITTI raw layout, calibration_truth.csv);
//  - KITTI raw drive: <day>_drive_NNNN_sync/ with image_0X/data/*.png and
//    velodyne_points/data/*.bin; calib_*.txt in the folder or its parent day;
//  - KITTI raw day: a folder with calib_cam_to_cam.txt and/or *_sync drives;
//  - KITTI object split: calib/, image_2/ (image_3/), velodyne/.
// Frames are the file stems present for both image and cloud, in name order.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"

namespace calica {

enum class DatasetKind { kCalicaSequence, kKittiRawDrive, kKittiRawDay, kKittiObject };
const char* DatasetKindName(DatasetKind kind);  // "calica_sequence", "kitti_raw_drive", ...

struct DatasetFrame {
  int index = 0;            // position in the dataset's frame list
  std::string id;           // file stem, e.g. "0000000001" or "000114"
  std::string image_path;
  std::string cloud_path;   // KITTI .bin
  // The folder's nominal theta for this frame (calib_usm.json or the KITTI
  // files); what a calibrator believes without --believed.
  Calibration nominal;
  // The known true theta: calibration_truth.csv row of a sequence, the KITTI
  // calibration (xi = 0) for KITTI; nullopt when unknown.
  std::optional<Calibration> truth;
};

struct Dataset {
  DatasetKind kind = DatasetKind::kCalicaSequence;
  std::string root;
  std::string camera = "02";
  std::vector<DatasetFrame> frames;
};

// nullopt when `path` is none of the layouts (or not a folder).
std::optional<DatasetKind> DetectDataset(const std::string& path);

// Detects and lists; throws InputError if `path` is not a recognised folder
// or a calibration file it needs is missing or malformed (naming that file).
// `camera` is "02" or "03".
Dataset OpenDataset(const std::string& path, const std::string& camera = "02");

}  // namespace calica
