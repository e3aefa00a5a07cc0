#include "datasets/simulator/spline_trajectory.h"

#include <Eigen/Geometry>
#include <string>

#include "core/common/check.h"

namespace canopy::datasets {

SplineTrajectory::SplineTrajectory(std::int64_t t0_ns, std::int64_t spacing_ns,
                                   std::vector<Eigen::Vector3d> p, std::vector<Rot3> R)
    : t0_ns_(t0_ns),
      spacing_ns_(spacing_ns),
      spacing_s_(static_cast<double>(spacing_ns) * 1e-9),
      positions_(std::move(p)),
      rotations_(std::move(R)) {
  deltas_.resize(rotations_.size() - 1);
  for (std::size_t k = 0; k + 1 < rotations_.size(); ++k) {
    deltas_[k] = (rotations_[k].inverse() * rotations_[k + 1]).log();
  }
}

Expected<SplineTrajectory> SplineTrajectory::fromControlPoints(std::int64_t t0_ns,
                                                               std::int64_t spacing_ns,
                                                               std::vector<Pose3> control_points) {
  if (spacing_ns <= 0) {
    return Status(StatusCode::kInvalidArgument, "spline knot spacing must be > 0");
  }
  if (control_points.size() < 4) {
    return Status(StatusCode::kInvalidArgument,
                  "a cubic spline needs at least 4 control points, got " +
                      std::to_string(control_points.size()));
  }
  std::vector<Eigen::Vector3d> p;
  std::vector<Rot3> R;
  p.reserve(control_points.size());
  R.reserve(control_points.size());
  for (const Pose3& T : control_points) {
    p.push_back(T.translation());
    R.push_back(T.rotation());
  }
  return SplineTrajectory(t0_ns, spacing_ns, std::move(p), std::move(R));
}

Expected<SplineTrajectory> SplineTrajectory::fit(const std::vector<StampedPose>& poses,
                                                 std::int64_t spacing_ns, std::int64_t max_gap_ns) {
  if (spacing_ns <= 0) {
    return Status(StatusCode::kInvalidArgument, "spline knot spacing must be > 0");
  }
  if (poses.size() < 2) {
    return Status(StatusCode::kInvalidArgument, "a trajectory needs at least 2 poses");
  }
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const std::int64_t dt = poses[i].t_ns - poses[i - 1].t_ns;
    if (dt <= 0) {
      return Status(StatusCode::kInvalidArgument, "trajectory timestamps must increase (pose " +
                                                      std::to_string(i) + ", t " +
                                                      std::to_string(poses[i].t_ns) + ")");
    }
    if (dt > max_gap_ns) {
      return Status(StatusCode::kInvalidArgument, "trajectory has a gap of " +
                                                      std::to_string(dt * 1e-9) + " s after t " +
                                                      std::to_string(poses[i - 1].t_ns) + " ns");
    }
  }
  const std::int64_t t0 = poses.front().t_ns;
  const std::int64_t n = (poses.back().t_ns - t0) / spacing_ns + 1;
  std::vector<Pose3> control;
  control.reserve(static_cast<std::size_t>(n));
  std::size_t i = 0;
  Eigen::Quaterniond q_prev = poses.front().T_w_b.rotation().quaternion();
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t t = t0 + k * spacing_ns;
    while (i + 2 < poses.size() && poses[i + 1].t_ns <= t) ++i;
    const StampedPose& a = poses[i];
    const StampedPose& b = poses[i + 1];
    const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    const Eigen::Vector3d p = (1.0 - s) * a.T_w_b.translation() + s * b.T_w_b.translation();
    const Eigen::Quaterniond qa = a.T_w_b.rotation().quaternion();
    const Eigen::Quaterniond qb = b.T_w_b.rotation().quaternion();
    Eigen::Quaterniond q = qa.slerp(s, qb);  // Eigen's slerp takes the shorter arc
    if (q.dot(q_prev) < 0) q.coeffs() = -q.coeffs();
    q_prev = q;
    control.emplace_back(Rot3(q), p);
  }
  return fromControlPoints(t0, spacing_ns, std::move(control));
}

TrajectoryPoint SplineTrajectory::evaluate(std::int64_t t_ns) const {
  CANOPY_CHECK(t_ns >= startNs() && t_ns <= endNs())
      << "spline evaluated at " << t_ns << " outside [" << startNs() << ", " << endNs() << "]";
  const std::int64_t rel = t_ns - t0_ns_;
  std::int64_t s = rel / spacing_ns_;
  const std::int64_t last_segment = static_cast<std::int64_t>(positions_.size()) - 3;
  if (s > last_segment) s = last_segment;  // t == endNs(): the end of the last segment
  const double u = static_cast<double>(rel - s * spacing_ns_) / static_cast<double>(spacing_ns_);
  const double u2 = u * u;
  const double u3 = u2 * u;
  const double inv_dt = 1.0 / spacing_s_;

  // Uniform cubic B-spline basis, its first and second derivative in u.
  const double B[4] = {(1 - 3 * u + 3 * u2 - u3) / 6.0, (4 - 6 * u2 + 3 * u3) / 6.0,
                       (1 + 3 * u + 3 * u2 - 3 * u3) / 6.0, u3 / 6.0};
  const double dB[4] = {(-3 + 6 * u - 3 * u2) / 6.0, (-12 * u + 9 * u2) / 6.0,
                        (3 + 6 * u - 9 * u2) / 6.0, 3 * u2 / 6.0};
  const double ddB[4] = {(6 - 6 * u) / 6.0, (-12 + 18 * u) / 6.0, (6 - 18 * u) / 6.0, u};

  TrajectoryPoint out;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int j = 0; j < 4; ++j) {
    const Eigen::Vector3d& c = positions_[static_cast<std::size_t>(s - 1 + j)];
    p += B[j] * c;
    v += dB[j] * c;
    a += ddB[j] * c;
  }
  out.v_w = v * inv_dt;
  out.a_w = a * (inv_dt * inv_dt);

  // Cumulative basis B̃_1..3 and its derivative in u.
  const double Bc[3] = {B[1] + B[2] + B[3], B[2] + B[3], B[3]};
  const double dBc[3] = {dB[1] + dB[2] + dB[3], dB[2] + dB[3], dB[3]};
  Rot3 R = rotations_[static_cast<std::size_t>(s - 1)];
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d& d = deltas_[static_cast<std::size_t>(s - 1 + j)];
    const Rot3 A = Rot3::exp(Bc[j] * d);
    R = R * A;
    omega = A.matrix().transpose() * omega + (dBc[j] * inv_dt) * d;
  }
  out.T_w_b = Pose3(R, p);
  out.omega_b = omega;
  return out;
}

}  // namespace canopy::datasets
