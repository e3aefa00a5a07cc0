// Fault injection for the back end (issue 15): a simulated EuRoC-like sequence is generated
// in memory, one realistic sensor fault is applied to its streams, and the streams are fed to
// a vio::Backend in time order as a front end would. The result says how the back end coped:
// ATE (position+yaw aligned over the whole run), failed and re-initialized keyframes, the
// faults it reported, and how long after the fault it was tracking normally again.
//
// Used by the `faults` tests (tests/vio/faults_test.cc) and by canopy_bench_faults.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "vio/backend/backend.h"
#include "vio/backend/backend_params.h"

namespace canopy::vio {

enum class FaultScenario {
  kClean,
  kImuGapShort,        // no IMU samples for 0.5 s
  kImuGapLong,         // no IMU samples for 3 s
  kImuHalfRate,        // every other IMU sample dropped for 10 s
  kFramesDropped,      // no frames for 1 s (IMU continues)
  kCameraBlackout,     // frames without any observation for 3 s
  kWrongAssociations,  // for 2 s, 30 % of the observations carry another track's pixels
  kImuTimeJump,        // the IMU timestamps jump 200 ms ahead (a 200 ms hole in the stream)
  kImuEndsEarly,       // the IMU stops 1 s before the frames do
};

const char* toString(FaultScenario scenario);
std::vector<FaultScenario> allFaultScenarios();

struct FaultRunOptions {
  std::string trajectory = "lissajous";  // a datasets::proceduralTrajectory name
  double duration_s = 20.0;
  double fault_start_s = 8.0;  // from the sequence start
  std::uint64_t seed = 7;
  BackendParams params;
};

struct FaultRunResult {
  FaultScenario scenario = FaultScenario::kClean;
  double fault_start_s = 0.0, fault_end_s = 0.0;  // from the sequence start
  double ate_rmse_m = 0.0;                         // position+yaw aligned, all keyframes
  int keyframes = 0;                               // outputs, failed ones included
  int failed = 0;
  int failed_after_fault = 0;  // failed keyframes at or after fault_end_s
  int reinitialized = 0;
  int imu_gap_keyframes = 0;
  // From fault_end_s to the first keyframe after which every keyframe is tracking normally
  // (kTracking or kZeroMotion); 0 when they all are. NaN when the run ends before.
  double seconds_to_recover = 0.0;
  BackendFaults faults;  // as the back end reported them
  int imu_refused = 0;   // samples addImu() refused
  int frames_refused = 0;
};

// Runs `scenario`; an error only when the run could not be set up (bad options, a simulator
// failure) or the back end produced no keyframe.
Expected<FaultRunResult> runFaultScenario(FaultScenario scenario, const FaultRunOptions& options);

}  // namespace canopy::vio
