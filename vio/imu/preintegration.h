// ImuPreintegrator: on-manifold preintegration of IMU samples between two keyframes i and j
// (Forster, Carlone, Dellaert, Scaramuzza, "On-Manifold Preintegration for Real-Time
// Visual-Inertial Odometry", TRO 2017; equation numbers below refer to it).
//
// With the bias fixed at the linearization bias b̄ (ImuBias, IMU frame) and the body-frame
// samples â = R_b_s(ã - b̄_a), ω̂ = R_b_s(ω̃ - b̄_g), each sample of duration dt updates
//   Δp ← Δp + Δv·dt + ½·ΔR_m·â·dt²,   Δv ← Δv + ΔR_m·â·dt,   ΔR ← ΔR·Exp(ω̂·dt),
// with ΔR_m = ΔR·Exp(½ω̂dt) the attitude at mid-step: eq. (24) with the force rotated at the
// midpoint, which makes the scheme second order (preintegration.cc says why it matters).
// For another bias b = b̄ + δb the deltas are corrected to first order (eq. 44):
//   ΔR(b) = ΔR·Exp(∂ΔR/∂b_g·δb_g),  Δv(b) = Δv + ∂Δv/∂b_a·δb_a + ∂Δv/∂b_g·δb_g,  same for Δp.
//
// Error state and ORDER used everywhere in vio/imu (covariance, residuals, Jacobians):
//   (δθ, δp, δv, δb_a, δb_g) ∈ R¹⁵ — rotation, position, velocity, accel bias, gyro bias.
// The first nine are the NavState tangent (core/manifold/nav_state.h), the last six the
// ImuBias tangent (acc, gyro). The error is "truth ⊟ estimate" in the factor's chart:
//   R_iᵀR_j = ΔR(b_i)·Exp(δθ),  R_iᵀ(p_j - p_i - v_i·Δt - ½gΔt²) = Δp(b_i) + δp,
//   R_iᵀ(v_j - v_i - gΔt) = Δv(b_i) + δv,  b_j - b_i = δb,
// so that the factors' residual at the true states *is* this error and covariance() is
// its covariance. The bias random walk enters δb and, through the bias Jacobians of the
// partial intervals, δθ, δp, δv (the combined-factor covariance of Carlone's CombinedImuFactor,
// Forster eq. (62) extended by the bias rows). In Mode::kConstantBias the random walk is left
// out (the bias is constant over the interval; a BiasBetweenFactor models its drift): the
// bias blocks of covariance() are then zero.
//
// Samples: integrate(acc, gyro, dt) takes one sample held constant over dt (any dt > 0, so a
// caller may split a sample at a keyframe time itself). integrateInterval() does the split:
// it integrates a time-stamped sample buffer over exactly [t_begin, t_end], with the sample
// straddling either end cut at the keyframe time (see ImuInterpolation), so that the
// intervals [t0, t1], [t1, t2] of consecutive keyframes together integrate the same signal as
// [t0, t2].
//
// integrate(), predict() and computeError() use fixed-size Eigen types only: no allocation.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/common/status.h"
#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "core/manifold/pose3.h"
#include "core/manifold/rot3.h"
#include "vio/imu/imu_params.h"

namespace canopy::vio {

using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;

// One IMU sample: time [ns], specific force [m/s²] and angular rate [rad/s], IMU frame.
struct ImuSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
};

// How a sample buffer represents the continuous signal between samples.
enum class ImuInterpolation {
  // Sample k holds over [t_k, t_k+1) (EuRoC-style simulators): a straddling sample is
  // integrated with its own value over the part of its interval inside [t_begin, t_end].
  kZeroOrderHold,
  // The signal is linear between samples (real IMUs): each piece [a, b] is integrated with
  // the signal at its midpoint, the mean of the interpolated values at a and b
  // (second-order accurate; OpenVINS does the same at camera times).
  kLinear,
};

class ImuPreintegrator {
 public:
  enum class Mode {
    kCombined,      // bias random walk propagated: for CombinedImuFactor
    kConstantBias,  // measurement noise only: for ImuFactor + BiasBetweenFactor
  };

  // `params` must be valid (ImuParams::validate()); checked.
  explicit ImuPreintegrator(const ImuParams& params, const ImuBias& bias_lin = ImuBias(),
                            Mode mode = Mode::kCombined);

  // Starts a new interval at the bias `bias_lin` (usually the latest estimate of B(i)).
  void reset(const ImuBias& bias_lin);
  void reset() { reset(bias_lin_); }

  // Integrates one sample (IMU frame) held constant over dt [s]. kInvalidArgument (and no
  // change) when dt is not positive and finite or a sample value is not finite.
  Status integrate(const Eigen::Vector3d& acc, const Eigen::Vector3d& gyro, double dt);

  // Integrates `samples[0..count)` (strictly increasing t_ns) over [t_begin_ns, t_end_ns]:
  // pieces of the sample intervals inside it, the straddling ones cut at t_begin and t_end.
  // Needs samples[0].t_ns ≤ t_begin_ns < t_end_ns ≤ samples[count-1].t_ns. Errors
  // (kInvalidArgument / kFailedPrecondition, naming the timestamps): an empty or reversed
  // interval, time going backwards or repeating in the buffer, a buffer that does not cover
  // the interval, a non-finite sample. All checks run before anything is integrated, so on
  // error the preintegrator is unchanged.
  Status integrateInterval(const ImuSample* samples, std::size_t count, std::int64_t t_begin_ns,
                           std::int64_t t_end_ns,
                           ImuInterpolation interpolation = ImuInterpolation::kLinear);
  Status integrateInterval(const std::vector<ImuSample>& samples, std::int64_t t_begin_ns,
                           std::int64_t t_end_ns,
                           ImuInterpolation interpolation = ImuInterpolation::kLinear) {
    return integrateInterval(samples.data(), samples.size(), t_begin_ns, t_end_ns, interpolation);
  }

  // The state at j from the state at i and the bias b_i (first-order bias correction):
  //   R_j = R_i·ΔR(b_i),  p_j = p_i + v_iΔt + ½gΔt² + R_i·Δp(b_i),  v_j = v_i + gΔt + R_i·Δv(b_i).
  NavState predict(const NavState& state_i, const ImuBias& bias_i) const;

  // Bias-corrected deltas (eq. 44).
  Rot3 correctedDeltaR(const ImuBias& bias) const;
  Eigen::Vector3d correctedDeltaP(const ImuBias& bias) const;
  Eigen::Vector3d correctedDeltaV(const ImuBias& bias) const;

  // The 9-dim residual (δθ, δp, δv) of the states (see the top comment),
  //   r_θ = Log(ΔR(b_i)ᵀ·R_iᵀR_j),  r_p = R_iᵀ(p_j - p_i - v_iΔt - ½gΔt²) - Δp(b_i),
  //   r_v = R_iᵀ(v_j - v_i - gΔt) - Δv(b_i),
  // with Jacobians (right perturbations, Pose3 tangent (ω, ρ)) where non-null (Forster
  // Appendix C, eq. (71)-(73) adapted to the Pose3 chart).
  void computeError(const Pose3& T_w_i, const Eigen::Vector3d& v_i, const Pose3& T_w_j,
                    const Eigen::Vector3d& v_j, const ImuBias& bias_i, Vector9d* r,
                    Eigen::Matrix<double, 9, 6>* d_r_d_T_i, Eigen::Matrix<double, 9, 3>* d_r_d_v_i,
                    Eigen::Matrix<double, 9, 6>* d_r_d_T_j, Eigen::Matrix<double, 9, 3>* d_r_d_v_j,
                    Eigen::Matrix<double, 9, 6>* d_r_d_b_i) const;

  // Raw (uncorrected) deltas at bias_lin().
  const Rot3& deltaR() const { return delta_R_; }
  const Eigen::Vector3d& deltaP() const { return delta_p_; }
  const Eigen::Vector3d& deltaV() const { return delta_v_; }
  double deltaT() const { return delta_t_; }
  int numSamples() const { return num_samples_; }
  // Bias Jacobians at bias_lin() (ΔR's in the right-perturbation sense of eq. 44).
  const Eigen::Matrix3d& dR_dbg() const { return dR_dbg_; }
  const Eigen::Matrix3d& dP_dba() const { return dP_dba_; }
  const Eigen::Matrix3d& dP_dbg() const { return dP_dbg_; }
  const Eigen::Matrix3d& dV_dba() const { return dV_dba_; }
  const Eigen::Matrix3d& dV_dbg() const { return dV_dbg_; }
  // 15x15 covariance in the order (δθ, δp, δv, δb_a, δb_g).
  const Matrix15d& covariance() const { return cov_; }
  // Its (δθ, δp, δv) block.
  Matrix9d navCovariance() const { return cov_.topLeftCorner<9, 9>(); }

  const ImuBias& biasLin() const { return bias_lin_; }
  const ImuParams& params() const { return params_; }
  Mode mode() const { return mode_; }

 private:
  // integrate() after the input checks.
  void integrateChecked(const Eigen::Vector3d& acc, const Eigen::Vector3d& gyro, double dt);

  ImuParams params_;
  Mode mode_;
  bool rotate_samples_;  // T_b_s has a rotation other than identity
  ImuBias bias_lin_;

  Rot3 delta_R_;
  Eigen::Vector3d delta_p_;
  Eigen::Vector3d delta_v_;
  double delta_t_ = 0.0;
  int num_samples_ = 0;
  Eigen::Matrix3d dR_dbg_, dP_dba_, dP_dbg_, dV_dba_, dV_dbg_;
  Matrix15d cov_;
};

}  // namespace canopy::vio
