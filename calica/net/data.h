// Training data: base frames from calica sequences and KITTI folders
// (core/dataset.h), the build-time gates, and the split (internal; torch).
//
// Split: 80:20 (train.val_fraction) by group, never by frame. A group is a
// sequence or KITTI raw drive folder. The KITTI object benchmark does not say
// which drive a frame came from, so there each frame is its own group.
// KITTI evaluation-only frames (../shared/data/kitti/SPLITS.md) are never
// loaded for training.
#pragma once

#include <string>
#include <vector>

#include "calica/net/net.h"
#include "core/dataset.h"
#include "core/point_cloud_io.h"

namespace calica::net {

struct DataReport {
  int listed = 0, evaluation_only = 0, no_truth = 0, sift_dropped = 0, iou_dropped = 0;
  int train_frames = 0, val_frames = 0, train_groups = 0, val_groups = 0;
  std::string Brief() const;
};

struct TrainData {
  std::vector<BaseFrame> train, val;
  DataReport report;
};

// SPLITS.md: object/testing (all), object/training 000000 and 000006, the raw
// drive 2011_09_26_drive_UNKNOWN_sync.
bool IsKittiEvaluationOnly(const Dataset& dataset, const DatasetFrame& frame);
// Split unit of a frame (see above).
std::string FrameGroup(const Dataset& dataset, const DatasetFrame& frame);
// "A:B" (half-open; either side may be empty) applied to a frame list.
std::vector<DatasetFrame> SelectFrames(const std::vector<DatasetFrame>& frames, const std::string& range,
                                       const std::string& where);

// An 8-bit image with 1, 3 or 4 channels as 3-channel BGR (InputError naming
// `where` for another depth or channel count).
cv::Mat ToBgr8(const cv::Mat& image, const std::string& where);
// The frame's image at theta's size (ReadImage's size check), as ToBgr8.
cv::Mat ReadFrameImage(const DatasetFrame& frame, const Calibration& theta);
// [N, 3] float32 positions of a Lidar cloud.
torch::Tensor CloudTensor(const LidarCloud& cloud);

// Reads image and cloud and prepares the base frame with theta0 (InputError
// for unreadable files or an image whose size differs from theta0's).
BaseFrame LoadBaseFrame(const DatasetFrame& frame, const Calibration& theta0, const NetConfig& config);
// The believed lens of a training frame recorded with `recorded`: f and xi
// moved by train.believed_lens_offset (xi clamped at 0), extrinsics as recorded.
Calibration BelievedLens(const Calibration& recorded, const NetTrainConfig& train);

// All sources of config.train (relative paths resolved against base_dir),
// gated (when config.gates.enabled) and split.
TrainData BuildTrainData(const NetConfig& config, const std::string& base_dir, bool verbose);

}  // namespace calica::net
