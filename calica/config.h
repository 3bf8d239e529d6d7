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
  // statistics per modality (convolutions and PReLUs stay shared). Without
  // it, training normalises the RGB and the depth features each with its own
  // batch statistics while the running statistics that inference uses are a
  // blend of both: the model in train mode and in eval mode are two
  // different functions (held-out translation 0.041 m vs 0.164 m for
  // train-runs/calica-s12, MODEL_CARD.md). LoadModel reads a file without
  // depth BatchNorms (written before this switch) with false.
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
  // angles uniform in +-rig_rot_deg): the image is re-sampled through the
  // rotation (exact for any depth) and believed and true extrinsics turn with
  // it. Without it every label of a data set starts from the one recorded
  // mounting, and the depth image's place in the frame alone gives the
  // deviation away: the net then never learns to compare it with the image and
  // misses real camera motion (a shock moves the image, not the believed
  // depth). 0 = off.
  double rig_rot_deg = 0.0;
  // The outer margin (net input pixels) of the image blanked in every sample,
  // training and inference alike: the re-sampling through a rig rotation
  // leaves black wedges at the borders whose shape is the rotation itself,
  // and a net that sees them reads the rotation off the frame instead of
  // comparing image and depth. A turn of r degrees moves the border by about
  // g * r * pi / 180 (g = f / (1 + xi) at net resolution, ~190 px for the
  // training rigs at 320 wide: ~5 px for 1.5 deg). 0 = off.
  int image_margin_px = 0;
  // The image is blanked outside the pixels that stay inside the recorded
  // camera's view for EVERY truth within the label ranges (f, xi, and the rig
  // rotation; net.h CommonFovMask), a mask that depends on the believed camera
  // only. Without it, the re-sampling to a wider true camera (f smaller or xi
  // larger) leaves black borders and corners whose size is df and dxi
  // themselves, and a net learns to read them instead of comparing image and
  // depth: at zero deviation (no border at all) the shipped calica-s predicts
  // the mean deviation of the border-free labels, dxi = -0.32 on an xi = 0.48
  // lens. false = off. Measured (train-runs/calica-s6, MODEL_CARD.md): the
  // mask keeps 22-33 % of a 320 x 96 input for the paper's ranges, and after
  // 4 epochs validation xi and f were no better than no correction (0.32,
  // 86 px) and rotation 0.385 deg against 0.205 deg without it; so it is not
  // used by the shipped model.
  bool fov_mask = false;
  // Per label, the believed lens is the frame's believed lens moved by f
  // uniform in +-believed_jitter_f_px and xi uniform in +-believed_jitter_xi
  // (xi clamped at 0) before the deviation is drawn around it
  // (DrawBelievedLens). Without it each training sequence has one believed
  // lens, and a net can learn that lens from the scene instead of reading it
  // off the depth image: train-runs/calica-s7 (no jitter) reached validation
  // xi 0.10 after one epoch and 0.22 after two while its training xi loss
  // kept falling. Needs frames rendered wider by the jitter too
  // (make-train-data.sh WIDE=1, train.believed_lens_offset). 0 = off.
  // Measured with both (train-runs/calica-s8, MODEL_CARD.md "Known flaw"):
  // the zero-deviation xi bias falls from 0.24-0.43 to 0.09-0.18 on xi > 0
  // lenses, but rotation in the loop is worse, so the shipped model does not
  // use them yet.
  double believed_jitter_f_px = 0.0;
  double believed_jitter_xi = 0.0;
  // Share of training labels drawn from the base frame mirrored about its
  // principal point's column (MirrorBaseFrame: image u -> 2 cx - u, points
  // x_cam -> -x_cam; labels then follow as for any frame). A street scene
  // and its mirror image (ego on the other side of the road) are equally
  // plausible; without them a net can read yaw off the scene's layout: on
  // the six held-out sequences mirrored this way (an experiment, not kept),
  // the shipped calica-s's mean yaw error per sequence is 1.25-1.89 deg
  // (0.01-0.24 deg unmirrored). Training only (validation labels are never
  // mirrored). 0 = off. A fine-tune of calica-s with 0.5 and a training
  // from scratch with 0.5 (MODEL_CARD.md, calica-s10, calica-s11) did not
  // lower the unmirrored biases, so the shipped model does not use it.
  double mirror_probability = 0.0;
};

struct NetGateConfig {
  int sift_min_keypoints = 150;
  double iou_min = 0.5;
  bool enabled = true;
};

struct NetDataSource {
  std::string path;          // a calica sequence, KITTI raw drive/day or KITTI object split folder
  std::string frames;        // "A:B" (half-open) or empty = all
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
  std::string schedule = "cosine";  // cosine | step | constant
  int warmup_steps = 50;
  int val_labels = 64;
  int threads = 2;
  int checkpoint_every = 200;  // steps
  uint64_t seed = 1;
  // The believed lens of a training frame is its recorded (true) lens plus
  // this offset (xi clamped at 0); the image is re-sampled from the recorded
  // lens. For data rendered wider than the nominal rig (make-train-data.sh
  // WIDE=1: f - 175 px, xi + 0.60), {f_px: 175, xi: -0.60} believes the
  // nominal lens, and every truth within the label ranges (f +-100 px,
  // xi +-0.48, a rig turn of 2 deg, labels.believed_jitter of +-50 px and
  // +-0.12) lies inside the rendered view: no sample
  // has a black border whose size tells df and dxi (the flaw of MODEL_CARD.md
  // "Known flaw"). 0 / 0 = the recorded lens is believed (frames rendered with
  // the believed lens; KITTI).
  double believed_f_offset_px = 0.0;
  double believed_xi_offset = 0.0;
};

struct NetConfig {
  std::string name = "calica";
  NetModelConfig model;
  NetLossConfig loss;
  NetLabelConfig labels;
  NetGateConfig gates;
  NetTrainConfig train;
  std::string yaml;  // the source text (stored in the weights' metadata)

  std::string Check() const;  // empty when valid
};

// Parses YAML text; `where` names the source in errors. Throws ConfigError
// (unknown key, wrong type, failed Check()).
NetConfig ParseNetConfig(const std::string& yaml_text, const std::string& where);
NetConfig LoadNetConfig(const std::string& path);

}  // namespace calica
