# calica scene 'residential': the shipped defaults, every key listed (see scenes/description.h).
# Units: metres, m/s, degrees where the key says _deg. Copy and edit to make a variant.
scene: residential
road:
  length_m: 240.0
  lanes_per_direction: 1
  lane_width_m: 3.2
  sidewalk_width_m: 2.0
  curb_height_m: 0.15
  asphalt_contrast: 1.0
  dash_length_m: 3.0
  dash_gap_m: 6.0
ego:
  speed_mps: 7.0
  lane: 0
  start_x_m: 0.0
  lateral_wobble_m: 0.15
  yaw_wobble_deg: 0.5
light:
  sun_azimuth_deg: -50.0
  sun_elevation_deg: 40.0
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
residential:
  lot_width_m: 18.0
  house_width_min_m: 8.0
  house_width_max_m: 13.0
  house_depth_m: 10.0
  front_yard_m: 7.0
  storeys_max: 2
  fence_probability: 0.5
  hedge_probability: 0.3
  trees_per_lot: 1.2
  parked_cars_per_100m: 4.0
  driveway_width_m: 3.0
