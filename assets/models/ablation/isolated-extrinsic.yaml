# isolated-extrinsic: The isolated extrinsics net (LCCNet-like): two trunks (RGB and depth apart),
# the cost volume, R and t regressed, no intrinsic loss. At inference it runs
# after isolated-intrinsic, on the depth image built with that net's f and xi.
# Otherwise calica-s.yaml (ResNet-18 at width 0.25, 320 x 96); every experiment
# shares data, labels, budget and seed (train-ablation.sh sets sources, max_steps).
name: ablation-isolated-extrinsic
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
  share_weights: false
  modality_bn: true   # per-modality BatchNorm statistics in the shared trunk (config.h)
  freeze_rgb: false
  freeze_depth: false
  variant: extrinsic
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
gates:
  sift_min_keypoints: 150
  iou_min: 0.5
train:
  sources: []    # set by train-ablation.sh
  val_fraction: 0.2
  batch_size: 16
  epochs: 20
  lr: 0.003
  schedule: cosine
  warmup_steps: 100
  photometric_jitter: 0.15
  val_labels: 512
  threads: 2
  checkpoint_every: 200
  seed: 1
