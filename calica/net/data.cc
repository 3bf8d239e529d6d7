#include "calica/net/data.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <thread>

#include "core/error.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "core/random.h"

namespace calica::net {
namespace fs = std::filesystem;

std::string DataReport::Brief() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%d frames listed; dropped: %d evaluation-only, %d without truth, %d by the SIFT gate, %d by the IoU gate; "
                "train %d frames in %d groups, validation %d frames in %d groups",
                listed, evaluation_only, no_truth, sift_dropped, iou_dropped, train_frames, train_groups, val_frames,
                val_groups);
  return buf;
}

bool IsKittiEvaluationOnly(const Dataset& dataset, const DatasetFrame& frame) {
  const std::string root = fs::weakly_canonical(dataset.root).string();
  auto ends_with = [](const std::string& s, const std::string& e) {
    return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
  };
  if (dataset.kind == DatasetKind::kKittiObject) {
    if (ends_with(root, "object/testing")) return true;
    if (ends_with(root, "object/training")) return frame.id == "000000" || frame.id == "000006";
    return false;
  }
  return frame.image_path.find("2011_09_26_drive_UNKNOWN_sync") != std::string::npos;
}

std::string FrameGroup(const Dataset& dataset, const DatasetFrame& frame) {
  if (dataset.kind == DatasetKind::kKittiObject) return dataset.root + "#" + frame.id;
  // Odometry: SEQ/image_X/NAME.png -> SEQ; raw and calica: DRIVE/image_0X/data/NAME.png -> DRIVE.
  const fs::path image_dir = fs::path(frame.image_path).parent_path();
  if (dataset.layout == "kitti-odometry") return image_dir.parent_path().string();
  return image_dir.parent_path().parent_path().string();
}

std::vector<DatasetFrame> SelectFrames(const std::vector<DatasetFrame>& frames, const std::string& range,
                                       const std::string& where) {
  if (range.empty()) return frames;
  const size_t colon = range.find(':');
  if (colon == std::string::npos) throw ConfigError(where + ": frames '" + range + "': expected A:B");
  int a = 0, b = static_cast<int>(frames.size());
  try {
    if (colon > 0) a = std::stoi(range.substr(0, colon));
    if (colon + 1 < range.size()) b = std::stoi(range.substr(colon + 1));
  } catch (const std::exception&) {
    throw ConfigError(where + ": frames '" + range + "': A and B must be integers");
  }
  if (a < 0 || b < a) throw ConfigError(where + ": frames '" + range + "': need 0 <= A <= B");
  std::vector<DatasetFrame> out;
  for (const auto& f : frames)
    if (f.index >= a && f.index < b) out.push_back(f);
  return out;
}

cv::Mat ToBgr8(const cv::Mat& image, const std::string& where) {
  if (image.depth() != CV_8U) throw InputError(where, "", "expected an 8-bit image");
  cv::Mat bgr;
  switch (image.channels()) {
    case 1: cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR); break;
    case 3: bgr = image; break;
    case 4: cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR); break;
    default: throw InputError(where, "", "expected 1, 3 or 4 channels, got " + std::to_string(image.channels()));
  }
  return bgr;
}

torch::Tensor CloudTensor(const LidarCloud& cloud) {
  torch::Tensor pts = torch::empty({static_cast<int64_t>(cloud.size()), 3});
  auto a = pts.accessor<float, 2>();
  for (size_t i = 0; i < cloud.size(); ++i) {
    a[i][0] = cloud[i].x;
    a[i][1] = cloud[i].y;
    a[i][2] = cloud[i].z;
  }
  return pts;
}

cv::Mat ReadFrameImage(const DatasetFrame& frame, const Calibration& theta) {
  return ToBgr8(ReadImage(frame.image_path, cv::Size(theta.width, theta.height)), frame.image_path);
}

BaseFrame LoadBaseFrame(const DatasetFrame& frame, const Calibration& theta0, const NetConfig& config) {
  BaseFrame b = MakeBaseFrame(ReadFrameImage(frame, theta0), CloudTensor(ReadVelodyneBin(frame.cloud_path)), theta0, config);
  b.id = frame.id;
  return b;
}

Calibration BelievedLens(const Calibration& recorded, const NetTrainConfig& train) {
  return ShiftLens(recorded, train.believed_f_offset_px, train.believed_xi_offset);
}

namespace {

// A training frame: the truth recorded the image; labels start from
// BelievedLens(truth) (the truth itself without train.believed_lens_offset).
BaseFrame LoadTrainingFrame(const DatasetFrame& frame, const NetConfig& config) {
  const Calibration& recorded = *frame.truth;
  const Calibration believed = BelievedLens(recorded, config.train);
  if (!(believed.f > 0))
    throw InputError(frame.image_path, "", "train.believed_lens_offset gives a focal length <= 0 for this frame");
  BaseFrame b = MakeBaseFrame(ReadFrameImage(frame, recorded), CloudTensor(ReadVelodyneBin(frame.cloud_path)), believed,
                              recorded, config);
  b.id = frame.id;
  return b;
}

}  // namespace

TrainData BuildTrainData(const NetConfig& config, const std::string& base_dir, bool verbose) {
  TrainData data;
  DataReport& r = data.report;
  struct Job {
    size_t dataset;
    DatasetFrame frame;
  };
  std::vector<Dataset> datasets;
  std::vector<Job> jobs;
  for (size_t si = 0; si < config.train.sources.size(); ++si) {
    const NetDataSource& src = config.train.sources[si];
    fs::path p(src.path);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    datasets.push_back(OpenDataset(p.string()));
    const Dataset& ds = datasets.back();
    const auto selected = SelectFrames(ds.frames, src.frames, "train.sources[" + std::to_string(si) + "].frames");
    for (const DatasetFrame& f : selected) {
      ++r.listed;
      if (IsKittiEvaluationOnly(ds, f)) {
        ++r.evaluation_only;
        continue;
      }
      if (!f.truth) {
        ++r.no_truth;
        continue;
      }
      jobs.push_back({si, f});
    }
  }
  // Frames load on one worker per core (PNG decode, SIFT and the blur
  // dominate; each worker runs its torch ops single-threaded). Results are
  // gated in list order, so the outcome does not depend on the scheduling.
  std::vector<std::optional<BaseFrame>> loaded(jobs.size());
  std::atomic<size_t> next{0}, done{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto worker = [&] {
    at::set_num_threads(1);
    for (size_t i = next++; i < jobs.size(); i = next++) {
      try {
        const Job& j = jobs[i];
        BaseFrame b = LoadTrainingFrame(j.frame, config);
        b.group = FrameGroup(datasets[j.dataset], j.frame);
        b.label_weight = config.train.sources[j.dataset].weight;
        b.real = datasets[j.dataset].kind != DatasetKind::kCalicaSequence;
        loaded[i] = std::move(b);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = jobs.size();
      }
      const size_t n = ++done;
      if (verbose && n % 100 == 0) std::fprintf(stderr, "calica train: %zu / %zu base frames loaded\n", n, jobs.size());
    }
  };
  const int n_threads = std::max(1, std::min<int>(static_cast<int>(std::thread::hardware_concurrency()), static_cast<int>(jobs.size())));
  const int torch_threads = at::get_num_threads();
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  at::set_num_threads(torch_threads);
  if (error) std::rethrow_exception(error);
  std::vector<BaseFrame> frames;
  for (auto& l : loaded) {
    BaseFrame& b = *l;
    if (config.gates.enabled && b.sift_keypoints < config.gates.sift_min_keypoints) {
      ++r.sift_dropped;
      continue;
    }
    if (config.gates.enabled && b.iou < config.gates.iou_min) {
      ++r.iou_dropped;
      continue;
    }
    frames.push_back(std::move(b));
  }
  // Split by group: order groups by a seeded hash, the first
  // round(val_fraction * n) go to validation (at least one train group).
  std::set<std::string> groups;
  for (const auto& b : frames) groups.insert(b.group);
  std::vector<std::pair<uint64_t, std::string>> order;
  for (const auto& g : groups) order.emplace_back(HashKey(config.train.seed, 0, 0, HashPurpose(g)), g);
  std::sort(order.begin(), order.end());
  const int n = static_cast<int>(order.size());
  int n_val = static_cast<int>(std::lround(config.train.val_fraction * n));
  if (config.train.val_fraction > 0 && n >= 2) n_val = std::max(1, n_val);
  n_val = std::min(n_val, std::max(0, n - 1));
  std::set<std::string> val_groups;
  for (int i = 0; i < n_val; ++i) val_groups.insert(order[i].second);
  for (auto& b : frames) (val_groups.count(b.group) ? data.val : data.train).push_back(std::move(b));
  r.train_frames = static_cast<int>(data.train.size());
  r.val_frames = static_cast<int>(data.val.size());
  r.val_groups = n_val;
  r.train_groups = n - n_val;
  return data;
}

LabelSchedule::LabelSchedule(const NetConfig& config, const std::vector<BaseFrame>& frames, int min_batch)
    : c_(config) {
  k_.resize(frames.size());
  int rounds = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    k_[i] = std::max(1, static_cast<int>(std::lround(frames[i].label_weight * config.labels.labels_per_frame)));
    rounds = std::max(rounds, k_[i]);
  }
  for (int r = 0; r < rounds; ++r)
    for (size_t i = 0; i < frames.size(); ++i)
      if (k_[i] > r) slots_.emplace_back(static_cast<int>(i), r);
  per_epoch_ = static_cast<int64_t>(slots_.size());
  steps_per_epoch_ = per_epoch_ / config.train.batch_size;
  if (per_epoch_ % config.train.batch_size >= min_batch) ++steps_per_epoch_;
  steps_per_epoch_ = std::max<int64_t>(1, steps_per_epoch_);
}

std::vector<std::pair<int, uint64_t>> LabelSchedule::Items(int64_t step) {
  const int64_t epoch = step / steps_per_epoch_;
  if (epoch != perm_epoch_) {
    perm_.resize(per_epoch_);
    std::vector<std::pair<uint64_t, int64_t>> keyed(per_epoch_);
    for (int64_t i = 0; i < per_epoch_; ++i) keyed[i] = {HashKey(c_.train.seed, epoch, i, HashPurpose("order")), i};
    std::sort(keyed.begin(), keyed.end());
    for (int64_t i = 0; i < per_epoch_; ++i) perm_[i] = keyed[i].second;
    perm_epoch_ = epoch;
  }
  std::vector<std::pair<int, uint64_t>> items;
  const int64_t begin = (step % steps_per_epoch_) * c_.train.batch_size;
  for (int64_t j = begin; j < std::min(per_epoch_, begin + c_.train.batch_size); ++j) {
    const auto [frame, round] = slots_[perm_[j]];
    const int64_t label = epoch * k_[frame] + round;
    items.emplace_back(frame, HashKey(c_.train.seed, frame, label, HashPurpose("label")));
  }
  return items;
}

}  // namespace calica::net
