// BiasBetweenFactor: the IMU bias random walk between keyframes i and j, for use with the
// 9-dim ImuFactor: r = b_j ⊟ b_i = (b_j.acc - b_i.acc, b_j.gyro - b_i.gyro), order (acc, gyro)
// as the ImuBias tangent. A random walk with densities σ_ba, σ_bg (ImuParams) drifts with
// covariance diag(σ_ba²·Δt·I, σ_bg²·Δt·I) over Δt, which create() uses as the noise.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "core/common/expected.h"
#include "core/graph/fixed_size_factor.h"
#include "vio/imu/imu_params.h"

namespace canopy::vio {

class BiasBetweenFactor : public FixedSizeFactor<BiasBetweenFactor, 6, ImuBias, ImuBias> {
  using Base = FixedSizeFactor<BiasBetweenFactor, 6, ImuBias, ImuBias>;

 public:
  using typename Base::Residual;
  using JBias = Base::Jacobian<ImuBias>;

  BiasBetweenFactor(Key b_i, Key b_j, NoiseModel noise) : Base({b_i, b_j}, std::move(noise)) {}

  // The random-walk noise over `dt_s` seconds; kInvalidArgument when dt_s ≤ 0 or the
  // params' random walks are not positive.
  static Expected<std::unique_ptr<BiasBetweenFactor>> create(Key b_i, Key b_j,
                                                             const ImuParams& params, double dt_s) {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
      return Status(StatusCode::kInvalidArgument, "BiasBetweenFactor " + b_i.toString() + " -> " +
                                                      b_j.toString() +
                                                      ": dt = " + std::to_string(dt_s) + " s");
    }
    Eigen::Matrix<double, 6, 1> sigmas;
    sigmas.head<3>().setConstant(params.accel_random_walk * std::sqrt(dt_s));
    sigmas.tail<3>().setConstant(params.gyro_random_walk * std::sqrt(dt_s));
    Expected<NoiseModel> noise = NoiseModel::diagonal(sigmas);
    if (!noise.isOk()) return noise.status();
    return std::make_unique<BiasBetweenFactor>(b_i, b_j, std::move(noise).value());
  }

  bool evaluate(const ImuBias& b_i, const ImuBias& b_j, Residual* r, JBias* d_r_d_b_i,
                JBias* d_r_d_b_j) const {
    *r = b_j.boxminus(b_i);
    if (d_r_d_b_i != nullptr) *d_r_d_b_i = -JBias::Identity();
    if (d_r_d_b_j != nullptr) *d_r_d_b_j = JBias::Identity();
    return true;
  }
};

}  // namespace canopy::vio
