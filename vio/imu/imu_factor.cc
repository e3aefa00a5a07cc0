#include "vio/imu/imu_factor.h"

namespace canopy::vio {

Expected<std::unique_ptr<ImuFactor>> ImuFactor::create(Key x_i, Key v_i, Key x_j, Key v_j, Key b_i,
                                                       const ImuPreintegrator& pim) {
  if (pim.mode() != ImuPreintegrator::Mode::kConstantBias) {
    return Status(StatusCode::kFailedPrecondition,
                  "ImuFactor " + x_i.toString() + " -> " + x_j.toString() +
                      ": the preintegration includes the bias random walk (Mode::kCombined); "
                      "use CombinedImuFactor, or preintegrate in Mode::kConstantBias");
  }
  if (pim.numSamples() == 0) {
    return Status(StatusCode::kFailedPrecondition, "ImuFactor " + x_i.toString() + " -> " +
                                                       x_j.toString() +
                                                       ": no IMU samples were integrated");
  }
  Expected<NoiseModel> noise = NoiseModel::fromCovariance(pim.navCovariance());
  if (!noise.isOk()) {
    return Status(noise.status().code(), "ImuFactor " + x_i.toString() + " -> " + x_j.toString() +
                                             ": " + noise.status().message());
  }
  return std::make_unique<ImuFactor>(x_i, v_i, x_j, v_j, b_i, pim, std::move(noise).value());
}

ImuFactor::ImuFactor(Key x_i, Key v_i, Key x_j, Key v_j, Key b_i, const ImuPreintegrator& pim,
                     NoiseModel noise)
    : Base({x_i, v_i, x_j, v_j, b_i}, std::move(noise)), pim_(pim) {}

}  // namespace canopy::vio
