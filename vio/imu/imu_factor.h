// ImuFactor: the preintegrated IMU between keyframes i and j with the bias held constant over
// the interval, on the five keys X_i (Pose3 T_w_b), V_i (Vector3 v_w), X_j, V_j and B_i
// (ImuBias), with the 9-dim residual (r_θ, r_p, r_v) of ImuPreintegrator::computeError
// (order and chart in vio/imu/preintegration.h; Forster et al., TRO 2017, eq. (45)). Its noise
// is the (δθ, δp, δv) block of the preintegrated covariance. The bias drift is then modelled
// by a separate BiasBetweenFactor (vio/imu/bias_between_factor.h) on B_i, B_j: the split
// GTSAM's ImuFactor + BetweenFactor<imuBias> users know. Preintegrate in
// Mode::kConstantBias for it (the random walk belongs to the bias factor).
#pragma once

#include <memory>

#include "core/common/expected.h"
#include "core/graph/fixed_size_factor.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

class ImuFactor : public FixedSizeFactor<ImuFactor, 9, Pose3, Eigen::Vector3d, Pose3,
                                         Eigen::Vector3d, ImuBias> {
  using Base =
      FixedSizeFactor<ImuFactor, 9, Pose3, Eigen::Vector3d, Pose3, Eigen::Vector3d, ImuBias>;

 public:
  using typename Base::Residual;
  using JPose = Base::Jacobian<Pose3>;
  using JVel = Base::Jacobian<Eigen::Vector3d>;
  using JBias = Base::Jacobian<ImuBias>;

  // Noise from pim.navCovariance(). kFailedPrecondition when `pim` is not in
  // Mode::kConstantBias or holds no samples; kNotPositiveDefinite from the noise model.
  static Expected<std::unique_ptr<ImuFactor>> create(Key x_i, Key v_i, Key x_j, Key v_j, Key b_i,
                                                     const ImuPreintegrator& pim);
  ImuFactor(Key x_i, Key v_i, Key x_j, Key v_j, Key b_i, const ImuPreintegrator& pim,
            NoiseModel noise);

  bool evaluate(const Pose3& T_w_i, const Eigen::Vector3d& v_i, const Pose3& T_w_j,
                const Eigen::Vector3d& v_j, const ImuBias& b_i, Residual* r, JPose* d_r_d_T_i,
                JVel* d_r_d_v_i, JPose* d_r_d_T_j, JVel* d_r_d_v_j, JBias* d_r_d_b_i) const {
    pim_.computeError(T_w_i, v_i, T_w_j, v_j, b_i, r, d_r_d_T_i, d_r_d_v_i, d_r_d_T_j, d_r_d_v_j,
                      d_r_d_b_i);
    return true;
  }

  const ImuPreintegrator& preintegrated() const { return pim_; }

 private:
  ImuPreintegrator pim_;
};

}  // namespace canopy::vio
