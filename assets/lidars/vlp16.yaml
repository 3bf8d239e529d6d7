# Velodyne VLP-16 (Puck): 16 lasers, -15 .. +15 deg every 2 deg (firing order as the
# data sheet, interleaved), 10 Hz, 0.2 deg azimuth step -> 1800 columns x 16 = 28 800 rays.
# 100 m range, +-3 cm accuracy.
# Detection: min_energy 4e-6 /m^2: a rho = 0.15 road seen from 1.73 m height
# (cos = h / r) returns up to ~40 m, as in KITTI scans; at normal incidence a
# rho >= 0.06 target is detected to 120 m. Lane paint is retro-reflective (gain 3).
name: vlp16
rotation_hz: 10
columns_per_revolution: 1800
blocks: 1
min_range_m: 0.5
max_range_m: 100
range_noise_sigma_m: 0.03
detection:  # return energy rho_eff * cos_term / r^2 >= min_energy [1/m^2] (sim/lidar.h)
  min_energy: 4.0e-6
  attenuation_per_m: 0.004
  retro_gain: 3.0
  random_dropout: 0.002
lasers:  # [elevation_deg, azimuth_offset_deg, block]; row index = laser id
  - [-15.0000, 0.000, 0]
  - [1.0000, 0.000, 0]
  - [-13.0000, 0.000, 0]
  - [3.0000, 0.000, 0]
  - [-11.0000, 0.000, 0]
  - [5.0000, 0.000, 0]
  - [-9.0000, 0.000, 0]
  - [7.0000, 0.000, 0]
  - [-7.0000, 0.000, 0]
  - [9.0000, 0.000, 0]
  - [-5.0000, 0.000, 0]
  - [11.0000, 0.000, 0]
  - [-3.0000, 0.000, 0]
  - [13.0000, 0.000, 0]
  - [-1.0000, 0.000, 0]
  - [15.0000, 0.000, 0]
