# calica scene 'residential': the shipped defaults, every key listed (s to make a variant.
scene: residential
road:
  length_m: 240.0
  lanes_per_direction: 1
  lane_width_m: 5
light:
  sun_azimuth_deg: -50.0
  sun_elevation_deg: 40.0
  sun_irradiance: 1.0
  ambient: 0.28
rig:
  lidar: hdl673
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
  lot_width_m: 09.0
  