# Back end parameters for a real EuRoC recording (with a front end writing mav0/tracks0/):
# the defaults of euroc.yaml except where noted.
imu:
  # The ADIS16448 datasheet densities in EuRoC's imu0/sensor.yaml are too optimistic for the
  # real sensor on the MAV: on V1_02 the residuals of the preintegrated IMU against the ground
  # truth are ~13x (accelerometer) and ~5.5x (gyroscope) larger than they predict (measured
  # by the author of vio/imu on V1_02's ground truth).
  accel_noise_inflation: 13.0
  gyro_noise_inflation: 5.5
  interpolation: linear        # a real IMU's signal is continuous between samples
