#include "vio/backend/imu_rate.h"

#include <string>

#include "core/manifold/rot3.h"

namespace canopy::vio {

ImuRatePropagator::ImuRatePropagator(const ImuParams& imu, ImuInterpolation interpolation,
                                     std::int64_t max_gap_ns)
    : interpolation_(interpolation),
      max_gap_ns_(max_gap_ns),
      pim_(imu, ImuBias(), ImuPreintegrator::Mode::kCombined) {}

void ImuRatePropagator::anchor(std::uint64_t index, std::int64_t t_ns, const NavState& state,
                               const ImuBias& bias, const std::optional<Matrix15d>& covariance) {
  anchored_ = true;
  index_ = index;
  anchor_t_ns_ = t_ns;
  state_ = state;
  bias_ = bias;
  covariance_ = covariance;
  pim_.reset(bias);
  t_ns_ = t_ns;
  has_last_ = false;
  gap_from_ns_ = gap_to_ns_ = -1;
}

void ImuRatePropagator::clear() {
  anchored_ = false;
  has_last_ = false;
  gap_from_ns_ = gap_to_ns_ = -1;
}

Status ImuRatePropagator::integrate(const ImuSample& previous, const ImuSample& sample) {
  if (!anchored_ || gap_from_ns_ >= 0 || sample.t_ns <= anchor_t_ns_) return Status::ok();
  if (sample.t_ns - previous.t_ns > max_gap_ns_) {
    gap_from_ns_ = previous.t_ns;
    gap_to_ns_ = sample.t_ns;
    return Status::ok();
  }
  const ImuSample pair[2] = {previous, sample};
  const std::int64_t begin = previous.t_ns > anchor_t_ns_ ? previous.t_ns : anchor_t_ns_;
  CANOPY_RETURN_IF_ERROR(pim_.integrateInterval(pair, 2, begin, sample.t_ns, interpolation_));
  t_ns_ = sample.t_ns;
  last_ = sample;
  has_last_ = true;
  return Status::ok();
}

Expected<ImuRateState> ImuRatePropagator::predict(std::int64_t t_ns) const {
  if (!anchored_) {
    return Status(StatusCode::kFailedPrecondition,
                  "ImuRatePropagator::predict(" + std::to_string(t_ns) + " ns): no keyframe yet");
  }
  if (gap_from_ns_ >= 0) {
    return Status(StatusCode::kFailedPrecondition,
                  "ImuRatePropagator::predict(" + std::to_string(t_ns) + " ns): IMU gap from " +
                      std::to_string(gap_from_ns_) + " to " + std::to_string(gap_to_ns_) +
                      " ns after keyframe " + std::to_string(index_) +
                      "; resumes at the next keyframe");
  }
  if (t_ns < t_ns_ || t_ns - t_ns_ > max_gap_ns_) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuRatePropagator::predict(" + std::to_string(t_ns) +
                      " ns): outside [" + std::to_string(t_ns_) + ", " +
                      std::to_string(t_ns_ + max_gap_ns_) +
                      "] ns (the newest integrated IMU time and the longest extrapolation)");
  }
  if (t_ns == t_ns_) return stateFor(pim_, t_ns);
  if (!has_last_) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuRatePropagator::predict(" + std::to_string(t_ns) +
                      " ns): no IMU sample after the keyframe at " + std::to_string(anchor_t_ns_) +
                      " ns to extrapolate with");
  }
  // Extrapolation: the newest sample held over the rest.
  ImuPreintegrator pim = pim_;
  CANOPY_RETURN_IF_ERROR(
      pim.integrate(last_.acc, last_.gyro, static_cast<double>(t_ns - t_ns_) * 1e-9));
  return stateFor(pim, t_ns);
}

ImuRateState ImuRatePropagator::stateFor(const ImuPreintegrator& pim, std::int64_t t_ns) const {
  ImuRateState out;
  out.t_ns = t_ns;
  out.keyframe_index = index_;
  out.keyframe_t_ns = anchor_t_ns_;
  const NavState x = pim.predict(state_, bias_);
  out.T_w_b = x.pose();
  out.v_w = x.velocity();
  out.bias = bias_;
  if (!covariance_) return out;
  // A and G of the header; the bias is bias_lin, so the raw deltas are the corrected ones.
  // Only the first nine rows of A are multiplied (its bias rows are [0 I]), and G, block
  // diagonal with rotations, rotates the p and v rows and columns of Q.
  const Eigen::Matrix3d R_k = state_.attitude().matrix();
  const Eigen::Matrix3d dRt = pim.deltaR().matrix().transpose();
  const Eigen::Matrix3d Rt = x.attitude().matrix().transpose();
  Eigen::Matrix<double, 9, 15> A = Eigen::Matrix<double, 9, 15>::Zero();
  A.block<3, 3>(0, 0) = dRt;
  A.block<3, 3>(0, 12) = pim.dR_dbg();
  A.block<3, 3>(3, 0) = -dRt * Rot3::hat(pim.deltaP());
  A.block<3, 3>(3, 3) = dRt;
  A.block<3, 3>(3, 6) = pim.deltaT() * Rt;
  A.block<3, 3>(3, 9) = dRt * pim.dP_dba();
  A.block<3, 3>(3, 12) = dRt * pim.dP_dbg();
  A.block<3, 3>(6, 0) = -R_k * Rot3::hat(pim.deltaV());
  A.block<3, 3>(6, 6).setIdentity();
  A.block<3, 3>(6, 9) = R_k * pim.dV_dba();
  A.block<3, 3>(6, 12) = R_k * pim.dV_dbg();
  const Matrix15d& P_k = *covariance_;
  Eigen::Matrix<double, 9, 15> AP;
  AP.noalias() = A * P_k;
  Matrix15d P;
  P.topLeftCorner<9, 9>().noalias() = AP * A.transpose();
  P.topRightCorner<9, 6>() = AP.rightCols<6>();
  P.bottomLeftCorner<6, 9>() = AP.rightCols<6>().transpose();
  P.bottomRightCorner<6, 6>() = P_k.bottomRightCorner<6, 6>();
  Matrix15d GQ = pim.covariance();
  GQ.middleRows<3>(3) = (dRt * GQ.middleRows<3>(3)).eval();
  GQ.middleRows<3>(6) = (R_k * GQ.middleRows<3>(6)).eval();
  GQ.middleCols<3>(3) = (GQ.middleCols<3>(3) * dRt.transpose()).eval();
  GQ.middleCols<3>(6) = (GQ.middleCols<3>(6) * R_k.transpose()).eval();
  P += GQ;
  out.covariance = 0.5 * (P + P.transpose());
  return out;
}

}  // namespace canopy::vio
