#include "datasets/evaluation/alignment.h"

#include <Eigen/SVD>
#include <cmath>

#include "core/common/check.h"

namespace canopy::eval {
namespace {

Rot3 rotZ(double theta) { return Rot3::fromYawPitchRoll(theta, 0.0, 0.0); }

// The yaw θ whose Rz(θ) is closest to M (Frobenius), i.e. maximizing tr(Rz(θ)ᵀ M).
double closestYaw(const Eigen::Matrix3d& M) {
  return std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1));
}

Status invalid(const std::string& what) { return Status(StatusCode::kInvalidArgument, what); }

}  // namespace

const char* toString(AlignmentType type) {
  switch (type) {
    case AlignmentType::kNone:
      return "none";
    case AlignmentType::kSe3:
      return "se3";
    case AlignmentType::kPosYaw:
      return "posyaw";
    case AlignmentType::kSim3:
      return "sim3";
  }
  return "?";
}

bool parseAlignmentType(const std::string& name, AlignmentType* type) {
  for (AlignmentType t :
       {AlignmentType::kNone, AlignmentType::kSe3, AlignmentType::kPosYaw, AlignmentType::kSim3}) {
    if (name == toString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

Expected<Sim3Alignment> alignTrajectory(const std::vector<Pose3>& groundtruth,
                                        const std::vector<Pose3>& estimate, AlignmentType type,
                                        int num_frames) {
  CANOPY_CHECK(groundtruth.size() == estimate.size())
      << "alignment of " << groundtruth.size() << " ground-truth and " << estimate.size()
      << " estimate poses: they must be associated pairs";
  Sim3Alignment a;
  if (type == AlignmentType::kNone) return a;
  const int pairs = static_cast<int>(groundtruth.size());
  if (pairs == 0) return invalid("alignment needs at least one pose pair");
  if (num_frames == 0 || num_frames < -1 || num_frames > pairs) {
    return invalid("alignment on " + std::to_string(num_frames) + " frames of " +
                   std::to_string(pairs) + " pairs (use -1 for all, or 1.." +
                   std::to_string(pairs) + ")");
  }
  const int n = num_frames == -1 ? pairs : num_frames;

  if (n == 1) {
    if (type == AlignmentType::kSim3) return invalid("sim3 alignment needs at least 2 frames");
    const Eigen::Matrix3d M =
        groundtruth[0].rotation().matrix() * estimate[0].rotation().matrix().transpose();
    a.R = type == AlignmentType::kPosYaw ? rotZ(closestYaw(M)) : Rot3::fromApproximateMatrix(M);
    a.t = groundtruth[0].translation() - a.R * estimate[0].translation();
    return a;
  }

  // Means, estimate variance and the cross-covariance Σ = 1/n Σ (p_gt - μ_gt)(p_est - μ_est)ᵀ.
  Eigen::Vector3d mu_gt = Eigen::Vector3d::Zero();
  Eigen::Vector3d mu_est = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    mu_gt += groundtruth[k].translation();
    mu_est += estimate[k].translation();
  }
  mu_gt /= n;
  mu_est /= n;
  Eigen::Matrix3d Sigma = Eigen::Matrix3d::Zero();
  double var_est = 0.0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d ag = groundtruth[k].translation() - mu_gt;
    const Eigen::Vector3d be = estimate[k].translation() - mu_est;
    Sigma.noalias() += ag * be.transpose();
    var_est += be.squaredNorm();
  }
  Sigma /= n;
  var_est /= n;

  if (type == AlignmentType::kPosYaw) {
    double spread_xy = 0.0;  // mean squared horizontal distance of the estimate from its mean
    for (int k = 0; k < n; ++k) {
      spread_xy += (estimate[k].translation() - mu_est).head<2>().squaredNorm();
    }
    spread_xy /= n;
    if (spread_xy < kMinYawSpreadM * kMinYawSpreadM) {
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      for (int k = 0; k < n; ++k) {
        M.noalias() +=
            groundtruth[k].rotation().matrix() * estimate[k].rotation().matrix().transpose();
      }
      a.R = rotZ(closestYaw(M));
    } else {
      // Σ(0,0) + Σ(1,1) = 1/n Σ (a_x b_x + a_y b_y), Σ(1,0) - Σ(0,1) = 1/n Σ (a_y b_x - a_x b_y).
      a.R = rotZ(std::atan2(Sigma(1, 0) - Sigma(0, 1), Sigma(0, 0) + Sigma(1, 1)));
    }
    a.t = mu_gt - a.R * mu_est;
    return a;
  }

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d S = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2) = -1.0;  // eq. (43)
  a.R = Rot3(svd.matrixU() * S.asDiagonal() * svd.matrixV().transpose());
  if (type == AlignmentType::kSim3) {
    if (!(var_est > 0.0)) return invalid("sim3 alignment: all estimate positions are equal");
    a.scale = svd.singularValues().dot(S) / var_est;  // eq. (42)
  }
  a.t = mu_gt - a.scale * (a.R * mu_est);
  return a;
}

}  // namespace canopy::eval
