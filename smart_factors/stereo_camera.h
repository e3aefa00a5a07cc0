// StereoCamera: a rectified stereo pair (StereoCalibration) rigidly mounted on a body.
//
// Frames: T_w_b maps body (IMU) points into the world; T_b_c maps points of the rectified
// left camera frame (z forward, x right, y down) into the body, p_b = T_b_c · p_c. A stereo
// measurement is (u_left, u_right, v) in pixels; u_right is NaN for a mono-only
// observation (the point was not matched in the right image).
//
// Jacobians with respect to poses are for the right perturbation T ⊞ ξ = T · Exp(ξ),
// ξ = (ω, ρ) (core/manifold/pose3.h).
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "core/manifold/pose3.h"
#include "smart_factors/stereo_calibration.h"

namespace canopy {

// (u_left, u_right, v) [px].
using StereoMeasurement = Eigen::Vector3d;

// True when the right pixel is missing (not finite).
inline bool isMono(const StereoMeasurement& z) { return !std::isfinite(z[1]); }

class StereoCamera {
 public:
  using PoseJacobian = Eigen::Matrix<double, 3, 6>;

  StereoCamera(const StereoCalibration& calibration, const Pose3& T_b_c = Pose3())
      : K_(calibration), T_b_c_(T_b_c), T_c_b_(T_b_c.inverse()) {}

  const StereoCalibration& calibration() const { return K_; }
  const Pose3& bodyToCamera() const { return T_b_c_; }
  // T_w_c = T_w_b · T_b_c.
  Pose3 cameraPose(const Pose3& T_w_b) const { return T_w_b * T_b_c_; }

  // Projection of a point of the left camera frame, and d z / d p_c. false (outputs
  // unspecified) unless the point is in front of the camera (z > 0).
  static bool projectCamera(const StereoCalibration& K, const Eigen::Vector3d& p_c,
                            StereoMeasurement* z, Eigen::Matrix3d* d_z_d_p_c = nullptr);

  // z = π(T_c_b · T_w_b⁻¹ · p_w), all three pixels, with d z / d T_w_b and d z / d p_w
  // where non-null. false when the point is not in front of the camera.
  bool project(const Pose3& T_w_b, const Eigen::Vector3d& p_w, StereoMeasurement* z,
               PoseJacobian* d_z_d_T_w_b = nullptr, Eigen::Matrix3d* d_z_d_p_w = nullptr) const;
  // The same projection through the body frame: p_b = T_w_b⁻¹ · p_w and, where non-null,
  // d z / d p_b. Both Jacobians above factor through it (Pose3::transformTo):
  //   d z / d T_w_b = d z / d p_b · [hat(p_b)  −I],   d z / d p_w = d z / d p_b · R_w_bᵀ,
  // so a caller that only needs their products (a smart factor's Schur complement) can work
  // with 3x3 blocks instead of the 3x6 one.
  bool projectBody(const Pose3& T_w_b, const Eigen::Vector3d& p_w, StereoMeasurement* z,
                   Eigen::Vector3d* p_b, Eigen::Matrix3d* d_z_d_p_b = nullptr) const;

  // The point in the left camera frame at the depth given by the disparity u_left - u_right,
  // and d p_c / d z. false when the measurement is mono or its disparity is not positive.
  static bool backprojectCamera(const StereoCalibration& K, const StereoMeasurement& z,
                                Eigen::Vector3d* p_c, Eigen::Matrix3d* d_p_c_d_z = nullptr);
  // The same point in the world frame for a body at T_w_b, and d p_w / d z.
  bool backproject(const Pose3& T_w_b, const StereoMeasurement& z, Eigen::Vector3d* p_w,
                   Eigen::Matrix3d* d_p_w_d_z = nullptr) const;

 private:
  StereoCalibration K_;
  Pose3 T_b_c_;
  Pose3 T_c_b_;
};

// Inline: the innermost call of triangulation and of every smart factor linearization.
inline bool StereoCamera::projectCamera(const StereoCalibration& K, const Eigen::Vector3d& p_c,
                                        StereoMeasurement* z, Eigen::Matrix3d* d_z_d_p_c) {
  if (!(p_c.z() > 0.0)) return false;
  const double d = 1.0 / p_c.z();
  const double x = p_c.x();
  const double y = p_c.y();
  const double ul = K.fx * x + K.skew * y;                 // (u_left - cx)·z
  const double ur = K.fx * (x - K.baseline) + K.skew * y;  // (u_right - cx)·z
  (*z) << ul * d + K.cx, ur * d + K.cx, K.fy * y * d + K.cy;
  if (d_z_d_p_c != nullptr) {
    const double d2 = d * d;
    (*d_z_d_p_c) << K.fx * d, K.skew * d, -ul * d2,  //
        K.fx * d, K.skew * d, -ur * d2,              //
        0.0, K.fy * d, -K.fy * y * d2;
  }
  return true;
}

}  // namespace canopy
