# Written by: calica sim --scene /tmp/tiny-scene.yaml --frames 3 --seed 0 --drift none
# Re-run with --scene <this file> and the same --frames/--seed/--drift.
# Drift profile (resolved):
#   limits:
#     f_px: 100.0
#     xi: 0.48
#     rot_deg: 2.0
#     trans_m: 0.2
#   components:
#     []
scene: city
road:
  length_m: 240.0
  lanes_per_direction: 1
  lane_width_m: 3.5
  sidewalk_width_m: 3.5
  curb_height_m: 0.15
  asphalt_contrast: 1.0
  dash_length_m: 3.0
  dash_gap_m: 6.0
ego:
  speed_mps: 8.0
  lane: 0
  start_x_m: 0.0
  lateral_wobble_m: 0.15
  yaw_wobble_deg: 0.5
light:
  sun_azimuth_deg: 35.0
  sun_elevation_deg: 50.0
  sun_irradiance: 1.0
  ambient: 0.28
rig:
  lidar: hdl64e
  lidar_height_m: 1.73
  camera:
    width: 48
    height: 16
    f: 41.3
    xi: 0.48
    cx: 23.5
    cy: 7.5
    k: [0.0, 0.0, 0.0, 0.0]
  cam_from_lidar:
    q: [0.5, 0.5, -0.5, 0.5]
    t: [-0.06, -0.08, -0.27]
city:
  building_height_min_m: 9.0
  building_height_max_m: 30.0
  building_width_min_m: 8.0
  building_width_max_m: 22.0
  building_depth_m: 14.0
  gap_probability: 0.12
  floor_height_m: 3.2
  facade_texture: mixed
  parked_cars_per_100m: 7.0
  tree_spacing_m: 16.0
  pole_spacing_m: 24.0
  sign_probability: 0.35
