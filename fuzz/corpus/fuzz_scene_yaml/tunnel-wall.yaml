# calica scene 'tunnel-wall': the shipped defaults, every key listed (see scenes/description.h).
# Units: metres, m/s, degrees where the key says _deg. Copy and edit to make a variant.
scene: tunnel-wall
road:
  length_m: 70.0
  lanes_per_direction: 1
  lane_width_m: 3.5
  sidewalk_width_m: 0.0
  curb_height_m: 0.0
  asphalt_contrast: 1.0
  dash_length_m: 3.0
  dash_gap_m: 6.0
ego:
  speed_mps: 6.0
  lane: 0
  start_x_m: 0.0
  lateral_wobble_m: 0.0
  yaw_wobble_deg: 0.0
light:
  sun_azimuth_deg: 160.0
  sun_elevation_deg: 45.0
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
tunnel_wall:
  wall_distance_m: 70.0
  wall_width_m: 70.0
  wall_height_m: 24.0
  paint_eye_distance_m: 40.0
  stop_distance_m: 8.0
  portal_setback_m: 8.0
  tunnel_width_m: 12.0
  tunnel_height_m: 7.5
  tunnel_length_m: 600.0
  texture_px_per_m: 40.0
