keyframes:
  interval_s: 0.3
  min_interval_s: 0.2
  min_track_fraction: 0.6
  max_parallax_px: 10
  max_rotation_rad: 0.1
