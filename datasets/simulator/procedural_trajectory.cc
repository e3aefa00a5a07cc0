#include "datasets/simulator/procedural_trajectory.h"

#include <cmath>

namespace canopy::datasets {
namespace {

// Body attitude with body x up and the camera axis (body z) at heading `yaw`, then a small
// body-frame wobble.
Rot3 eurocLikeAttitude(double yaw, const Eigen::Vector3d& wobble) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, 0, 1);
  R.col(1) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0);
  R.col(2) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
  return Rot3(R) * Rot3::exp(wobble);
}

}  // namespace

std::vector<std::string> proceduralTrajectoryNames() { return {"lissajous", "circle"}; }

Expected<Pose3> proceduralPose(const std::string& name, double t) {
  if (name == "lissajous") {
    const Eigen::Vector3d p(1.8 * std::sin(0.35 * t), 1.2 * std::sin(0.5 * t + 0.6),
                            1.3 + 0.4 * std::sin(0.45 * t));
    const double yaw = 0.9 * std::sin(0.2 * t) + 0.3 * std::sin(0.7 * t);
    const Eigen::Vector3d wobble(0.10 * std::sin(1.1 * t), 0.12 * std::sin(0.9 * t + 1.0),
                                 0.08 * std::sin(1.3 * t + 2.0));
    return Pose3(eurocLikeAttitude(yaw, wobble), p);
  }
  if (name == "circle") {
    constexpr double kRadius = 2.0;
    constexpr double kRate = 0.3;  // rad/s
    const double theta = kRate * t;
    const Eigen::Vector3d p(kRadius * std::cos(theta), kRadius * std::sin(theta),
                            1.2 + 0.2 * std::sin(0.8 * t));
    const double heading = theta + 1.5707963267948966;  // along the motion
    const Eigen::Vector3d wobble(0.05 * std::sin(0.7 * t), 0.08 * std::sin(1.2 * t),
                                 0.06 * std::sin(0.9 * t + 0.5));
    return Pose3(eurocLikeAttitude(heading, wobble), p);
  }
  std::string names;
  for (const std::string& n : proceduralTrajectoryNames()) names += (names.empty() ? "" : ", ") + n;
  return Status(StatusCode::kNotFound,
                "unknown procedural trajectory '" + name + "' (known: " + names + ")");
}

Expected<SplineTrajectory> proceduralTrajectory(const std::string& name, double duration_s,
                                                std::int64_t spacing_ns, std::int64_t start_ns) {
  // Bounded like a simulation (Simulator::kMaxDurationS) plus the margin callers add: an
  // infinite or huge duration would overflow the control point count or exhaust memory.
  if (!(duration_s > 0 && duration_s <= kMaxProceduralDurationS)) {
    return Status(StatusCode::kInvalidArgument,
                  "procedural trajectory duration must be in (0, " +
                      std::to_string(static_cast<int>(kMaxProceduralDurationS)) + "] s, not " +
                      std::to_string(duration_s));
  }
  if (spacing_ns <= 0) return Status(StatusCode::kInvalidArgument, "knot spacing must be > 0");
  const double spacing_s = static_cast<double>(spacing_ns) * 1e-9;
  const int n = static_cast<int>(std::ceil(duration_s / spacing_s)) + 4;
  std::vector<Pose3> control;
  control.reserve(static_cast<std::size_t>(n));
  // Control point k at start - spacing + k·spacing, so that the spline starts at start_ns.
  for (int k = 0; k < n; ++k) {
    Expected<Pose3> T = proceduralPose(name, (k - 1) * spacing_s);
    if (!T.isOk()) return T.status();
    control.push_back(*T);
  }
  return SplineTrajectory::fromControlPoints(start_ns - spacing_ns, spacing_ns, std::move(control));
}

}  // namespace canopy::datasets
