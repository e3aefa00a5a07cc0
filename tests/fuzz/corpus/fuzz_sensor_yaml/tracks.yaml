%YAML:1.0
sensor_type: stereo_tracks
comment: "rectified pair"
T_BS:
  cols: 4
  rows: 4
  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
rate_hz: 20
resolution: [640, 480]
intrinsics: [400, 400, 320, 240]  # fx, fy, cx, cy
baseline: 0.11
pixel_noise_sigma: 0.5
