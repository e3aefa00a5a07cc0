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

#include <cstddef>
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

// A recorded IMU for Simulator::createRecorded: all rows of an ASL `imu0/data.csv` (LF or CRLF
// line endings), read by ImuCsvReader (its errors name the file and line). At most
// kMaxImuFileSamples rows (3600 s at 200 Hz, 40 MB in memory).
inline constexpr std::size_t kMaxImuFileSamples = 720000;
Expected<std::vector<ImuSample>> readImuFile(const std::string& path);

// A recorded-IMU simulation (Simulator::createRecorded) of a recording: its ground truth
// `truth_file` (readTrajectoryFile; a state csv also gives the biases) fitted by a spline with
// knots at most kRecordedKnotSpacingS apart (config.knot_spacing_s if finer), and its IMU
// `imu_file` (readImuFile). The tracks must follow the motion the IMU felt: the default 0.1 s
// spline smooths it away (measured on V2_02, 30 s: fixed-lag ATE 0.108 m at 0.1 s, 0.029 m at
// 0.02 s, with the same back end). `poses_only` (may be null) is set when the ground truth has
// no biases (they are zero then).
inline constexpr double kRecordedKnotSpacingS = 0.02;
Expected<Simulator> simulateRecording(const std::string& truth_file, const std::string& imu_file,
                                      const SimulatorConfig& config, std::uint64_t seed,
                                      double duration_s, bool* poses_only = nullptr);

// The full states of an EuRoC state csv (17 columns: pose, velocity, biases), for the biases of
// a recorded-IMU simulation; empty (no error) when `path` is a trajectory of poses only.
Expected<std::vector<GroundTruthState>> readReferenceStates(const std::string& path);

}  // namespace canopy::datasets
