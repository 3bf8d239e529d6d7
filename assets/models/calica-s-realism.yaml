# calica-s-realism (ft12 of MODEL_CARD.md): calica-s-loop.yaml with four times its
# camera realism on half the labels (train.camera_realism.fraction), run on the
# 208 sequences of make-train-data.sh with KITTI at weight 38:
#   EXTRA_SHORT=120 assets/models/make-train-data.sh build/app/calica 40   # data-train/
#   DATA=data-train KITTI_WEIGHT=38 CONFIG=assets/models/calica-s-realism.yaml \
#     assets/models/finetune-loop.sh build/app/calica OUT
# What follows is calica-s-loop.yaml's description.
#
# calica-s for the loop and for real sensors (issue 20): the shipped model's
# architecture and labels, fine-tuned from its weights with
#   - half the labels in the loop's protocol (labels.loop_fraction: the image as
#     recorded, the believed theta deviated; MakeLoopSample in calica/net/net.h),
#   - camera realism on the training images (train.camera_realism), and
#   - the KITTI training frames of ../shared/data/kitti/SPLITS.md as a source of
#     their own weight (finetune-loop.sh appends the sources).
# assets/models/finetune-loop.sh runs it (MODEL_CARD.md, "For the loop and for
# real sensors").
name: calica-s-realism
model:
  resnet_depth: 18
  width: 0.25
  input_width: 320
  input_height: 96
  trunk_stages: 3
  corr_max_disp: 3
  head_channels: 64
  fc_width: 256
  pool_h: 2
  pool_w: 4
  share_weights: true
  modality_bn: true   # per-modality BatchNorm statistics in the shared trunk (config.h)
  freeze_rgb: false
  freeze_depth: false
  variant: full
loss:
  lf: 1.0
  lxi: 1.0
  lq: 2.0
  lt: 1.0
  nll: 0.1
  smooth_l1_beta: 0.1
labels:          # paper ranges: f +-100 px, xi +-0.48, R +-2 deg, t +-0.2 m
  f_px: 100
  xi: 0.48
  rot_deg: 2.0
  trans_m: 0.2
  max_depth_m: 80
  labels_per_frame: 8
  rig_rot_deg: 2.0     # the whole rig turned per label (calica/net/config.h): the net must compare image and depth
  image_margin_px: 6   # and the wedges that turn leaves at the border are hidden
  loop_fraction: 0.5   # half the labels in the loop's protocol
gates:
  sift_min_keypoints: 150
  iou_min: 0.5
train:
  sources: []    # set by finetune-loop.sh: the sequences of data-ablation/ and KITTI's training frames
  val_fraction: 0.2
  batch_size: 16
  epochs: 20
  lr: 0.001            # a fine-tune of calica-s (--init)
  max_steps: 3000
  schedule: cosine
  warmup_steps: 100
  photometric_jitter: 0.15
  camera_realism: {blur_px: 3.0, vignetting: 0.7, gamma: 0.9, colour: 0.4, noise: 0.13, fraction: 0.5}
  val_labels: 256
  threads: 2
  checkpoint_every: 200
  seed: 1
