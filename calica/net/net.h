// CaLiCaNet in libtorch: the model, the loss and the label generation.
// Internal header of calica_net (includes torch); the public, torch-free
// entry points are train.h, calibrate.h and bench.h.
//
// Tensors: images [B, 3, H, W] float (normalised, see kRgbMean/kRgbStd),
// depth [B, 1, H, W] = range / max_depth_m in [0, 1], 0 where no point.
// Labels (the correction of DESIGN.md, believed -> true):
//   df [px], dxi, q = delta's rotation (w, x, y, z), t = delta's translation [m].
// The network works in "label-range units": dxi / xi, t / trans_m, rotation
// angle / rot_rad; the heads output those and CorrectionFromOutputs scales back.
//
// Intrinsics: f and xi are strongly coupled in the USM (near the centre the
// image scale is g = f / (1 + xi)), and df in pixels means a different image
// change for a 721 px and a 1443 px lens. The net therefore predicts the
// change of the centre magnification relative to the believed lens,
// s = ln(g_true / g_believed) / scale_range, and dxi; df follows from the
// believed theta, which is always known (it built the depth image):
//   f_true = f_b * exp(s * scale_range) * (1 + xi_b + dxi) / (1 + xi_b).
#pragma once

#include <opencv2/core.hpp>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "calica/net/config.h"
#include "core/calibration.h"

namespace calica::net {

inline constexpr float kRgbMean = 0.45f;
inline constexpr float kRgbStd = 0.25f;

// Module names of a shared-trunk BatchNorm and of its depth-branch twin
// (model.modality_bn): tensor names read "...<kBatchNormName>.<tensor>" and
// "...<kDepthBatchNormName>.<tensor>".
inline constexpr const char* kBatchNormName = "bn";
inline constexpr const char* kDepthBatchNormName = "bn_depth";
// ".<name>.": how a module name appears inside a tensor name.
inline std::string NamePart(const char* module_name) { return std::string(".") + module_name + "."; }

// ---------------------------------------------------------------------------
// Model.

struct Outputs {
  torch::Tensor f_n, xi_n;   // [B]: scale s (see "Intrinsics" above) and dxi / xi range
  torch::Tensor q;           // [B, 4] unit quaternion (w, x, y, z)
  torch::Tensor t_n;         // [B, 3] in label-range units
  torch::Tensor log_var;     // [B, 4]: f, xi, rotation, translation (range units)
};

class ProcessGroup;

class CalicaNetImpl : public torch::nn::Module {
 public:
  explicit CalicaNetImpl(const NetConfig& config);
  Outputs forward(const torch::Tensor& rgb, const torch::Tensor& depth);
  const NetConfig& config() const { return config_; }
  // Applies the freeze_* switches (requires_grad = false on that branch).
  void ApplyFreezing();
  // Data-parallel training (calica/net/distributed.h): every BatchNorm in
  // training mode normalises with the statistics of the whole group's batch
  // (SyncBatchNorm); null: per process, as BatchNorm2d does.
  void SynchroniseBatchNorm(ProcessGroup* group);

 private:
  NetConfig config_;
  torch::nn::Sequential rgb_stem_{nullptr}, depth_stem_{nullptr};
  torch::nn::ModuleList trunk_{nullptr}, depth_trunk_{nullptr};  // depth_trunk_ only without sharing
  torch::nn::Sequential rgb_reduce_{nullptr}, depth_reduce_{nullptr};
  torch::nn::PReLU corr_act_{nullptr};
  // model.corr_fine: the cost volume one trunk stage earlier (twice the
  // resolution); fine_blocks_ = trunk blocks before it, -1 without it.
  int fine_blocks_ = -1;
  torch::nn::PReLU corr_fine_act_{nullptr};
  torch::nn::Sequential corr_fine_reduce_{nullptr};
  torch::nn::Sequential head_{nullptr};
  torch::nn::Linear out_intr_{nullptr}, out_rot_{nullptr}, out_trans_{nullptr}, out_logvar_{nullptr};
};
TORCH_MODULE(CalicaNet);

// LCCNet-style correlation: for each displacement (dy, dx) in [-d, d]^2 the
// channel mean of a(y, x) * b(y + dy, x + dx) (zero outside): [B, (2d+1)^2, H, W].
torch::Tensor Correlation(const torch::Tensor& a, const torch::Tensor& b, int max_disp);

// ---------------------------------------------------------------------------
// Loss.

struct Targets {
  torch::Tensor f_n, xi_n;  // [B]: scale s and dxi / xi range
  torch::Tensor q;          // [B, 4]
  torch::Tensor t_n;        // [B, 3]
};

struct LossTerms {
  torch::Tensor total, lf, lxi, lq, lt, nll;  // scalars
};

// Geodesic angle [rad] of a * b^-1 for unit quaternions [B, 4] (sign-invariant,
// smooth at 0 through a 1e-12 floor inside the norm).
torch::Tensor QuaternionDistance(const torch::Tensor& a, const torch::Tensor& b);
// Gaussian NLL of a squared error e2 with predicted log-variance s:
// 0.5 * (exp(-s) * e2 + s), elementwise.
torch::Tensor GaussianNll(const torch::Tensor& e2, const torch::Tensor& log_var);
LossTerms ComputeLoss(const Outputs& out, const Targets& target, const NetConfig& config);

// ---------------------------------------------------------------------------
// Geometry in torch (float32, any device). `theta` must have the resolution of
// the tensors (see ScaleCalibration).

// theta of a camera scaled to width x height (square pixels kept: scale
// width / theta.width, vertical centring crop/pad for the aspect difference).
Calibration ScaleCalibration(const Calibration& theta, int width, int height);

// USM projection of points [N, 3] (camera frame): uv [N, 2] and valid [N] (bool).
std::pair<torch::Tensor, torch::Tensor> ProjectUsm(const torch::Tensor& points_in_cam, const Calibration& theta);
// Unit rays [H, W, 3] of every pixel of theta's image and validity [H, W].
std::pair<torch::Tensor, torch::Tensor> PixelRays(const Calibration& theta, torch::Device device = torch::kCPU);

// Re-samples `image` [C, Hs, Ws] taken with `source` so that it looks taken
// with `target` (same pose): for every target pixel, unproject with target,
// project with source, bilinear sample. Returns the image [C, H, W] and the
// valid mask [1, H, W] (1 where the source pixel existed).
// With source_from_target, the target camera is also turned: the target
// rays are rotated into the source camera before projecting (a pure
// rotation needs no depth).
std::pair<torch::Tensor, torch::Tensor> ResampleImage(const torch::Tensor& image, const Calibration& source,
                                                      const Calibration& target,
                                                      const Eigen::Quaterniond& source_from_target = Eigen::Quaterniond::Identity());

// b_from_a applied to points [N, 3].
torch::Tensor TransformPoints(const torch::Tensor& points, const Rigid3d& b_from_a);

// Depth image [1, H, W] of camera-frame points projected with theta: the
// nearest point per pixel (scatter "amin" over the range |X|); value = range
// (or camera z if z_depth) in metres, 0 where no point.
torch::Tensor RenderDepth(const torch::Tensor& points_in_cam, const Calibration& theta, bool z_depth = false);

// ---------------------------------------------------------------------------
// Label generation.

// A base frame, prepared once at data-set build time.
struct BaseFrame {
  std::string group;           // sequence / drive (split unit)
  std::string id;              // frame id
  Calibration theta0;          // true theta of the frame at full resolution
  torch::Tensor image;         // [3, Hs, Ws] float [0, 1], band-limited for the net resolution
  Calibration image_theta;     // the recorded lens (theta0's by default) scaled to the stored image
  torch::Tensor points_in_cam; // [N, 3]: theta0.cam_from_lidar * cloud (points that can reach the image)
  int sift_keypoints = 0;
  double iou = 0;
  // With labels.fov_mask: CommonFovMask of theta0 ([1, H, W] at the net's
  // resolution), the mask of every sample whose believed intrinsics are theta0's.
  torch::Tensor fov_mask;
  // Labels per epoch relative to labels.labels_per_frame (its source's
  // train.sources[].weight).
  double label_weight = 1.0;
  bool real = false;  // from a KITTI folder (the domain `--fit-sigma` reports)
};

// image: 8-bit BGR (OpenCV) at theta0's resolution; cloud: [N, 3] Lidar frame.
BaseFrame MakeBaseFrame(const cv::Mat& image_bgr, const torch::Tensor& cloud_in_lidar, const Calibration& theta0,
                        const NetConfig& config);
// A frame whose image was taken with `recorded` (same size and extrinsics as
// theta0; other f, xi, cx, cy, k) while labels start from theta0: every
// sample re-samples the image from the recorded lens (image_theta), so a
// recorded lens wider than every truth of the label ranges leaves no black
// border in any sample (train.believed_lens_offset). The stored image keeps
// at least the net's resolution at the believed lens's centre magnification
// f / (1 + xi).
BaseFrame MakeBaseFrame(const cv::Mat& image_bgr, const torch::Tensor& cloud_in_lidar, const Calibration& theta0,
                        const Calibration& recorded, const NetConfig& config);

// The frame a camera mirrored about its principal point's column sees
// (labels.mirror_probability): the stored image mirrored about
// image_theta.cx (linear between columns, black beyond the image) and the
// points mirrored in the camera frame (x -> -x). The lenses, the fov mask
// (to the image's asymmetry about cx, inside the mask's border band) and
// the gates' numbers are the frame's.
BaseFrame MirrorBaseFrame(const BaseFrame& base);

struct Sample {
  torch::Tensor rgb;    // [3, H, W] normalised
  torch::Tensor depth;  // [1, H, W] range / max_depth_m
  torch::Tensor valid;  // [1, H, W] image valid area
  Correction label;     // believed (theta0) -> true (deviated)
  Calibration believed, truth;  // full resolution
};

// The pixels of the net-resolution believed camera that every truth within
// the label ranges sees inside the base frame's image ([1, H, W], 1 / 0): the
// AND of the re-sampling's valid masks over the corners of the ranges (f
// +-f_px; xi from max(0, xi - xi_range) to xi + xi_range, as DrawDeviation
// reflects it) combined with the identity and the 8 corners of the rig
// rotation (labels.rig_rot_deg). Depends on the believed intrinsics only, so
// training and inference blank the same pixels, whatever the label.
torch::Tensor CommonFovMask(const BaseFrame& base, const Calibration& believed, const NetConfig& config);

// The deviation of label `key`: SampleDeviation within the ranges, with dxi
// reflected (dxi -> -dxi) where theta0.xi + dxi would be negative, so the
// true xi stays >= 0 (KITTI: xi0 = 0) and |dxi| stays within the range.
Correction DrawDeviation(const NetConfig& config, const Calibration& theta0, uint64_t key);
// The network input for `believed` of a frame whose true theta is theta0 + c:
// the image re-sampled to the true intrinsics, the cloud misaligned by the
// true extrinsics and projected with the believed theta0.
//
// With rig_rotation R (labels.rig_rot_deg), the whole rig is turned: the image
// is re-sampled as seen from the camera turned by R (R = turned_from_recorded),
// believed and truth get cam_from_lidar premultiplied by R, and the label is
// CorrectionBetween of those (the deviation conjugated by R: same angle and
// translation length).
Sample MakeSample(const BaseFrame& base, const Correction& c, const NetConfig& config,
                  const Eigen::Quaterniond& rig_rotation = Eigen::Quaterniond::Identity());
// The loop's protocol (labels.loop_fraction): the image as recorded (truth =
// base.theta0, the image only scaled and, with a rig rotation R, turned), the
// believed theta deviated: believed = ApplyCorrection(theta0, c), both
// cam_from_lidar premultiplied by R. The label is CorrectionBetween(believed,
// truth) (c's inverse, conjugated by R), the depth image is rendered with the
// believed lens and extrinsics: what `calibrate --inject-into believed`, the
// tracker and a car give the net. MakeSample with believed and truth swapped.
Sample MakeLoopSample(const BaseFrame& base, const Correction& c, const NetConfig& config,
                      const Eigen::Quaterniond& rig_rotation = Eigen::Quaterniond::Identity());
// Whether label `key` is drawn in the loop's protocol (labels.loop_fraction).
bool DrawLoopLabel(const NetConfig& config, uint64_t key);
// theta with f moved by df and xi by dxi, xi clamped at 0 (the believed lens
// of train.believed_lens_offset and of labels.believed_jitter).
Calibration ShiftLens(const Calibration& theta, double df, double dxi);
// The believed lens of label `key` (labels.believed_jitter): theta0 shifted
// by uniform draws within the jitter; theta0 itself when the jitter is 0.
Calibration DrawBelievedLens(const NetConfig& config, const Calibration& theta0, uint64_t key);
// `base` with its labels starting from `lens` instead of base.theta0: shares
// base's tensors, and drops the fov_mask cache (made for base.theta0's lens)
// when the lens differs.
BaseFrame WithBelievedLens(const BaseFrame& base, const Calibration& lens);
// The rig rotation of label `key`: Euler XYZ angles uniform in
// +-labels.rig_rot_deg (identity when that is 0).
Eigen::Quaterniond DrawRigRotation(const NetConfig& config, uint64_t key);
// Inference: build the BaseFrame with theta0 = the believed theta and call
// MakeSample with a zero correction (the image is then only scaled).

// The general form: a frame recorded with base.theta0, made to look as if its
// true theta were `truth`, seen through `believed`. The image is re-sampled
// from base.theta0's to truth's intrinsics; the points go into the believed
// camera as believed.cam_from_lidar * truth.cam_from_lidar^-1 (the Lidar frame
// re-labelled so that truth's extrinsics hold) and are projected with
// believed. label = CorrectionBetween(believed, truth). MakeSample(base, c)
// is this with truth = ApplyCorrection(base.theta0, c), believed = theta0.
Sample MakeSampleBetween(const BaseFrame& base, const Calibration& truth, const Calibration& believed,
                         const NetConfig& config);

// believed[i] is the theta label i starts from (the scale target needs f, xi).
Targets TargetsFromLabels(const std::vector<Correction>& labels, const std::vector<Calibration>& believed,
                          const NetConfig& config);
// Physical correction of batch element i, whose believed theta is `believed`.
// A predicted xi below 0 (outside the USM, DESIGN.md; the net can step there
// from a pinhole belief, and no label does: DrawDeviation keeps every true
// xi >= 0) is projected onto xi = 0 at the predicted centre magnification
// f / (1 + xi), the quantity the scale head predicts, so f is not moved by
// the part of dxi that the projection removes. project_xi = false: the raw
// map along the net's output (what the predictor's sigmas linearise).
Correction CorrectionFromOutputs(const Outputs& out, int64_t i, const Calibration& believed, const NetConfig& config,
                                 bool project_xi = true);
// The scale target s of a correction c from `believed` (see "Intrinsics").
double ScaleTarget(const Correction& c, const Calibration& believed, const NetConfig& config);

// Depth-gate helpers. IoU between the valid mask [1,H,W] and the Lidar
// coverage (per column, the rows between the first and last point).
double CoverageIou(const torch::Tensor& depth, const torch::Tensor& valid);
int CountSiftKeypoints(const cv::Mat& image_bgr);

}  // namespace calica::net
