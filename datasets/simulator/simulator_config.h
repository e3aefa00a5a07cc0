// Everything the simulator can be told, with EuRoC-like defaults (the values of
// config/simulator/euroc_like.yaml): the ADIS16448 noise densities and random walks of EuRoC's
// imu0/sensor.yaml, the cam0 intrinsics and T_BS, a 0.11 m baseline, 752x480 at 20 Hz, IMU at
// 200 Hz.
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/common/expected.h"
#include "core/manifold/pose3.h"

namespace canopy::datasets {

// EuRoC cam0 T_BS (body <- camera), used as the rectified left camera.
Pose3 eurocCam0TBs();

struct SimulatorConfig {
  // trajectory:
  double knot_spacing_s = 0.1;  // B-spline control point spacing
  double max_gap_s = 1.0;       // longest gap allowed between two input poses

  // imu:
  double imu_rate_hz = 200.0;
  double gravity = 9.81;                  // m/s², along -z of the world
  double gyro_noise_density = 1.6968e-4;  // rad/s/√Hz
  double gyro_random_walk = 1.9393e-5;    // rad/s²/√Hz
  double acc_noise_density = 2.0e-3;      // m/s²/√Hz
  double acc_random_walk = 3.0e-3;        // m/s³/√Hz
  Eigen::Vector3d initial_gyro_bias = Eigen::Vector3d(-0.002153, 0.020744, 0.075806);
  Eigen::Vector3d initial_acc_bias = Eigen::Vector3d(-0.013337, 0.103464, 0.093086);

  // camera: rectified stereo pair.
  double camera_rate_hz = 20.0;
  int width = 752;
  int height = 480;
  double fx = 458.654, fy = 457.296, cx = 367.215, cy = 248.375;
  double baseline = 0.11;
  Pose3 T_b_c = eurocCam0TBs();
  double min_depth_m = 0.3;
  double max_depth_m = 15.0;

  // tracks:
  double pixel_noise_sigma = 1.0;  // px, on u_left, v_left, u_right (v_right = v_left)
  double outlier_fraction = 0.01;  // observations displaced by outlier_min..max px
  double outlier_min_px = 10.0;
  double outlier_max_px = 50.0;
  int max_features_per_frame = 150;
  int max_track_length_frames = 40;      // 0: no limit
  double track_loss_probability = 0.01;  // per frame and track
  int detect_every_n_frames = 1;         // new tracks start only in these frames

  // landmarks: on the walls, floor and ceiling of the trajectory's bounding box grown by
  // room_margin_m.
  double landmark_density_per_m2 = 3.0;
  double room_margin_m = 2.0;

  // Limits that keep a simulation's memory and output bounded (an absurd value is refused,
  // never an abort or a dataset of 1e300): IMU rate ≤ kMaxImuRateHz, image sides ≤
  // kMaxImageSide, features per frame ≤ kMaxFeaturesPerFrame, room margin ≤ kMaxRoomMarginM;
  // every number finite. The landmark count and the duration are bounded by the Simulator.
  static constexpr double kMaxImuRateHz = 10000.0;
  static constexpr int kMaxImageSide = 16384;
  static constexpr int kMaxFeaturesPerFrame = 100000;
  static constexpr double kMaxRoomMarginM = 1000.0;

  // Checks ranges and consistency (integer IMU period in ns, camera rate dividing the IMU
  // rate, the limits above, ...); kInvalidArgument naming the offending key.
  Status validate() const;
};

// Reads a yaml config: sections trajectory, imu, camera, tracks, landmarks, each key optional
// (the default stays); an unknown section or key is an error (a typo must not pass silently).
Expected<SimulatorConfig> loadSimulatorConfig(const std::string& path);

}  // namespace canopy::datasets
