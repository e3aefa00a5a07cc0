// Built-in trajectories for running the simulator on a machine without recorded data. Both
// keep the body like EuRoC's MAV holds its IMU (body x up, the camera looking along body z,
// horizontally) and move at walking speed in a room of a few metres.
//   "lissajous": a 3D Lissajous figure (±1.8 m, ±1.2 m, 0.9–1.7 m high), yaw swinging by up
//                to ±70°, with roll/pitch wobble; peak rates about 0.8 m/s and 0.6 rad/s.
//   "circle":    a 2 m radius circle at 0.6 m/s, the camera looking along the motion, with a
//                vertical bob and wobble.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "datasets/simulator/spline_trajectory.h"

namespace canopy::datasets {

// Start time of the procedural sequences (2023-11-14 22:13:20 UTC): epoch-like, as in EuRoC.
inline constexpr std::int64_t kProceduralStartNs = 1700000000000000000;

// The names accepted by proceduralTrajectory().
std::vector<std::string> proceduralTrajectoryNames();

// Body pose of the named trajectory at `t_s` seconds from its start (kNotFound for an unknown
// name).
Expected<Pose3> proceduralPose(const std::string& name, double t_s);

// The longest procedural trajectory [s]: an hour of simulation and a margin.
constexpr double kMaxProceduralDurationS = 3700.0;

// A spline through the named trajectory, sampled at the knot spacing, defined on
// [start_ns, start_ns + duration_s] (and a little beyond); kInvalidArgument for a duration
// outside (0, kMaxProceduralDurationS].
Expected<SplineTrajectory> proceduralTrajectory(const std::string& name, double duration_s,
                                                std::int64_t spacing_ns,
                                                std::int64_t start_ns = kProceduralStartNs);

}  // namespace canopy::datasets
