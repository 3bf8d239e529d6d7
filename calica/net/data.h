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

// The labels of each training step: a seeded permutation of the epoch's
// (frame, label) pairs, so every pair is seen once per epoch and label k of
// step s depends only on (train.seed, s, k) (--resume repeats the batches).
// Frame i has k_i = max(1, round(label_weight_i * labels.labels_per_frame))
// labels per epoch (train.sources[].weight), each with a key of its own
// (fresh deviations every epoch). Pairs are numbered round by round (round r
// holds the frames with k_i > r), which with equal weights is
// pair = r * n_frames + frame.
class LabelSchedule {
 public:
  // `min_batch`: an epoch's last, partial batch with fewer labels is
  // skipped (data-parallel runs need a label per rank; 1 keeps every batch).
  LabelSchedule(const NetConfig& config, const std::vector<BaseFrame>& frames, int min_batch = 1);
  int64_t steps_per_epoch() const { return steps_per_epoch_; }
  int64_t labels_per_epoch() const { return per_epoch_; }
  // (frame index, label key) of step `step`'s labels.
  std::vector<std::pair<int, uint64_t>> Items(int64_t step);

 private:
  const NetConfig& c_;
  std::vector<int> k_;
  std::vector<std::pair<int, int>> slots_;  // (frame, round)
  int64_t per_epoch_ = 0, steps_per_epoch_ = 1, perm_epoch_ = -1;
  std::vector<int64_t> perm_;
};

// All sources of config.train (relative paths resolved against base_dir),
// gated (when config.gates.enabled) and split.
TrainData BuildTrainData(const NetConfig& config, const std::string& base_dir, bool verbose);

}  // namespace calica::net
