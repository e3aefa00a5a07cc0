#include "vio/imu/combined_imu_factor.h"

#include "core/graph/factor_pool.h"

namespace canopy::vio {

Expected<std::unique_ptr<CombinedImuFactor>> CombinedImuFactor::create(
    Key x_i, Key v_i, Key b_i, Key x_j, Key v_j, Key b_j, const ImuPreintegrator& pim) {
  if (pim.mode() != ImuPreintegrator::Mode::kCombined) {
    return Status(StatusCode::kFailedPrecondition,
                  "CombinedImuFactor " + x_i.toString() + " -> " + x_j.toString() +
                      ": the preintegration was run without the bias random walk "
                      "(Mode::kConstantBias); use ImuFactor with a BiasBetweenFactor");
  }
  if (pim.numSamples() == 0) {
    return Status(StatusCode::kFailedPrecondition, "CombinedImuFactor " + x_i.toString() + " -> " +
                                                       x_j.toString() +
                                                       ": no IMU samples were integrated");
  }
  auto noiseError = [&](const Status& st) {
    return Status(st.code(), "CombinedImuFactor " + x_i.toString() + " -> " + x_j.toString() +
                                 ": " + st.message());
  };
  std::vector<std::unique_ptr<CombinedImuFactor>>& pooled = pool();
  if (!pooled.empty()) {
    // Re-filled as the constructor fills a new one; on failure it stays in the pool.
    CombinedImuFactor& f = *pooled.back();
    const Status st = f.reinitializeInPlace()->assignCovariance(pim.covariance());
    if (!st.isOk()) return noiseError(st);
    for (Key k : {x_i, v_i, b_i, x_j, v_j, b_j}) f.appendKey(k);
    f.pim_ = pim;
    std::unique_ptr<CombinedImuFactor> taken = std::move(pooled.back());
    pooled.pop_back();
    return taken;
  }
  Expected<NoiseModel> noise = NoiseModel::fromCovariance(pim.covariance());
  if (!noise.isOk()) return noiseError(noise.status());
  return std::make_unique<CombinedImuFactor>(x_i, v_i, b_i, x_j, v_j, b_j, pim,
                                             std::move(noise).value());
}

std::vector<std::unique_ptr<CombinedImuFactor>>& CombinedImuFactor::pool() {
  return factorPool<CombinedImuFactor>();
}

void CombinedImuFactor::recycle(std::unique_ptr<NonlinearFactor> factor) {
  recycleIntoPool<CombinedImuFactor>(std::move(factor), kPoolCapacity);
}

int CombinedImuFactor::pooledFactors() { return static_cast<int>(pool().size()); }

CombinedImuFactor::CombinedImuFactor(Key x_i, Key v_i, Key b_i, Key x_j, Key v_j, Key b_j,
                                     const ImuPreintegrator& pim, NoiseModel noise)
    : Base({x_i, v_i, b_i, x_j, v_j, b_j}, std::move(noise)), pim_(pim) {}

bool CombinedImuFactor::evaluate(const Pose3& T_w_i, const Eigen::Vector3d& v_i, const ImuBias& b_i,
                                 const Pose3& T_w_j, const Eigen::Vector3d& v_j, const ImuBias& b_j,
                                 Residual* r, JPose* d_r_d_T_i, JVel* d_r_d_v_i, JBias* d_r_d_b_i,
                                 JPose* d_r_d_T_j, JVel* d_r_d_v_j, JBias* d_r_d_b_j) const {
  Vector9d r9;
  Eigen::Matrix<double, 9, 6> J_T_i, J_T_j, J_b_i;
  Eigen::Matrix<double, 9, 3> J_v_i, J_v_j;
  pim_.computeError(T_w_i, v_i, T_w_j, v_j, b_i, &r9, d_r_d_T_i ? &J_T_i : nullptr,
                    d_r_d_v_i ? &J_v_i : nullptr, d_r_d_T_j ? &J_T_j : nullptr,
                    d_r_d_v_j ? &J_v_j : nullptr, d_r_d_b_i ? &J_b_i : nullptr);
  r->head<9>() = r9;
  r->segment<3>(9) = b_j.acc - b_i.acc;
  r->segment<3>(12) = b_j.gyro - b_i.gyro;
  // Bias rows: ∂(b_j - b_i)/∂b_i = -I, ∂/∂b_j = I; no dependence on poses or velocities.
  if (d_r_d_T_i != nullptr) {
    d_r_d_T_i->topRows<9>() = J_T_i;
    d_r_d_T_i->bottomRows<6>().setZero();
  }
  if (d_r_d_v_i != nullptr) {
    d_r_d_v_i->topRows<9>() = J_v_i;
    d_r_d_v_i->bottomRows<6>().setZero();
  }
  if (d_r_d_b_i != nullptr) {
    d_r_d_b_i->topRows<9>() = J_b_i;
    d_r_d_b_i->bottomRows<6>() = -Eigen::Matrix<double, 6, 6>::Identity();
  }
  if (d_r_d_T_j != nullptr) {
    d_r_d_T_j->topRows<9>() = J_T_j;
    d_r_d_T_j->bottomRows<6>().setZero();
  }
  if (d_r_d_v_j != nullptr) {
    d_r_d_v_j->topRows<9>() = J_v_j;
    d_r_d_v_j->bottomRows<6>().setZero();
  }
  if (d_r_d_b_j != nullptr) {
    d_r_d_b_j->topRows<9>().setZero();
    d_r_d_b_j->bottomRows<6>() = Eigen::Matrix<double, 6, 6>::Identity();
  }
  return true;
}

}  // namespace canopy::vio
