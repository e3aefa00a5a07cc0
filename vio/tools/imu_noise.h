// Estimates a recorded IMU's effective noise (the continuous-time densities of EuRoC's
// sensor.yaml, ImuParams) from the recording and its ground truth: the engine of
// canopy_imu_noise.
//
// Preintegrated deltas against the ground truth. The recording is cut into consecutive,
// non-overlapping windows [t_i, t_j] of each length T (ground-truth states at both ends). Each
// window is preintegrated (vio/imu/preintegration.h) at the ground-truth bias of t_i, and its
// residual r = (δθ, δp, δv) against the ground-truth states (ImuPreintegrator::computeError)
// is what the IMU's noise did over the window. The preintegration covariance is linear in the
// four variances: Σ = σ_g²·C_g + σ_a²·C_a + σ_bg²·C_bg + σ_ba²·C_ba, where C_x is the
// covariance the preintegrator propagates for a unit density x (the others negligible). Over
// the windows of one length the mean squared residuals are then, per block,
//   E|r_θ|² = σ_g²·tr C_g,θθ + σ_bg²·tr C_bg,θθ + c_θ,
//   E|r_v|² = σ_a²·tr C_a,vv + σ_ba²·tr C_ba,vv + (σ_g²·tr C_g,vv + σ_bg²·tr C_bg,vv) + c_v,
// with the traces averaged over the windows. White noise grows the residual's variance like T,
// the random walk like T³ (per axis of r_θ: T and T³/3): short windows see the white noise,
// long ones the random walk. c_θ, c_v are the ground truth's own error at the two ends, the
// same for every length (zero for a simulation). Fitting the lengths' means (least squares
// weighted by 1/E|r|², the three unknowns non-negative) gives σ_g, σ_bg and c_θ from the
// rotation, then σ_a, σ_ba and c_v from the velocity with the gyro part known. The ground
// truth's biases are removed at t_i, so a bias error of the ground truth's (ASL's batch
// estimate is not truth) counts as random walk.
//
// Allan deviation (IEEE Std 952; El-Sheimy et al., IEEE TIM 2008) on a static segment when the
// ground truth has one (speed below static_max_speed_mps for static_min_s or longer; the
// longest is used): the overlapping Allan deviation σ(τ) of each axis, and the white-noise
// density as the median of σ(τ)·√τ over τ in [allan_min_tau_s, allan_max_tau_s] (the −½ slope
// of white noise). A static segment is too short for the random walk.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_types.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

struct ImuNoiseOptions {
  std::vector<double> window_lengths_s = {0.1, 0.2, 0.5, 1.0, 2.0};
  Eigen::Vector3d gravity_w = Eigen::Vector3d(0.0, 0.0, -9.81);
  ImuInterpolation interpolation = ImuInterpolation::kLinear;
  // A window with two IMU samples further apart than this is skipped.
  double max_sample_gap_s = 0.02;
  double static_max_speed_mps = 0.01;
  double static_min_s = 2.0;
  double allan_min_tau_s = 0.02;
  double allan_max_tau_s = 0.2;
};

// The residuals of the windows of one length.
struct ImuNoiseWindows {
  double length_s = 0;
  int windows = 0;
  double rot_sq_mean = 0, vel_sq_mean = 0;  // E|r_θ|² [rad²], E|r_v|² [m²/s²]
  // Mean traces of the unit-density covariances (θθ block for the gyro terms in `rot_*`, vv
  // block in `vel_*`).
  double rot_gyro_white = 0, rot_gyro_walk = 0;
  double vel_acc_white = 0, vel_acc_walk = 0, vel_gyro_white = 0, vel_gyro_walk = 0;
  // The white-noise densities this length alone gives (everything ascribed to white noise):
  // grows with the length when there is a random walk.
  double gyro_density_alone = 0, acc_density_alone = 0;
};

struct AllanResult {
  bool found = false;  // a static segment was found
  std::int64_t begin_ns = 0, end_ns = 0;
  int samples = 0;
  double gyro_noise_density = 0, accel_noise_density = 0;  // mean over the axes
  Eigen::Vector3d gyro_axes = Eigen::Vector3d::Zero(), accel_axes = Eigen::Vector3d::Zero();
};

struct ImuNoiseEstimate {
  double gyro_noise_density = 0;   // σ_g  [rad/s/√Hz]
  double gyro_random_walk = 0;     // σ_bg [rad/s²/√Hz]
  double accel_noise_density = 0;  // σ_a  [m/s²/√Hz]
  double accel_random_walk = 0;    // σ_ba [m/s³/√Hz]
  double rot_truth_floor = 0;      // c_θ [rad²]
  double vel_truth_floor = 0;      // c_v [m²/s²]
  std::vector<ImuNoiseWindows> lengths;
  AllanResult allan;
};

// `imu`: strictly increasing stamps; `truth`: full states (pose, velocity, biases), increasing
// stamps, on the IMU's clock. kInvalidArgument when a window length is not positive, when a
// length has fewer than 10 windows inside the IMU's span, or when the fit leaves a density
// at zero (the data do not show it).
Expected<ImuNoiseEstimate> estimateImuNoise(const std::vector<datasets::ImuSample>& imu,
                                            const std::vector<datasets::GroundTruthState>& truth,
                                            const ImuNoiseOptions& options = ImuNoiseOptions());

// The four EuRoC sensor.yaml keys with a comment line per source (`comment` first).
std::string sensorYamlFragment(const ImuNoiseEstimate& e, const std::string& comment);

}  // namespace canopy::vio
