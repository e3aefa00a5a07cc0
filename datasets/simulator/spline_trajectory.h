// SplineTrajectory: a smooth body trajectory with analytic derivatives, the ground truth from
// which the simulator derives every measurement.
//
// Split representation (Sommer et al., "Efficient Derivative Computation for Cumulative
// B-Splines on Lie Groups", CVPR 2020, §4.3 recommends it for IMU simulation): a uniform
// cubic B-spline in R³ for the position and a cumulative cubic B-spline on SO(3) for the
// attitude (Kim, Kim & Shin, SIGGRAPH 1995; Lovegrove et al., BMVC 2013, eq. (4)). Both are
// C², so the specific force is continuous and the angular velocity is C¹.
//
// Control point k sits at τ_k = t0 + k·Δ. For t in [τ_s, τ_{s+1}), u = (t - τ_s)/Δ and the
// points s-1 .. s+2 are used:
//   p(t) = Σ_j B_j(u) p_{s-1+j},
//   R(t) = R_{s-1} · Π_{j=1..3} Exp(B̃_j(u) d_j),  d_j = Log(R_{s-2+j}⁻¹ R_{s-1+j}),
// with the uniform cubic basis B_j and its cumulative form B̃_j = Σ_{l≥j} B_l (Lovegrove
// eq. (5)). The body angular velocity follows Sommer et al. eq. (38):
//   ω_0 = 0,  ω_j = Exp(B̃_j d_j)ᵀ ω_{j-1} + B̃_j'(u) d_j / Δ,  ω = ω_3.
// The spline approximates its control points (it is a smoothing, not an interpolating,
// spline), which filters the noise of recorded trajectories.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/common/expected.h"
#include "core/manifold/pose3.h"
#include "datasets/euroc/euroc_types.h"

namespace canopy::datasets {

// The kinematic state of the body at one time.
struct TrajectoryPoint {
  Pose3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();      // dp/dt, world frame
  Eigen::Vector3d a_w = Eigen::Vector3d::Zero();      // d²p/dt², world frame (no gravity)
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  // body angular velocity, Rᵀ dR/dt = [ω]×
};

class SplineTrajectory {
 public:
  // Control poses at t0_ns + k·spacing_ns; needs at least 4 and spacing_ns > 0.
  static Expected<SplineTrajectory> fromControlPoints(std::int64_t t0_ns, std::int64_t spacing_ns,
                                                      std::vector<Pose3> control_points);

  // Resamples `poses` (strictly increasing times) at the knot spacing, position linearly and
  // attitude by slerp, and uses the samples as control points. A gap between two input
  // poses longer than `max_gap_ns` is an error (interpolating across it would invent motion).
  static Expected<SplineTrajectory> fit(const std::vector<StampedPose>& poses,
                                        std::int64_t spacing_ns, std::int64_t max_gap_ns);

  // The interval on which the spline is defined: [τ_1, τ_{N-2}].
  std::int64_t startNs() const { return t0_ns_ + spacing_ns_; }
  std::int64_t endNs() const {
    return t0_ns_ + static_cast<std::int64_t>(positions_.size() - 2) * spacing_ns_;
  }
  std::int64_t spacingNs() const { return spacing_ns_; }

  // The state at t_ns, which must lie in [startNs(), endNs()] (CANOPY_CHECK).
  TrajectoryPoint evaluate(std::int64_t t_ns) const;

 private:
  SplineTrajectory(std::int64_t t0_ns, std::int64_t spacing_ns, std::vector<Eigen::Vector3d> p,
                   std::vector<Rot3> R);

  std::int64_t t0_ns_;
  std::int64_t spacing_ns_;
  double spacing_s_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<Rot3> rotations_;
  std::vector<Eigen::Vector3d> deltas_;  // deltas_[k] = Log(R_k⁻¹ R_{k+1})
};

}  // namespace canopy::datasets
