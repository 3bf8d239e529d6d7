// CaLiCaNet configuration (one YAML file: model, loss, labels, gates, training).
//
// Every field has a default; `Check()` returns the first problem naming the
// option ("loss.lq: must be >= loss.lt ..."), and LoadNetConfig turns it into
// a ConfigError naming the file. Units: pixels, radians inside, but the YAML
// takes the label ranges in degrees (`labels.rot_deg`) as DESIGN.md asks of
// user-facing numbers.
#pragma once

#include <string>
#include <vector>

#include "core/calibration.h"

namespace calica {

struct NetModelConfig {
  int resnet_depth = 18;        // 18, 34 or 50
  double width = 0.25;          // channel multiplier of the ResNet (64,128,256,512 at 1.0)
  int input_width = 320;        // network input size [px]; frames are scaled (square pixels)
  int input_height = 96;
  int trunk_stages = 3;         // ResNet stages used before the correlation (1..4)
  int corr_max_disp = 3;        // correlation window: (2d+1)^2 displacements
  // A second cost volume on the features of the stage before the last (twice
  // the resolution: 1/8 of the input with trunk_stages 3), reduced to the
  // coarse grid and fed to the head beside the first. Needs trunk_stages >= 2.
  bool corr_fine = false;
  int head_channels = 64;       // conv channels after the cost volume
  int fc_width = 256;
  int pool_h = 2, pool_w = 4;   // adaptive average pooling before the regressors
  bool share_weights = true;    // Siamese trunk (paper); false = two trunks
  // With share_weights: the shared trunk keeps one set of BatchNorm
  // statistics per modality (convolutions and PReLUs stay shared), so that
  // train and eval mode compute the same function. false: one set of
  // running statistics, a blend of the RGB and the depth features' (eval
  // mode then differs from training; measured in MODEL_CARD.md). LoadModel
  // reads a file without depth BatchNorms as false.
  bool modality_bn = true;
  bool freeze_rgb = false;      // ablation: RGB branch not trained
  bool freeze_depth = false;    // ablation: depth branch not trained
  std::string variant = "full"; // full | intrinsic | extrinsic (isolated networks)
  bool predicts_intrinsics() const { return variant != "extrinsic"; }
  bool predicts_extrinsics() const { return variant != "intrinsic"; }
};

struct NetLossConfig {
  double lf = 1.0, lxi = 1.0, lq = 2.0, lt = 1.0;  // paper: lq >= lt
  double nll = 0.1;         // weight of the Gaussian NLL (log-variance head)
  double smooth_l1_beta = 0.1;  // in label-range units
};

struct NetLabelConfig {
  DeviationRanges ranges;   // f_px, xi, rot_deg, trans_m
  double max_depth_m = 80.0;  // depth channel = depth / max_depth_m (0 = no point)
  int labels_per_frame = 8;   // labels drawn per base frame and epoch
  // Unit of the net's scale output: ln(g_true / g_believed), g = f / (1 + xi)
  // the centre magnification (see net.h, "Intrinsics").
  double scale_range = 0.25;
  // Per label, the whole rig is turned by a random camera rotation (Euler
  // angles uniform in +-rig_rot_deg [deg], in [0, 10]): the image is
  // re-sampled through the rotation (exact for any depth) and believed and
  // true extrinsics turn with it, so that the depth image's place in the
  // frame does not give the deviation away. 0 = off.
  double rig_rot_deg = 0.0;
  // The outer margin [net input px] of the image blanked in every sample,
  // training and inference alike, so that the black wedges a rig rotation's
  // re-sampling leaves at the borders (whose shape is the rotation) are not
  // seen. A turn of r deg moves the border by about g * r * kRadPerDeg
  // [px], g = f / (1 + xi) at net resolution (~190 px for the training rigs
  // at 320 px wide: ~5 px for 1.5 deg). >= 0 and less than half the smaller
  // input side; 0 = off.
  int image_margin_px = 0;
  // true: the image is blanked outside the pixels that stay inside the
  // recorded camera's view for every truth within the label ranges (f, xi
  // and the rig rotation; net.h CommonFovMask), a mask that depends on the
  // believed camera only, so that the borders the re-sampling to a wider true
  // camera leaves (whose size is df and dxi) are never seen. false = off
  // (the shipped model; measured in MODEL_CARD.md "Known flaw").
  bool fov_mask = false;
  // Per label, the believed lens is the frame's believed lens moved by f
  // uniform in +-believed_jitter_f_px [px, 0..500] and xi uniform in
  // +-believed_jitter_xi [0..1] (xi clamped at 0) before the deviation is
  // drawn around it (DrawBelievedLens), so that no training sequence has one
  // believed lens to learn from its scenes. Needs frames rendered wider by
  // the jitter too (make-train-data.sh WIDE=1, train.believed_lens_offset).
  // 0 = off (the shipped model; measured in MODEL_CARD.md "Known flaw").
  double believed_jitter_f_px = 0.0;
  double believed_jitter_xi = 0.0;
  // Probability [0, 1] that a training label is drawn from its base frame
  // mirrored about the principal point's column (MirrorBaseFrame: image
  // u -> 2 cx - u, points x_cam -> -x_cam; labels then follow as for any
  // frame), so that yaw cannot be read off a scene's layout. Training only
  // (validation labels are never mirrored). 0 = off (the shipped model;
  // measured in MODEL_CARD.md, "Fourth attempt").
  double mirror_probability = 0.0;
  // Probability [0, 1] that a label is drawn in the loop's protocol
  // (MakeLoopSample: the image as recorded, the deviation carried by the
  // believed theta, as `calibrate --inject-into believed`, the tracker and a
  // car see it) instead of the paper's (MakeSample: the image re-sampled to a
  // deviated true lens, the believed theta the recorded one). Decided per
  // label from its key, for training and validation labels alike. 0 = the
  // paper's protocol only.
  double loop_fraction = 0.0;
};

// Calibration of the predicted sigmas (`calica train --fit-sigma`): each
// group's sigma from the log-variance head is multiplied by its factor, fitted
// on validation labels so that 95 % of the per-axis errors fall within 2
// sigma. 1 = the head's own sigma.
struct NetUncertaintyConfig {
  double scale = 1.0;  // the centre magnification ln g (and so f)
  double xi = 1.0;
  double rot = 1.0;    // rotation (the RMS geodesic angle)
  double trans = 1.0;  // translation per axis
};

struct NetGateConfig {
  int sift_min_keypoints = 150;
  double iou_min = 0.5;
  bool enabled = true;
};

struct NetDataSource {
  std::string path;          // a calica sequence, KITTI raw drive/day or KITTI object split folder
  std::string frames;        // "A:B" (half-open) or empty = all
  // Mixing weight: each frame of this source gets max(1, round(weight *
  // labels.labels_per_frame)) labels per epoch (fresh deviations every
  // epoch), so that a source of few frames (KITTI's 11 training frames) can
  // carry a chosen share of the labels. In (0, 1000].
  double weight = 1.0;
};

// train.camera_realism (calica/net/augment.h): ranges of the per-label draws.
struct NetCameraRealismConfig {
  double blur_px = 0.0;     // max Gaussian sigma [net px], [0, 3]
  double vignetting = 0.0;  // max corner darkening, [0, 0.9]
  double gamma = 0.0;       // max |ln gamma|, [0, 1]
  double colour = 0.0;      // max per-channel gain change, [0, 0.5]
  double noise = 0.0;       // max noise sigma [grey, 0..1], [0, 0.2]
  double fraction = 1.0;    // share of the labels that get it, [0, 1] (the rest: the render as is)
};

struct NetTrainConfig {
  std::vector<NetDataSource> sources;
  double val_fraction = 0.2;   // by sequence/drive, never by frame
  int batch_size = 16;
  int epochs = 10;
  int max_steps = 0;           // > 0: stop after this many steps
  double lr = 3e-3;            // Adam (paper)
  double weight_decay = 0.0;
  // Photometric augmentation of training samples (not validation): per
  // sample, gain in [1/(1+j), 1+j] and offset in [-j, j] (normalised units)
  // on the valid image area; 0 = off.
  double photometric_jitter = 0.0;
  NetCameraRealismConfig camera_realism;  // training samples only
  std::string schedule = "cosine";  // cosine | step | constant
  int warmup_steps = 50;
  int val_labels = 64;
  int threads = 2;
  int checkpoint_every = 200;  // steps
  uint64_t seed = 1;
  // The believed lens of a training frame is its recorded (true) lens plus
  // this offset (f [px] within +-1000, xi within +-2; xi clamped at 0); the
  // image is re-sampled from the recorded lens. For data rendered wider than
  // the nominal rig (make-train-data.sh WIDE=1: f - 175 px, xi + 0.60),
  // {f_px: 175, xi: -0.60} believes the nominal lens, and every truth within
  // the label ranges (f +-100 px, xi +-0.48, a rig turn of 2 deg,
  // labels.believed_jitter of +-50 px and +-0.12) lies inside the rendered
  // view: no sample has a black border whose size tells df and dxi. 0 / 0 =
  // the recorded lens is believed (frames rendered with the believed lens;
  // KITTI).
  double believed_f_offset_px = 0.0;
  double believed_xi_offset = 0.0;
};

struct NetConfig {
  std::string name = "calica";
  NetModelConfig model;
  NetLossConfig loss;
  NetLabelConfig labels;
  NetGateConfig gates;
  NetUncertaintyConfig uncertainty;
  NetTrainConfig train;
  std::string yaml;  // the source text (stored in the weights' metadata)

  std::string Check() const;  // empty when valid
};

// Parses YAML text (core/yaml_fields.h; an empty text or a section without
// keys means the defaults); `where` names the source in errors. Throws
// ConfigError: "WHERE:LINE: key 'a.b': reason" for a syntax error, a
// duplicate, unknown or mistyped key, "WHERE: reason" for a failed Check().
NetConfig ParseNetConfig(const std::string& yaml_text, const std::string& where);
NetConfig LoadNetConfig(const std::string& path);

}  // namespace calica
