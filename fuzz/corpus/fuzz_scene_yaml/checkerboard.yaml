# calica scene 'checkerboard': the shipped defaults, every key listed (see scenes/description.h).
# Units: metres, m/s, degrees where the key says _deg. Copy and edit to make a variant.
scene: checkerboard
road:
  length_m: 40.0
  lanes_per_direction: 1
  lane_width_m: 3.5
  sidewalk_width_m: 0.0
  curb_height_m: 0.0
  asphalt_contrast: 1.0
  dash_length_m: 3.0
  dash_gap_m: 6.0
ego:
  speed_mps: 0.2
  lane: 0
  start_x_m: 0.0
  lateral_wobble_m: 0.0
  yaw_wobble_deg: 2.0
light:
  sun_azimuth_deg: 180.0
  sun_elevation_deg: 55.0
  sun_irradiance: 1.0
  ambient: 0.28
rig:
  lidar: hdl64e
  lidar_height_m: 1.73
  camera:
    width: 1242
    height: 375
    f: 1067.9
    xi: 0.48
    cx: 609.6
    cy: 172.9
    k: [0.0, 0.0, 0.0, 0.0]
  cam_from_lidar:
    q: [0.5, 0.5, -0.5, 0.5]
    t: [-0.06, -0.08, -0.27]
checkerboard:
  boards: 3
  squares_x: 10
  squares_y: 7
  square_m: 0.12
  margin_m: 0.1
  distance_min_m: 2.0
  distance_max_m: 8.0
  max_tilt_deg: 35.0
