# Velodyne HDL-64E S2 as on the KITTI car (nominal table, not one unit's calibration).
# 64 lasers in two blocks, not uniform: upper block +2.0 .. -8.33 deg (1/3 deg),
# lower block -8.83 .. -24.8 deg (0.515 deg); 26.8 deg vertical field of view.
# 10 Hz; the blocks fire alternately: 4167 columns per turn (0.0864 deg azimuth step),
# 32 lasers per column -> 133 344 rays per sweep (~1.33 M rays/s, the data sheet rate).
# Range accuracy < 2 cm (1 sigma) -> range_noise_sigma_m 0.02; 120 m range.
# Detection: min_energy 4e-6 /m^2: a rho = 0.15 road seen from 1.73 m height
# (cos = h / r) returns up to ~40 m, as in KITTI scans; at normal incidence a
# rho >= 0.06 target is detected to 120 m. Lane paint is retro-reflective (gain 3).
name: hdl64e
rotation_hz: 10
columns_per_revolution: 4167
blocks: 2
min_range_m: 0.9
max_range_m: 120
range_noise_sigma_m: 0.02
detection:  # return energy rho_eff * cos_term / r^2 >= min_energy [1/m^2] (sim/lidar.h)
  min_energy: 4.0e-6
  attenuation_per_m: 0.004
  retro_gain: 3.0
  random_dropout: 0.002
lasers:  # [elevation_deg, azimuth_offset_deg, block]; row index = laser id
  - [2.0000, 0.000, 0]
  - [1.6667, 0.000, 0]
  - [1.3333, 0.000, 0]
  - [1.0000, 0.000, 0]
  - [0.6667, 0.000, 0]
  - [0.3333, 0.000, 0]
  - [0.0000, 0.000, 0]
  - [-0.3333, 0.000, 0]
  - [-0.6667, 0.000, 0]
  - [-1.0000, 0.000, 0]
  - [-1.3333, 0.000, 0]
  - [-1.6667, 0.000, 0]
  - [-2.0000, 0.000, 0]
  - [-2.3333, 0.000, 0]
  - [-2.6667, 0.000, 0]
  - [-3.0000, 0.000, 0]
  - [-3.3333, 0.000, 0]
  - [-3.6667, 0.000, 0]
  - [-4.0000, 0.000, 0]
  - [-4.3333, 0.000, 0]
  - [-4.6667, 0.000, 0]
  - [-5.0000, 0.000, 0]
  - [-5.3333, 0.000, 0]
  - [-5.6667, 0.000, 0]
  - [-6.0000, 0.000, 0]
  - [-6.3333, 0.000, 0]
  - [-6.6667, 0.000, 0]
  - [-7.0000, 0.000, 0]
  - [-7.3333, 0.000, 0]
  - [-7.6667, 0.000, 0]
  - [-8.0000, 0.000, 0]
  - [-8.3333, 0.000, 0]
  - [-8.8300, 0.000, 1]
  - [-9.3452, 0.000, 1]
  - [-9.8603, 0.000, 1]
  - [-10.3755, 0.000, 1]
  - [-10.8906, 0.000, 1]
  - [-11.4058, 0.000, 1]
  - [-11.9210, 0.000, 1]
  - [-12.4361, 0.000, 1]
  - [-12.9513, 0.000, 1]
  - [-13.4665, 0.000, 1]
  - [-13.9816, 0.000, 1]
  - [-14.4968, 0.000, 1]
  - [-15.0119, 0.000, 1]
  - [-15.5271, 0.000, 1]
  - [-16.0423, 0.000, 1]
  - [-16.5574, 0.000, 1]
  - [-17.0726, 0.000, 1]
  - [-17.5877, 0.000, 1]
  - [-18.1029, 0.000, 1]
  - [-18.6181, 0.000, 1]
  - [-19.1332, 0.000, 1]
  - [-19.6484, 0.000, 1]
  - [-20.1635, 0.000, 1]
  - [-20.6787, 0.000, 1]
  - [-21.1939, 0.000, 1]
  - [-21.7090, 0.000, 1]
  - [-22.2242, 0.000, 1]
  - [-22.7394, 0.000, 1]
  - [-23.2545, 0.000, 1]
  - [-23.7697, 0.000, 1]
  - [-24.2848, 0.000, 1]
  - [-24.8000, 0.000, 1]
