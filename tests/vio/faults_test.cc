// Fault injection end to end (issue 15, section 4): each sensor fault on a simulated 20 s
// EuRoC-like sequence must be reported, no keyframe may fail once the fault has passed, and
// the ATE (position+yaw aligned over the whole run) stays within 2x the clean run's.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vio/tools/fault_scenarios.h"

namespace canopy::vio {
namespace {

// The clean run's ATE, computed once.
double cleanAte() {
  static const double ate = [] {
    Expected<FaultRunResult> r = runFaultScenario(FaultScenario::kClean, FaultRunOptions());
    EXPECT_TRUE(r.isOk()) << r.status().toString();
    return r.isOk() ? r->ate_rmse_m : std::nan("");
  }();
  return ate;
}

FaultRunResult run(FaultScenario s) {
  Expected<FaultRunResult> r = runFaultScenario(s, FaultRunOptions());
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return r.isOk() ? *r : FaultRunResult();
}

std::string describe(const FaultRunResult& r) {
  return std::string(toString(r.scenario)) + ": ATE " + std::to_string(r.ate_rmse_m) +
         " m (clean " + std::to_string(cleanAte()) + "), keyframes " +
         std::to_string(r.keyframes) + ", failed " + std::to_string(r.failed) +
         ", reinitialized " + std::to_string(r.reinitialized) + ", imu gap keyframes " +
         std::to_string(r.imu_gap_keyframes) + ", recovery " +
         std::to_string(r.seconds_to_recover) + " s";
}

void expectHandled(const FaultRunResult& r) {
  EXPECT_EQ(r.failed_after_fault, 0) << describe(r);
  EXPECT_LE(r.ate_rmse_m, 2.0 * cleanAte()) << describe(r);
  EXPECT_EQ(r.imu_refused, 0) << describe(r);
  EXPECT_EQ(r.frames_refused, 0) << describe(r);
}

TEST(VioFaults, CleanRunTracksThroughout) {
  const FaultRunResult r = run(FaultScenario::kClean);
  EXPECT_EQ(r.failed, 0) << describe(r);
  EXPECT_EQ(r.imu_gap_keyframes, 0) << describe(r);
  EXPECT_EQ(r.faults.imu_gaps, 0);
  EXPECT_LT(r.ate_rmse_m, 0.1) << describe(r);
  EXPECT_GE(r.keyframes, 95);  // 20 s at 5 keyframes/s
}

TEST(VioFaults, ImuGapOfHalfASecondGoesOnVision) {
  const FaultRunResult r = run(FaultScenario::kImuGapShort);
  expectHandled(r);
  EXPECT_GE(r.imu_gap_keyframes, 2) << describe(r);
  EXPECT_EQ(r.faults.imu_gaps, r.imu_gap_keyframes);
}

TEST(VioFaults, ImuGapOfThreeSecondsGoesOnVision) {
  const FaultRunResult r = run(FaultScenario::kImuGapLong);
  expectHandled(r);
  EXPECT_GE(r.imu_gap_keyframes, 14) << describe(r);
}

TEST(VioFaults, EveryOtherImuSampleDroppedIsNoGap) {
  // 100 Hz instead of 200 Hz is still an IMU: preintegrated, not a gap.
  const FaultRunResult r = run(FaultScenario::kImuHalfRate);
  expectHandled(r);
  EXPECT_EQ(r.imu_gap_keyframes, 0) << describe(r);
}

TEST(VioFaults, OneSecondOfDroppedFrames) {
  const FaultRunResult r = run(FaultScenario::kFramesDropped);
  expectHandled(r);
  EXPECT_EQ(r.failed, 0) << describe(r);
}

TEST(VioFaults, ThreeSecondCameraBlackoutGoesOnImu) {
  const FaultRunResult r = run(FaultScenario::kCameraBlackout);
  expectHandled(r);
}

TEST(VioFaults, WrongAssociationBurst) {
  const FaultRunResult r = run(FaultScenario::kWrongAssociations);
  expectHandled(r);
}

TEST(VioFaults, ImuTimestampJump) {
  const FaultRunResult r = run(FaultScenario::kImuTimeJump);
  expectHandled(r);
  EXPECT_GE(r.faults.imu_gaps, 1) << describe(r);
}

TEST(VioFaults, ImuEndingBeforeTheFramesIsReportedNotASilentStop) {
  const FaultRunResult r = run(FaultScenario::kImuEndsEarly);
  expectHandled(r);
  EXPECT_EQ(r.failed, 0) << describe(r);
  // The last second of frames is processed on vision and counted, not left in the queue.
  EXPECT_GE(r.imu_gap_keyframes, 4) << describe(r);
  EXPECT_GT(r.faults.frames_without_imu, 0) << describe(r);
  EXPECT_GE(r.keyframes, 95) << describe(r);
}

}  // namespace
}  // namespace canopy::vio
