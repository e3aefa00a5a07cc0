// Value types of the EuRoC ASL layout and of Canopy's `mav0/tracks0/` folder (DESIGN.md,
// "File formats"). Plain structs, cheap to copy, shared by the readers, the writers, the
// simulator and the back end that consumes them.
//
// Frames and units follow DESIGN.md: T_w_b maps body (IMU) points into the world, T_b_c maps
// camera points into the body (EuRoC's T_BS), time is int64 nanoseconds, SI units, radians.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/manifold/pose3.h"

namespace canopy::datasets {

// One IMU row of `imu0/data.csv`. EuRoC's column order is gyro (w_RS_S) first, then the
// specific force (a_RS_S), both in the IMU frame.
struct ImuSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();   // m/s², specific force
};

// One row of `state_groundtruth_estimate0/data.csv` (17 columns): the full navigation state
// of the body, with the IMU biases at that time.
struct GroundTruthState {
  std::int64_t t_ns = 0;
  Pose3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();        // m/s, world frame
  Eigen::Vector3d bias_gyro = Eigen::Vector3d::Zero();  // rad/s, body frame
  Eigen::Vector3d bias_acc = Eigen::Vector3d::Zero();   // m/s², body frame
};

// A pose with a timestamp, e.g. one line of a TUM trajectory (`t tx ty tz qx qy qz qw`).
struct StampedPose {
  std::int64_t t_ns = 0;
  Pose3 T_w_b;
};

// One entry of `cam0/data.csv` or `cam1/data.csv`.
struct ImageEntry {
  std::int64_t t_ns = 0;
  std::string filename;  // as written in the csv, e.g. "1403715273262142976.png"
  std::string path;      // <camera folder>/data/<filename>
};

// One observation of a feature track in a rectified stereo pair (pixels). The right
// observation is absent (both NaN) for a mono-only observation.
struct StereoObservation {
  std::int64_t track_id = 0;  // ≥ 0, stable while tracked, never reused
  double u_left = 0.0;
  double v_left = 0.0;
  double u_right = std::nan("");
  double v_right = std::nan("");

  bool hasRight() const { return !std::isnan(u_right); }
};

// All observations of one stereo frame. An empty frame is a frame in which nothing was
// observed (written as a single row with track_id -1).
struct StereoFrame {
  std::int64_t t_ns = 0;
  std::vector<StereoObservation> observations;
};

// `tracks0/sensor.yaml`: the rectified stereo pair the tracks are expressed in.
struct StereoTracksCalibration {
  Pose3 T_b_c;  // body <- rectified left camera
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  double baseline = 0.0;  // m, right camera at +x of the left one
  int width = 0, height = 0;
  double rate_hz = 0.0;
  std::optional<double> pixel_noise_sigma;  // px, when the writer states it
  std::string comment;
};

// `imu0/sensor.yaml`: continuous-time noise densities and bias random walks.
struct ImuSensorInfo {
  Pose3 T_b_s;  // body <- IMU (identity for EuRoC: the body is the IMU)
  double rate_hz = 0.0;
  double gyro_noise_density = 0.0;  // rad/s/√Hz
  double gyro_random_walk = 0.0;    // rad/s²/√Hz
  double acc_noise_density = 0.0;   // m/s²/√Hz
  double acc_random_walk = 0.0;     // m/s³/√Hz
  std::string comment;
};

// `cam0/sensor.yaml`, `cam1/sensor.yaml`: an unrectified EuRoC camera.
struct CameraSensorInfo {
  Pose3 T_b_c;  // body <- camera
  double rate_hz = 0.0;
  int width = 0, height = 0;
  std::string camera_model;                              // "pinhole"
  Eigen::Vector4d intrinsics = Eigen::Vector4d::Zero();  // fu, fv, cu, cv
  std::string distortion_model;                          // "radial-tangential"
  std::vector<double> distortion_coefficients;
  std::string comment;
};

}  // namespace canopy::datasets
