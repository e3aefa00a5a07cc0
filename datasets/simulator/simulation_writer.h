// Writes a simulation in the EuRoC ASL layout (DESIGN.md "File formats"):
//   <out>/mav0/imu0/{data.csv, sensor.yaml}                  measured IMU (noise + biases)
//   <out>/mav0/tracks0/{data.csv, sensor.yaml}               stereo feature tracks
//   <out>/mav0/state_groundtruth_estimate0/{data.csv, sensor.yaml}  true state with velocity
//                                                             and biases at every IMU time
//   <out>/mav0/simulation0/landmarks.csv   landmark_id,x,y,z (world)
//   <out>/mav0/simulation0/tracks.csv      track_id,landmark_id
//   <out>/mav0/simulation0/outliers.csv    timestamp [ns],track_id of the displaced observations
// simulation0/ is Canopy's addition for checking a back end (which tracks were outliers,
// where the landmarks are); readers of the EuRoC layout ignore it.
#pragma once

#include <string>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_types.h"
#include "datasets/simulator/simulator.h"

namespace canopy::datasets {

// Runs `sim` to its end, streaming every step to the files above.
Expected<SimulationStats> writeSimulationEuroc(Simulator* sim, const std::string& out_dir);

// A trajectory file for the simulator, read by eval::readTrajectory: EuRoC csv (".csv":
// `t[ns], px, py, pz, qw, qx, qy, qz`, further columns ignored) or TUM text (any other
// extension: `t[s] tx ty tz qx qy qz qw`).
Expected<std::vector<StampedPose>> readTrajectoryFile(const std::string& path);

}  // namespace canopy::datasets
