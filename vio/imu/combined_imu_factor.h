// CombinedImuFactor: the preintegrated IMU between keyframes i and j, on the six keys
// X_i (Pose3 T_w_b), V_i (Vector3 v_w), B_i (ImuBias), X_j, V_j, B_j, with a 15-dim residual
// in the order of vio/imu/preintegration.h:
//   r = (r_θ, r_p, r_v, r_ba, r_bg),
//   (r_θ, r_p, r_v) = ImuPreintegrator::computeError (Forster et al., TRO 2017, eq. (45)),
//   (r_ba, r_bg) = b_j - b_i  (the bias random walk; no separate bias factor is needed).
// The noise is the preintegrated 15x15 covariance, which couples the deltas with the bias
// drift (Carlone's CombinedImuFactor in GTSAM follows the same model). Jacobians are analytic
// for all six keys, right perturbations (Pose3 tangent (ω, ρ)). evaluate() does not allocate.
#pragma once

#include <memory>
#include <vector>

#include "core/common/expected.h"
#include "core/graph/fixed_size_factor.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

class CombinedImuFactor : public FixedSizeFactor<CombinedImuFactor, 15, Pose3, Eigen::Vector3d,
                                                 ImuBias, Pose3, Eigen::Vector3d, ImuBias> {
  using Base = FixedSizeFactor<CombinedImuFactor, 15, Pose3, Eigen::Vector3d, ImuBias, Pose3,
                               Eigen::Vector3d, ImuBias>;

 public:
  using typename Base::Residual;
  using JPose = Base::Jacobian<Pose3>;
  using JVel = Base::Jacobian<Eigen::Vector3d>;
  using JBias = Base::Jacobian<ImuBias>;

  // With the preintegrated covariance as noise. kFailedPrecondition when `pim` is not in
  // Mode::kCombined or holds no samples; kNotPositiveDefinite from the noise model otherwise.
  // A factor recycle() took back is re-filled in place (its keys' and noise model's storage
  // kept) before a new one is allocated.
  static Expected<std::unique_ptr<CombinedImuFactor>> create(Key x_i, Key v_i, Key b_i, Key x_j,
                                                             Key v_j, Key b_j,
                                                             const ImuPreintegrator& pim);
  // With a caller's noise model of dimension 15 (e.g. a robust one built from pim.covariance()).
  CombinedImuFactor(Key x_i, Key v_i, Key b_i, Key x_j, Key v_j, Key b_j,
                    const ImuPreintegrator& pim, NoiseModel noise);

  bool evaluate(const Pose3& T_w_i, const Eigen::Vector3d& v_i, const ImuBias& b_i,
                const Pose3& T_w_j, const Eigen::Vector3d& v_j, const ImuBias& b_j, Residual* r,
                JPose* d_r_d_T_i, JVel* d_r_d_v_i, JBias* d_r_d_b_i, JPose* d_r_d_T_j,
                JVel* d_r_d_v_j, JBias* d_r_d_b_j) const;

  const ImuPreintegrator& preintegrated() const { return pim_; }

  // Takes back a factor a solver deleted (Isam2::setRemovedFactorSink) into a small pool of
  // the calling thread for create(); anything else (or beyond the pool's capacity) is
  // destroyed. A sliding window deletes one IMU factor per keyframe and creates one.
  static void recycle(std::unique_ptr<NonlinearFactor> factor);
  // Factors in the calling thread's pool (for tests).
  static int pooledFactors();

 private:
  static constexpr int kPoolCapacity = 4;
  static std::vector<std::unique_ptr<CombinedImuFactor>>& pool();
  ImuPreintegrator pim_;
};

}  // namespace canopy::vio
