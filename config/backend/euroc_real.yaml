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
  # misalignment errors times the motion, ASL's bias estimate's own error). The gyroscope's
  # random walk is set to the accelerometer's 13.6, not to its measured 81, by measurement
  # (vio_e2e_realimu_test, 30 s of each sequence with simulated tracks; fixed-lag/batch ATE,
  # pose NEES per dof, gyro bias RMS normalized error after 10 s, over V1_01..V2_02):
  #   gyro x13.6: ATE ratio 0.79-1.41, NEES/dof 0.33-1.90, gyro bias z RMS 0.86-1.70
  #   gyro x30:   ATE ratio 0.92-1.77, NEES/dof 0.37-1.41, gyro bias z RMS 1.01-1.47
  #   gyro x81:   ATE ratio 1.07-1.85, NEES/dof 0.35-1.13, gyro bias z RMS 0.88-1.24
  # (the looser gyro walk makes the biases more consistent and the poses less accurate). The
  # previous hand-tuned 13 / 5.5 / 1 gave NEES per dof 0.32-7.8 on the same runs.
  accel_noise_inflation: 8.98
  gyro_noise_inflation: 3.36
  accel_random_walk_inflation: 13.6
  gyro_random_walk_inflation: 13.6
  interpolation: linear        # a real IMU's signal is continuous between samples
