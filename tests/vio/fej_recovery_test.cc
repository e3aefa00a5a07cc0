// Recovery from a poor linearization point (issue 16, section 2): the back end runs on IMU
// only for 3 s (the frames come without observations), then vision returns. The states of the
// blackout enter the window's marginal at a poor estimate; with first-estimate Jacobians
// (smoother.marginal_linearization: fej) the estimate must converge back: over the last part
// of the run, the ATE (position+yaw aligned over that part, so that the drift accumulated in
// the unobservable directions during the blackout is not counted) within 2x that of the same
// run without the blackout. The frozen policy (keys a marginal touches never relinearized) is
// run beside it and reported.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/vio/sim_driver.h"

namespace canopy::vio {
namespace {

constexpr double kDurationS = 20.0;
constexpr double kBlackoutStartS = 6.0;
constexpr double kBlackoutS = 3.0;
// The last part: from 5 s after vision returns to the end.
constexpr double kTailStartS = kBlackoutStartS + kBlackoutS + 5.0;

// ATE (position+yaw aligned over the tail itself) of the outputs after kTailStartS.
double tailAte(const test::SimRun& run) {
  const std::int64_t t0 = run.outputs.front().t_ns;
  eval::Trajectory gt, est;
  for (std::size_t i = 0; i < run.outputs.size(); ++i) {
    if (static_cast<double>(run.outputs[i].t_ns - t0) * 1e-9 < kTailStartS) continue;
    gt.add(run.truth[i].t_ns, run.truth[i].T_w_b);
    est.add(run.outputs[i].t_ns, run.outputs[i].T_w_b);
  }
  Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(gt, est);
  EXPECT_TRUE(e.isOk()) << e.status().toString();
  return e.isOk() ? e->ate.translation.rmse : std::nan("");
}

struct Recovery {
  double clean_ate_m = 0.0;
  double blackout_ate_m = 0.0;
  int imu_only_keyframes = 0;
};

Recovery runRecovery(MarginalLinearization policy) {
  BackendParams params;
  params.marginal_linearization = policy;
  Recovery r;
  {
    datasets::Simulator sim =
        test::makeSimulator(test::proceduralWithStill("lissajous", kDurationS, 0.0), kDurationS, 5);
    r.clean_ate_m = tailAte(test::runSimulation(&sim, params));
  }
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", kDurationS, 0.0), kDurationS, 5);
  test::SimRunOptions o;
  o.blackout_start_s = kBlackoutStartS;
  o.blackout_duration_s = kBlackoutS;
  const test::SimRun run = test::runSimulation(&sim, params, o);
  for (const KeyframeOutput& out : run.outputs) {
    r.imu_only_keyframes += out.keyframe_status == KeyframeStatus::kImuOnly ? 1 : 0;
  }
  r.blackout_ate_m = tailAte(run);
  std::printf(
      "{\"test\": \"fej_recovery\", \"policy\": \"%s\", \"clean_tail_ate_m\": %.4f, "
      "\"blackout_tail_ate_m\": %.4f, \"ratio\": %.2f, \"imu_only_keyframes\": %d}\n",
      toString(policy), r.clean_ate_m, r.blackout_ate_m, r.blackout_ate_m / r.clean_ate_m,
      r.imu_only_keyframes);
  return r;
}

TEST(FejRecovery, ConvergesBackAfterThreeSecondsOnImuOnly) {
  const Recovery fej = runRecovery(MarginalLinearization::kFej);
  // The blackout happened: 3 s at 5 keyframes per second on the IMU alone.
  EXPECT_GE(fej.imu_only_keyframes, 14);
  EXPECT_LE(fej.blackout_ate_m, 2.0 * fej.clean_ate_m);
  // Frozen, for the record (README / report): not asserted, it is the policy FEJ replaces.
  const Recovery frozen = runRecovery(MarginalLinearization::kFrozen);
  EXPECT_GE(frozen.imu_only_keyframes, 14);
}

}  // namespace
}  // namespace canopy::vio
