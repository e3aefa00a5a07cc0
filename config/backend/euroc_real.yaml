# Back end parameters for a real EuRoC recording (with a front end writing mav0/tracks0/):
# the defaults of euroc.yaml except where noted.
imu:
  # Measured, not tuned: canopy_imu_noise (vio/tools/imu_noise.h) on the recorded ADIS16448 of
  # V1_01, V1_02, V1_03, V2_01 and V2_02 (../shared/data/euroc_real_imu/) against their ASL
  # ground truth (openvins_euroc_mav/*.csv): preintegrated windows of 0.1-2 s, the median of the
  # five sequences over the datasheet values of EuRoC's imu0/sensor.yaml:
  #   accelerometer noise density 1.80e-2 m/s^2/sqrt(Hz) (1.12e-2..2.43e-2) = 8.98 x 2.0e-3
  #   gyroscope noise density     5.71e-4 rad/s/sqrt(Hz) (5.34e-4..8.09e-4) = 3.36 x 1.6968e-4
  #   accelerometer random walk   4.08e-2 m/s^3/sqrt(Hz) (3.34e-2..8.49e-2) = 13.6 x 3.0e-3
  #   gyroscope random walk       1.58e-3 rad/s^2/sqrt(Hz) (1.04e-3..2.75e-3) = 81 x 1.9393e-5
  # (the "random walk" is whatever grows like T^3 in the residuals: bias drift, scale and
  # misalignment errors times the motion, ASL's bias estimate's own error). One key inflates
  # both random walks: 13.6, the accelerometer's. With 81 (the gyroscope's) the pose NEES per
  # dof falls to 0.35-0.70 (too cautious); with 13.6 it is 0.33-1.90, and the estimated biases
  # are within 2 sigma of ASL's 72-100 % of the time (vio_e2e_realimu_test, 30 s of each
  # sequence with simulated tracks). The previous hand-tuned 13 / 5.5 / 1 gave NEES per dof
  # 0.32-7.8 on the same runs.
  accel_noise_inflation: 8.98
  gyro_noise_inflation: 3.36
  bias_random_walk_inflation: 13.6
  interpolation: linear        # a real IMU's signal is continuous between samples
