// Alignment of an estimated trajectory to the ground truth before computing absolute errors.
//
// The result maps estimate-world points into the ground-truth world:
//   p_gt ≈ s · R · p_est + t,   R_gt_b ≈ R · R_est_b.
// Types (positions only, all pairs or the first `num_frames`; Umeyama, PAMI 1991):
//   - kSe3:    R ∈ SO(3), t, s = 1 (Umeyama without scale: eqs. (40), (41) with c = 1).
//   - kPosYaw: R = Rz(θ) about the gravity axis z, t, s = 1: the 4 degrees of freedom a
//              visual-inertial estimator cannot observe. Closed form: with centred points
//              a = p_gt - μ_gt, b = p_est - μ_est, maximizing Σ aᵀ Rz(θ) b gives
//              θ = atan2(Σ (a_y b_x - a_x b_y), Σ (a_x b_x + a_y b_y)), t = μ_gt - Rz μ_est.
//   - kSim3:   R, t and scale s (Umeyama eqs. (40)-(42)): for monocular estimates.
//   - kNone:   identity.
// With num_frames == 1, kSe3 and kPosYaw use the first pose itself: R = R_gt0 · R_est0ᵀ
// (kPosYaw: the yaw closest to it, θ = atan2(M10 - M01, M00 + M11)), t = p_gt0 - R p_est0,
// as rpg_trajectory_evaluation does. kSim3 needs at least 2 frames.
// kPosYaw on a short path: when the estimate's horizontal RMS spread about its mean is below
// kMinYawSpreadM, positions hardly determine θ (a position error e turns it by about
// e / spread: on a 2 mm hover, any angle), so θ is the yaw closest to the summed orientation
// offsets Σ_k R_gt_k · R_est_kᵀ instead; t = μ_gt - Rz μ_est as before.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "core/manifold/pose3.h"

namespace canopy::eval {

enum class AlignmentType { kNone, kSe3, kPosYaw, kSim3 };

// Below this horizontal RMS spread [m] kPosYaw takes its yaw from the orientations.
inline constexpr double kMinYawSpreadM = 0.1;

// "none", "se3", "posyaw", "sim3".
const char* toString(AlignmentType type);
bool parseAlignmentType(const std::string& name, AlignmentType* type);

struct Sim3Alignment {
  Rot3 R;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p_est) const { return scale * (R * p_est) + t; }
  Pose3 apply(const Pose3& T_est) const {
    return Pose3(R * T_est.rotation(), apply(T_est.translation()));
  }
};

// `groundtruth[k]` and `estimate[k]` are an associated pair. num_frames = -1 uses all pairs,
// otherwise the first num_frames (1 <= num_frames <= pairs). Fails (kInvalidArgument) on
// too few pairs, a bad num_frames, or points that do not determine the transform (all
// estimate positions equal for kSim3).
Expected<Sim3Alignment> alignTrajectory(const std::vector<Pose3>& groundtruth,
                                        const std::vector<Pose3>& estimate, AlignmentType type,
                                        int num_frames = -1);

}  // namespace canopy::eval
