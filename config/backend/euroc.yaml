# canopy::vio::Backend parameters (vio/backend/backend_params.h). These are the built-in
# defaults: a missing key keeps its default, an unknown key is an error. Tuned on simulated
# EuRoC-like data (canopy_simulate, anchor_sim_V1_02); for a real EuRoC recording use
# euroc_real.yaml, which only inflates the IMU noise.
imu:
  # Multipliers of the IMU sensor.yaml densities. 1: trust the datasheet (right for simulated
  # data, whose noise is drawn from those values).
  accel_noise_inflation: 1.0
  gyro_noise_inflation: 1.0
  accel_random_walk_inflation: 1.0
  gyro_random_walk_inflation: 1.0
  # zero_order_hold: a sample holds over [t, t + dt) (the simulators); linear: a real IMU.
  interpolation: zero_order_hold
  # IMU gaps: an interval between keyframes with two samples more than max_gap_s apart (or a
  # keyframe more than that from its nearest sample) is not preintegrated; the keyframe goes
  # on vision with a weak constant-velocity prior (random walks below) and the bias random
  # walk, and the IMU factors resume after the gap. Each gap is reported (status imu_gap).
  max_gap_s: 0.05             # 10 sample periods at 200 Hz
  gap_velocity_sigma: 1.0     # m/s/sqrt(s), velocity random walk across a gap
  gap_rotation_sigma: 0.5     # rad/sqrt(s), rotation random walk across a gap

keyframes:
  # The time rule: a keyframe at the latest interval_s after the previous one (the maximum
  # interval). The other rules make one earlier, but not before min_interval_s; 0 turns a rule
  # off, and with all of them off (these defaults) a keyframe comes every interval_s.
  # euroc_adaptive.yaml is the adaptive policy measured against this one (README).
  interval_s: 0.2             # a keyframe every 0.2 s (every 4th frame at 20 Hz), as Kimera
  min_interval_s: 0.0         # the shortest interval for the rules below
  min_tracked_features: 0     # > 0: an early keyframe when fewer tracks of the last one remain
  min_track_fraction: 0.0     # > 0: ... when a smaller fraction of the last one's tracks remain
  max_parallax_px: 0.0        # > 0: ... when the median parallax since the last one (rotation-
                              # compensated with the gyro) exceeds this
  max_rotation_rad: 0.0       # > 0: ... when the body turned more than this (gyro) since then

window:
  lag_s: 5.0                  # keys older than newest - 5 s are marginalized (25 keyframes)
  lag_keyframes: 0            # > 0: a window of this many keyframes instead

smart_factors:
  linearization: hessian      # Schur complement (hessian) or null-space projection (jacobian)
  pixel_sigma: 1.0            # px, u_left, u_right and v
  huber_k: 2.0                # Huber threshold on each observation's whitened error
                              # (pixels / pixel_sigma); 0: plain least squares
  min_track_observations: 2   # keyframes a track needs before it becomes a factor
  outlier_threshold_px: 8.0   # a landmark whose largest reprojection error exceeds this
                              # contributes nothing (triangulation kOutlier)
  max_landmark_distance_m: 40.0
  min_disparity_px: 0.5       # right pixels below this disparity are used as mono
  retriangulation_threshold: 1.0e-5
  prediction_gate_px: 6.0     # an observation this far from its landmark projected at the
                              # IMU-predicted pose is not added (a wrong association)
  # A track still observed when its smart factor reaches the window edge becomes an explicit
  # landmark L(track) (stereo projection factors, marginalized with its newest observation):
  # one landmark per track however long it lives. false: the factor leaves with its oldest
  # pose and the track restarts as a new smart factor. Off: more accurate on tracks longer
  # than the window, but the marginal prior becomes dense over all live landmarks (+31 %
  # instructions per keyframe on long simulated tracks, 13x on the standing real clip with a
  # 1 s window; backend_params.h has the figures).
  landmark_continuity: false

smoother:
  # iSAM2 fluid relinearization thresholds per state kind (x: rotation rad / translation m).
  relinearize_rotation: 0.01
  relinearize_translation: 0.01
  relinearize_velocity: 0.01   # m/s
  relinearize_bias: 0.001
  relinearize_skip: 1
  wildfire_threshold: 0.001
  # free | frozen | fej: how the keys a marginal touches are linearized afterwards (free:
  # like any key; frozen: never again, residuals included; fej: Jacobians at their first
  # estimate, residuals at the current one). fej measures best (backend_params.h).
  marginal_linearization: fej
  threads: 1                   # linearization and elimination threads (same results for any)

initialization:
  # Prior standard deviations on the first state (a given state, e.g. ground truth).
  rotation_sigma: 1.0e-3       # rad
  position_sigma: 1.0e-3       # m
  velocity_sigma: 1.0e-2       # m/s
  accel_bias_sigma: 0.1        # m/s^2
  gyro_bias_sigma: 0.01        # rad/s
  # Static start: this much still IMU before the first frame: the means over static_block_s
  # (vibration averages out in them, motion does not) deviate from the whole mean by at most
  # the spreads.
  static_duration_s: 1.0
  static_block_s: 0.1            # s
  static_max_gyro_spread: 0.05   # rad/s
  static_max_acc_spread: 0.5     # m/s^2

zero_motion:
  enabled: true
  max_gyro: 0.02               # rad/s, bias-corrected mean rate
  max_acc: 0.2                 # m/s^2, |bias-corrected mean force| - g
  max_pixel_motion: 2.5        # px, median track motion between the two keyframes (with
                               # 1 px noise a still point moves by a median 1.67 px)
  velocity_sigma: 1.0e-3       # zero-velocity prior, m/s
  rotation_sigma: 1.0e-3       # identity between-pose factor, rad
  translation_sigma: 1.0e-3    # m

output:
  covariance_every_n_keyframes: 0   # 0: only on request (Backend::requestCovariance)

recovery:
  # When the smoother refuses an update (e.g. a singular system) it is retried once with
  # priors of these sigmas on the new state at its IMU prediction.
  rotation_sigma: 0.1
  position_sigma: 0.5
  velocity_sigma: 0.5
  bias_sigma: 0.1
  # After this many consecutive failed keyframes the back end starts a new window from the
  # last good state propagated to the next keyframe, with priors of the sigmas above
  # (status reinitialized, with the reason).
  max_consecutive_failures: 3

queues:
  max_pending_frames: 20      # frames waiting for the IMU; beyond, the oldest goes on vision
  max_outputs: 1000           # outputs not popped; beyond, the oldest is dropped (counted)
