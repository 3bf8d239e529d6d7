# calica scene 'highway': the shipped defaults, every key listed (see scenes/description.h).
# Units: metres, m/s, degrees where the key says _deg. Copy and edit to make a variant.
scene: highway
road:
  length_m: 1200.0
  lanes_per_direction: 3
  lane_width_m: 3.75
  sidewalk_width_m: 0.0
  curb_height_m: 0.0
  asphalt_contrast: 0.2
  dash_length_m: 6.0
  dash_gap_m: 12.0
ego:
  speed_mps: 25.0
  lane: 1
  start_x_m: 0.0
  lateral_wobble_m: 0.15
  yaw_wobble_deg: 0.5
light:
  sun_azimuth_deg: 35.0
  sun_elevation_deg: 60.0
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
highway:
  shoulder_width_m: 3.0
  median_width_m: 4.0
  guard_rails: true
  pole_spacing_m: 90.0
  terrain_distance_m: 160.0
  terrain_height_m: 18.0
  grass_width_m: 40.0
