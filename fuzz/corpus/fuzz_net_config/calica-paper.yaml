# The paper's configuration (Rachman et al. 2023): ResNet-50 feature
# extractors in a Siamese arrangement, Adam lr 3e-3, batch 60, <= 300 epochs,
# the paper's label ranges. Kept buildable; tests/calica runs one step of it.
name: calica-paper
model:
  resnet_depth: 50
  width: 1.0
  input_width: 1216
  input_height: 352
  trunk_stages: 3
  corr_max_disp: 4
  head_channels: 256
  fc_width: 512
  pool_h: 2
  pool_w: 4
  share_weights: true
  modality_bn: true   # per-modality BatchNorm statistics in the shared trunk (config.h)
  variant: full
loss:
  lf: 1.0
  lxi: 1.0
  lq: 2.0
  lt: 1.0
  nll: 0.1
labels:
  f_px: 100
  xi: 0.48
  rot_deg: 2.0
  trans_m: 0.2
  labels_per_frame: 16
gates:
  sift_min_keypoints: 150
  iou_min: 0.5
train:
  sources: []
  val_fraction: 0.2
  batch_size: 60
  epochs: 300
  lr: 0.003
  schedule: constant
  warmup_steps: 0
  threads: 2
  seed: 1
