// ImuBias: accelerometer and gyroscope biases of an IMU, both in the IMU (body) frame:
// acc in m/s², gyro in rad/s. A vector space: tangent δ = (δ_acc, δ_gyro), X ⊞ δ = X + δ.
#pragma once

#include <Eigen/Core>

namespace canopy {

struct ImuBias {
  using Tangent = Eigen::Matrix<double, 6, 1>;
  static constexpr int kDim = 6;

  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();

  ImuBias() = default;
  ImuBias(const Eigen::Vector3d& acc_bias, const Eigen::Vector3d& gyro_bias)
      : acc(acc_bias), gyro(gyro_bias) {}

  Tangent vector() const {
    Tangent v;
    v << acc, gyro;
    return v;
  }
  ImuBias boxplus(const Tangent& d) const { return {acc + d.head<3>(), gyro + d.tail<3>()}; }
  Tangent boxminus(const ImuBias& a) const { return vector() - a.vector(); }
};

}  // namespace canopy
