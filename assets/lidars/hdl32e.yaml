# Velodyne HDL-32E: 32 lasers, +10.67 .. -30.67 deg every 1.333 deg, 10 Hz,
# ~0.166 deg azimuth step -> 2170 columns x 32 = 69 440 rays (~695 k rays/s).
# 100 m range, < 2 cm accuracy.
# Detection: min_energy 4e-6 /m^2: a rho = 0.15 road seen from 1.73 m height
# (cos = h / r) returns up to ~40 m, as in KITTI scans; at normal incidence a
# rho >= 0.06 target is detected to 120 m. Lane paint is retro-reflective (gain 3).
name: hdl32e
rotation_hz: 10
columns_per_revolution: 2170
blocks: 1
min_range_m: 1.0
max_range_m: 100
range_noise_sigma_m: 0.02
detection:  # return energy rho_eff * cos_term / r^2 >= min_energy [1/m^2] (sim/lidar.h)
  min_energy: 4.0e-6
  attenuation_per_m: 0.004
  retro_gain: 3.0
  random_dropout: 0.002
lasers:  # [elevation_deg, azimuth_offset_deg, block]; row index = laser id
  - [10.6700, 0.000, 0]
  - [9.3365, 0.000, 0]
  - [8.0029, 0.000, 0]
  - [6.6694, 0.000, 0]
  - [5.3358, 0.000, 0]
  - [4.0023, 0.000, 0]
  - [2.6687, 0.000, 0]
  - [1.3352, 0.000, 0]
  - [0.0016, 0.000, 0]
  - [-1.3319, 0.000, 0]
  - [-2.6655, 0.000, 0]
  - [-3.9990, 0.000, 0]
  - [-5.3326, 0.000, 0]
  - [-6.6661, 0.000, 0]
  - [-7.9997, 0.000, 0]
  - [-9.3332, 0.000, 0]
  - [-10.6668, 0.000, 0]
  - [-12.0003, 0.000, 0]
  - [-13.3339, 0.000, 0]
  - [-14.6674, 0.000, 0]
  - [-16.0010, 0.000, 0]
  - [-17.3345, 0.000, 0]
  - [-18.6681, 0.000, 0]
  - [-20.0016, 0.000, 0]
  - [-21.3352, 0.000, 0]
  - [-22.6687, 0.000, 0]
  - [-24.0023, 0.000, 0]
  - [-25.3358, 0.000, 0]
  - [-26.6694, 0.000, 0]
  - [-28.0029, 0.000, 0]
  - [-29.3365, 0.000, 0]
  - [-30.6700, 0.000, 0]
