// Constructed trajectories for the evaluation tests.
#pragma once

#include <cmath>
#include <cstdint>

#include "datasets/evaluation/trajectory_io.h"

namespace canopy::eval::test {

// A smooth 3D curve (a wobbly helix, extent a few metres, non-planar so that every
// alignment is determined) with a slowly turning attitude, `n` poses at `dt_ns`.
inline Trajectory wobblyHelix(int n, std::int64_t t0_ns = 1'000'000'000,
                              std::int64_t dt_ns = 50'000'000) {
  Trajectory traj;
  for (int k = 0; k < n; ++k) {
    const double s = 0.02 * k;
    const Eigen::Vector3d p(3.0 * std::cos(s) + 0.3 * std::sin(3.1 * s), 2.0 * std::sin(1.3 * s),
                            0.8 * std::sin(0.7 * s) + 0.01 * k);
    const Rot3 R = Rot3::fromYawPitchRoll(s, 0.2 * std::sin(2.0 * s), 0.3 * std::cos(1.7 * s));
    traj.add(t0_ns + k * dt_ns, Pose3(R, p));
  }
  return traj;
}

// p_est = R_eᵀ (p_gt - t) / s, R_est = R_eᵀ R_gt: the estimate that the alignment
// (R_e, t, s) maps exactly back onto the ground truth.
inline Pose3 unalign(const Pose3& T_gt, const Rot3& R, const Eigen::Vector3d& t, double s) {
  return Pose3(R.inverse() * T_gt.rotation(), (R.inverse() * (T_gt.translation() - t)) / s);
}

}  // namespace canopy::eval::test
