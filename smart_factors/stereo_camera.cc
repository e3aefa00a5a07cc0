#include "smart_factors/stereo_camera.h"

namespace canopy {

bool StereoCamera::projectBody(const Pose3& T_w_b, const Eigen::Vector3d& p_w,
                               StereoMeasurement* z, Eigen::Vector3d* p_b,
                               Eigen::Matrix3d* d_z_d_p_b) const {
  *p_b = T_w_b.transformTo(p_w, nullptr, nullptr);
  // p_c = T_c_b · p_b, so d z / d p_b = d z / d p_c · R_c_b.
  const Eigen::Matrix3d& R_c_b = T_c_b_.rotation().matrix();
  const Eigen::Vector3d p_c = R_c_b * *p_b + T_c_b_.translation();
  Eigen::Matrix3d d_z_d_pc;
  if (!projectCamera(K_, p_c, z, d_z_d_p_b != nullptr ? &d_z_d_pc : nullptr)) return false;
  if (d_z_d_p_b != nullptr) d_z_d_p_b->noalias() = d_z_d_pc * R_c_b;
  return true;
}

bool StereoCamera::project(const Pose3& T_w_b, const Eigen::Vector3d& p_w, StereoMeasurement* z,
                           PoseJacobian* d_z_d_T_w_b, Eigen::Matrix3d* d_z_d_p_w) const {
  const bool want_jacobians = d_z_d_T_w_b != nullptr || d_z_d_p_w != nullptr;
  Eigen::Vector3d p_b;
  Eigen::Matrix3d d_z_d_pb;
  if (!projectBody(T_w_b, p_w, z, &p_b, want_jacobians ? &d_z_d_pb : nullptr)) return false;
  if (d_z_d_T_w_b != nullptr) {
    d_z_d_T_w_b->leftCols<3>().noalias() = d_z_d_pb * Rot3::hat(p_b);
    d_z_d_T_w_b->rightCols<3>() = -d_z_d_pb;
  }
  if (d_z_d_p_w != nullptr) d_z_d_p_w->noalias() = d_z_d_pb * T_w_b.rotation().matrix().transpose();
  return true;
}

bool StereoCamera::backprojectCamera(const StereoCalibration& K, const StereoMeasurement& z,
                                     Eigen::Vector3d* p_c, Eigen::Matrix3d* d_p_c_d_z) {
  if (isMono(z)) return false;
  const double disparity = z[0] - z[1];
  if (!(disparity > 0.0)) return false;
  // Invert the projection (stereo_calibration.h): depth Z = fx·b / disparity, then
  // y/Z = (v - cy)/fy and x/Z = (u_left - cx - skew·y/Z)/fx.
  const double depth = K.fxb() / disparity;
  const double c = (z[2] - K.cy) / K.fy;
  const double a = (z[0] - K.cx - K.skew * c) / K.fx;
  *p_c << a * depth, c * depth, depth;
  if (d_p_c_d_z != nullptr) {
    // d depth / d(u_left, u_right, v) = (-1, 1, 0)·fx·b / disparity².
    const double dd = depth / disparity;
    (*d_p_c_d_z) << depth / K.fx - a * dd, a * dd, -K.skew * depth / (K.fx * K.fy),  //
        -c * dd, c * dd, depth / K.fy,                                               //
        -dd, dd, 0.0;
  }
  return true;
}

bool StereoCamera::backproject(const Pose3& T_w_b, const StereoMeasurement& z, Eigen::Vector3d* p_w,
                               Eigen::Matrix3d* d_p_w_d_z) const {
  Eigen::Vector3d p_c;
  if (!backprojectCamera(K_, z, &p_c, d_p_w_d_z)) return false;
  const Pose3 T_w_c = cameraPose(T_w_b);
  *p_w = T_w_c * p_c;
  if (d_p_w_d_z != nullptr) *d_p_w_d_z = T_w_c.rotation().matrix() * *d_p_w_d_z;
  return true;
}

}  // namespace canopy
