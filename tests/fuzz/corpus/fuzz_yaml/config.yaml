# a parameter file
%YAML:1.0
smoother:
  lag_s: 1.5
  relinearize: true
  thresholds: [0.1, 0.05, 1e-3]
imu:
  - name: "imu0"
    rate_hz: 200
  - name: 'imu1'
    rate_hz: 400
T_cam_imu:
  - [1, 0, 0, 0.1]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
map: {a: 1, b: [2, 3], c: {d: x}}
empty:
