# calica validation suite 'kitti': the paper's evaluation protocol on the real
# KITTI evaluation frames (../shared/data/kitti/SPLITS.md: never trained or
# tuned on). Per frame and sample, a deviation drawn within the model's label
# ranges (f +-100 px, xi +-0.48, R +-2 deg, t +-0.2 m per axis) is injected
# (image re-distorted, cloud misaligned), one pass from the frame's KITTI
# calibration, errors against the deviated truth. `calica validate --suite
# assets/suites/kitti.yaml` prints the paper's table beside its numbers
# (0.154 deg, 0.059 m mean per-axis errors).
#
# Beside it, the loop protocol (protocol: loop): the image as recorded, truth =
# the frame's KITTI calibration, believed = it plus a deviation, each frame
# refined alone from the net's theta (calica/refine.h, global start; where the
# edges do not align, the intensity stage), as `calica calibrate --refine
# --window 1` does. kitti-loop-quarter: deviations
# within a quarter of the label ranges; the refined theta must be no worse
# than the believed one (10 %) and land within 5 px (field RMS).
# kitti-loop-zero: believed = KITTI's calibration; the refinement must not
# move it by more than 0.3 deg (or call the frame too weak and keep it).
#
# The KITTI root: `data:` below, else --kitti-root, else $KITTI_ROOT, else the
# shared samples folder of the build.
name: kitti
seed: 1
scenarios:
  - name: kitti-eval
    kind: kitti
    data: ""
    kitti_frames:
      - object/training/000000   # 2011_09_28
      - object/training/000006   # 2011_09_29
      - object/testing/000000
      - object/testing/000001
      - object/testing/000002
      - object/testing/000007
      - raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync/0000000001
    deviations: 20
    # Sanity bounds, far above the paper's numbers: a model that has learnt
    # nothing stays near the mean injected error (1 deg, 0.1 m per axis).
    thresholds:
      single_pass:
        rot_axis_mean_deg: 0.75
        trans_axis_mean_m: 0.08
  - name: kitti-loop-quarter
    kind: kitti
    data: ""
    protocol: loop
    deviation_scale: 0.25
    refine: {enabled: true}
    kitti_frames: &eval_frames
      - object/training/000000
      - object/training/000006
      - object/testing/000000
      - object/testing/000001
      - object/testing/000002
      - object/testing/000007
      - raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync/0000000001
    deviations: 3
    thresholds:
      single_pass:
        rot_over_no_correction: 1.1
        trans_over_no_correction: 1.1
        field_rms_px: 5.0
  - name: kitti-loop-zero
    kind: kitti
    data: ""
    protocol: loop
    deviation_scale: 0
    refine: {enabled: true}
    kitti_frames: *eval_frames
    thresholds:
      single_pass:
        rot_geodesic_deg: 0.3
