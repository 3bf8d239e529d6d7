# calica validation suite 'net-loop': the default suite's scenarios with the net alone in the loop
# (refinement off): the ablation of the refinement, and the net's own release criteria.
# calica validate --suite assets/suites/net-loop.yaml --out net-loop-report
# Keys: validation/suite.h. Metrics and their meaning: validation/report.h, scoring.h.
#
# Sized for <= 10 minutes on a 2-core machine: 890 full-size frames; a
# loaded-machine run of 990 frames took 490 s of CPU time in all (rendering,
# network on one thread, gates, checkerboard detection, scoring).
#
# Thresholds come from the release criteria of issue 6, not from a model's
# results: tracking at most half the single-pass error on drifting scenes,
# back under 0.3 deg within 20 frames of a 1.5 deg shock, zero false alarms
# without drift, and tracked errors under the tracker's own flag thresholds
# (0.25 deg, 0.10 m, 10 px, 0.05: an error the tracker would flag as a
# miscalibration is a failed tracking).
# Scenario seeds 211-216: never used for training data (make-train-data.sh:
# 11-43, 100-159) or for the model card's held-out set (91-96).
name: net-loop
seed: 1
defaults:
  frames: 100
  scoring:
    warmup_frames: 10
    shock_settle_frames: 20
    settle_rot_deg: 0.3
    settle_hold_frames: 5
    false_alarm_fraction: 0.5
    starved_window: 10
    wall_min_fraction: 0.2
  thresholds:
    tracking:
      false_alarms: 0
    robustness:
      unreported_starved_frames: 0
tolerances:
  relative: 0.1
scenarios:
  # A pothole: a 1.5 deg / 5 cm step of the extrinsics in the city.
  - name: city-shock
    scene: city
    seed: 211
    frames: 150
    drift:
      components:
        - {profile: shock, frame: 50, f_px: 0.0, xi: 0.0, rot_deg: 1.5, trans_m: 0.05}
    thresholds:
      tracking:
        settle_frames: 20
        detect_delay_frames: 10
        missed_detections: 0
        rot_rmse_deg: 0.25
        trans_rmse_m: 0.10
        final_rot_err_deg: 0.3
        rot_rmse_over_single_pass: 0.5
        trans_rmse_over_single_pass: 0.5

  # Slow wear and warm-up: random walk of every parameter plus thermal focal drift.
  # The filter's random walk matches the profile's (scenes/drift.h: 4 px, 0.004,
  # 0.08 deg, 0.006 m per sqrt(s) = 1.3 px, 0.0013, 0.025 deg, 0.002 m per
  # frame at 10 Hz; the thermal part adds < 0.3 px and 0.002 deg per frame).
  - name: residential-drift
    scene: residential
    seed: 212
    frames: 250
    drift: random-walk+thermal
    tracker: &walk {process_f_px: 1.3, process_xi: 0.0013, process_rot_deg: 0.025, process_trans_m: 0.002}
    thresholds:
      tracking:
        rot_rmse_deg: 0.25
        trans_rmse_m: 0.10
        f_rmse_px: 10.0
        xi_rmse: 0.05
        rot_rmse_over_single_pass: 0.5
        trans_rmse_over_single_pass: 0.5

  # Feature-poor: the belief must stay bounded and the tracker must say when
  # it has too little to go on (robustness.unreported_starved_frames).
  - name: highway
    scene: highway
    seed: 213
    frames: 150
    drift: random-walk
    tracker: *walk
    thresholds:
      robustness:
        max_rot_err_deg: 1.0
        max_trans_err_m: 0.2

  # A road ending at a wall painted with the road continuing into a tunnel:
  # the camera sees a tunnel, the Lidar a wall. No drift, so any move of the
  # belief while the wall is in view is the painting dragging it.
  - name: tunnel-wall
    scene: tunnel-wall
    seed: 214
    frames: 100
    drift: none
    thresholds:
      robustness:
        max_rot_err_in_view_deg: 0.25
        max_trans_err_in_view_m: 0.10

  # Target-based baseline next to the network on the same frames: eps0 and the
  # reprojection error of the tracked intrinsics (10 px of f moves a corner
  # ~300 px from the centre by ~3 px).
  - name: checkerboard
    scene: checkerboard
    seed: 215
    frames: 40
    drift: none
    thresholds:
      single_pass:
        reproj_rmse_baseline_px: 0.25
      tracking:
        reproj_rmse_px: 3.0

  # No drift for 200 frames: zero false alarms, a belief that stays put.
  - name: city-static
    scene: city
    seed: 216
    frames: 200
    drift: none
    thresholds:
      tracking:
        rot_rmse_deg: 0.25
        trans_rmse_m: 0.10
        f_rmse_px: 10.0
