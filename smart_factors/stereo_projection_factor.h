// StereoProjectionFactor: one stereo observation of an explicit landmark, the reference
// that SmartStereoFactor is checked against (and the landmark-based alternative for batch
// problems). Residual r = π(T_c_b · T_w_b⁻¹ · p_w) - z [px], dim 3, on a pose X(k) (Pose3
// T_w_b) and a landmark L(j) (Eigen::Vector3d p_w); stereo_camera.h gives π and its
// Jacobians (right perturbation of T_w_b). For a mono observation (u_right NaN) the u_right
// row of r and of both Jacobians is zero, so with an isotropic or diagonal noise model it
// adds nothing. A point behind the camera makes the factor undefined there (contributes
// nothing, FixedSizeFactor).
#pragma once

#include <utility>

#include "core/graph/fixed_size_factor.h"
#include "smart_factors/stereo_camera.h"

namespace canopy {

class StereoProjectionFactor
    : public FixedSizeFactor<StereoProjectionFactor, 3, Pose3, Eigen::Vector3d> {
  using Base = FixedSizeFactor<StereoProjectionFactor, 3, Pose3, Eigen::Vector3d>;

 public:
  StereoProjectionFactor(Key pose, Key landmark, const StereoMeasurement& z,
                         const StereoCamera& camera, NoiseModel noise)
      : Base({pose, landmark}, std::move(noise)), z_(z), mono_(isMono(z)), camera_(camera) {}

  bool evaluate(const Pose3& T_w_b, const Eigen::Vector3d& p_w, Residual* r,
                Jacobian<Pose3>* d_r_d_T_w_b, Jacobian<Eigen::Vector3d>* d_r_d_p_w) const {
    StereoMeasurement zhat;
    if (!camera_.project(T_w_b, p_w, &zhat, d_r_d_T_w_b, d_r_d_p_w)) return false;
    *r = zhat - z_;
    if (mono_) {
      (*r)[1] = 0.0;
      if (d_r_d_T_w_b != nullptr) d_r_d_T_w_b->row(1).setZero();
      if (d_r_d_p_w != nullptr) d_r_d_p_w->row(1).setZero();
    }
    return true;
  }

  const StereoMeasurement& measured() const { return z_; }
  const StereoCamera& camera() const { return camera_; }

 private:
  StereoMeasurement z_;
  bool mono_;
  StereoCamera camera_;
};

}  // namespace canopy
