# canopy_simulate: EuRoC-like sensors (the built-in defaults; tests check that this file loads
# to exactly those values). Every key is optional: a missing key keeps its default, an unknown
# key is an error.
trajectory:
  knot_spacing_s: 0.1     # cubic B-spline control point spacing (smooths recorded trajectories)
  max_gap_s: 1.0          # longest gap allowed between two poses of a trajectory file

imu:                      # ADIS16448 as in EuRoC's imu0/sensor.yaml
  rate_hz: 200
  gravity: 9.81           # m/s^2, along -z of the world frame
  gyroscope_noise_density: 1.6968e-04      # rad/s/sqrt(Hz)
  gyroscope_random_walk: 1.9393e-05        # rad/s^2/sqrt(Hz)
  accelerometer_noise_density: 2.0e-03     # m/s^2/sqrt(Hz)
  accelerometer_random_walk: 3.0e-03       # m/s^3/sqrt(Hz)
  initial_gyro_bias: [-0.002153, 0.020744, 0.075806]   # rad/s (EuRoC V1_02 ground truth)
  initial_acc_bias: [-0.013337, 0.103464, 0.093086]    # m/s^2

camera:                   # rectified stereo pair with EuRoC cam0 intrinsics and extrinsics
  rate_hz: 20
  resolution: [752, 480]
  intrinsics: [458.654, 457.296, 367.215, 248.375]     # fx, fy, cx, cy
  baseline: 0.11          # m
  T_BS:                   # body (IMU) <- left camera, EuRoC cam0
    cols: 4
    rows: 4
    data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
           0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
           -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
           0.0, 0.0, 0.0, 1.0]
  min_depth_m: 0.3
  max_depth_m: 15.0

tracks:
  pixel_noise_sigma: 1.0          # px on u_left, v_left, u_right (v_right = v_left)
  outlier_fraction: 0.01          # observations displaced by outlier_min_px..outlier_max_px
  outlier_min_px: 10.0
  outlier_max_px: 50.0
  max_features_per_frame: 150
  max_track_length_frames: 40     # 0: no limit
  track_loss_probability: 0.01    # per track and frame
  detect_every_n_frames: 1        # new tracks only in every n-th frame

landmarks:
  density_per_m2: 3.0             # on walls, floor and ceiling
  room_margin_m: 2.0              # the room is the trajectory's bounding box grown by this
