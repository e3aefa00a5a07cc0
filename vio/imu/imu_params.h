// ImuParams: the noise model and geometry of an IMU, as the preintegrator and the IMU factors
// use them.
//
// Noise terms are the continuous-time densities of EuRoC's and Kalibr's sensor.yaml:
//   gyro_noise_density    σ_g  [rad/s/√Hz]    white noise on the angular rate
//   accel_noise_density   σ_a  [m/s²/√Hz]     white noise on the specific force
//   gyro_random_walk      σ_bg [rad/s²/√Hz]   derivative of the gyro bias is white noise
//   accel_random_walk     σ_ba [m/s³/√Hz]     derivative of the accel bias is white noise
// A sample integrated over dt therefore has the discrete noise σ_d = σ_c/√dt, and a bias
// drifts by σ_b·√dt over dt (Forster et al., TRO 2017, eq. (51); Crassidis 2006).
//
// Frames: the state's body frame b is what X(k) = T_w_b is about; the IMU (sensor) frame s
// is where the samples are measured. T_b_s maps IMU points into the body (EuRoC's T_BS). Only
// its rotation is applied to the samples: a lever arm (translation) would need the angular
// acceleration, which a gyro does not measure, so validate() rejects a non-zero translation
// (express the state in the IMU frame instead, as EuRoC does with its identity T_BS).
// Biases (ImuBias) are in the IMU frame. Gravity is in the world frame (−z by convention).
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/common/expected.h"
#include "core/common/status.h"
#include "core/manifold/pose3.h"

namespace canopy::vio {

struct ImuParams {
  Eigen::Vector3d gravity_w = Eigen::Vector3d(0.0, 0.0, -9.81);  // [m/s²], world frame

  double gyro_noise_density = 0.0;   // σ_g  [rad/s/√Hz]
  double accel_noise_density = 0.0;  // σ_a  [m/s²/√Hz]
  double gyro_random_walk = 0.0;     // σ_bg [rad/s²/√Hz]
  double accel_random_walk = 0.0;    // σ_ba [m/s³/√Hz]
  // Continuous-time density of the error made by integrating the velocity into the position
  // (GTSAM's integrationCovariance), [m/s/√Hz]: adds σ_int²·dt to the Δp covariance per
  // sample. 0 disables it.
  double integration_sigma = 0.0;

  // Standard deviation of the bias at the first keyframe, for the caller's prior on B(0)
  // (Kimera's imu_bias_init_sigma). Not used by the preintegration.
  double initial_accel_bias_sigma = 0.1;  // [m/s²]
  double initial_gyro_bias_sigma = 0.01;  // [rad/s]

  Pose3 T_b_s;           // IMU (sensor) -> body; rotation only (see above)
  double rate_hz = 0.0;  // nominal sample rate (informational; 0 when unknown)

  // The EuRoC defaults: ADIS16448 datasheet values of EuRoC's imu0/sensor.yaml.
  static ImuParams euroc();

  // kInvalidArgument naming the field when a density or random walk is not positive and
  // finite, integration_sigma is negative, gravity is not finite, or T_b_s has a translation.
  Status validate() const;

  // EuRoC imu0/sensor.yaml (also Kimera's ImuParams.yaml): gyroscope_noise_density,
  // gyroscope_random_walk, accelerometer_noise_density, accelerometer_random_walk (required),
  // T_BS {rows, cols, data} and rate_hz (optional), and Kimera's optional n_gravity,
  // imu_integration_sigma and imu_bias_init_sigma. Errors name the file, line and key.
  static Expected<ImuParams> fromEurocYaml(const std::string& path);
  // Kalibr imu.yaml (and OpenVINS's kalibr_imu_chain.yaml): the map `imu_name` with the same
  // four noise keys, T_i_b (body -> IMU, 4x4, optional) and update_rate (optional). OpenVINS's
  // intrinsic matrices Tw, Ta, R_IMUtoGYRO, R_IMUtoACC (must be identity) and Tg (must be
  // zero) are checked when present: Canopy does not model IMU intrinsics.
  static Expected<ImuParams> fromKalibrYaml(const std::string& path,
                                            const std::string& imu_name = "imu0");
};

}  // namespace canopy::vio
