# Adaptive keyframe selection (vio/backend/keyframe_policy.h; README, "Keyframe selection"):
# the defaults of euroc.yaml except the keyframes section. A keyframe at the latest 0.3 s after
# the previous one, and from 0.2 s on (so never more than 5 per second, the fixed policy's
# rate) as soon as the previous keyframe's tracks are lost or moved, or the body turns.
# Measured against the fixed 0.2 s interval (vio_e2e_keyframes_test: six EuRoC trajectories,
# simulated sensors, 30 s, seeds 1-6): the same mean ATE (0.0081 m) at 4.25 instead of
# 5.00 keyframes/s; per sequence from -22 % to +19 % (README table). Not the default: it is no
# worse on the mean, not on every sequence.
keyframes:
  interval_s: 0.3             # the maximum interval
  min_interval_s: 0.2         # no early keyframe before this
  min_track_fraction: 0.6     # early when fewer than 60 % of the last keyframe's tracks remain
  max_parallax_px: 10.0       # ... or their median parallax (gyro rotation taken out) > 10 px
  max_rotation_rad: 0.1       # ... or the body turned more than 0.1 rad (5.7 deg)
