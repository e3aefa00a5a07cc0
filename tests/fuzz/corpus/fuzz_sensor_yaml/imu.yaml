%YAML:1.0
sensor_type: imu
comment: "a small imu"
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 1.7e-4
gyroscope_random_walk: 1.9e-5
accelerometer_noise_density: 2.0e-3
accelerometer_random_walk: 3.0e-3
