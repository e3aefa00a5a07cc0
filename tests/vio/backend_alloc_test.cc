// Heap allocations of the back end per steady-state keyframe (issue 14; STYLE.md §5): the
// back end at its default parameters on 30 s of the simulated "lissajous" sequence (tracks of
// at most 40 frames, as canopy_bench_vio's default), driven in memory. Only Backend::addImu
// and Backend::addFrame are counted (tests/support/allocation_counter.h), from the 50th
// keyframe output on; the frames are built before. The figure is canopy_bench_vio's
// vio_allocations.per_keyframe_steady on a shorter run (`--duration 30`; 21.5 over the bench's
// default 100 s, where the warm-up weighs less).
//
// What still allocates (heaptrack of canopy_euroc_replay on 30 s and 90 s of the same
// simulation, per keyframe of the difference): smart factors made new when the pool runs
// dry as the number of live tracks reaches a new peak (~7: the factor and its view storage),
// new tracks' nodes and pending observations (~3), and storage that grows to a new largest
// shape: Schur linearization buffers that gain a view, recycled cliques' marginals (both
// grow with headroom, core/common/grow_capacity.h, so they reallocate every few keyframes
// rather than at each). No longer: the leaving keyframe's marginal factor (~20; Isam2
// re-fills the marginal factors that leave the window, LinearizedFactor::assign), the IMU
// factor and its noise model (~7; CombinedImuFactor::recycle / create, NoiseModel::
// assignCovariance), the keyframe's FactorGraph slots (~5; FactorGraph::clear), the X/V/B
// Values nodes (3; Values::clear keeps them) and the leaving keys' list (~3). The bound, 55
// per keyframe, holds that (49.5 measured; 100 before, 84 measured): 259 before the
// smoother's storage was reused (grow-only matrices, map nodes kept for new keys, a
// caller-owned FixedLagResult), 405 before the reused Plan, track / slot / timestamp nodes
// (NodePool), frame and output rings (RingQueue), the larger smart-factor pool and the
// recycling of factors that do not triangulate; 505 before the smart-factor pool itself.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>

#include "tests/support/allocation_counter.h"
#include "tests/vio/sim_driver.h"

namespace canopy::vio {
namespace {

TEST(BackendAllocation, SteadyStateKeyframeAllocatesLessThanTheBound) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  constexpr double kDurationS = 30.0;
  constexpr int kWarmup = 50;
  constexpr double kBoundPerKeyframe = 55.0;
  datasets::SimulatorConfig config;
  datasets::Simulator sim =
      datasets::Simulator::create(
          datasets::proceduralTrajectory("lissajous", kDurationS + 1.0,
                                         static_cast<std::int64_t>(config.knot_spacing_s * 1e9))
              .value(),
          config, 7, kDurationS)
          .value();
  std::unique_ptr<Backend> backend =
      Backend::create(BackendParams(), test::imuParamsOf(sim), test::cameraOf(sim)).value();
  datasets::SimulationStep step;
  bool started = false;
  int outputs = 0, counted_outputs = 0;
  bool counting = false;
  KeyframeOutput out;
  while (sim.next(&step)) {
    const ImuSample imu{step.imu.t_ns, step.imu.acc, step.imu.gyro};
    const StereoFrame frame =
        step.has_frame ? test::toBackendFrame(step.frame, false) : StereoFrame();
    if (step.has_frame && !started) {
      ASSERT_TRUE(backend
                      ->initialize(step.state.t_ns, NavState(step.state.T_w_b, step.state.v_w),
                                   ImuBias(step.state.bias_acc, step.state.bias_gyro))
                      .isOk());
      started = true;
    }
    if (outputs >= kWarmup) {
      if (counting) {
        canopy::test::resumeSpan();
      } else {
        canopy::test::beginSpan();
        counting = true;
      }
    }
    Status st = backend->addImu(imu);
    if (st.isOk() && step.has_frame) st = backend->addFrame(frame);
    canopy::test::endSpan();
    ASSERT_TRUE(st.isOk()) << st.toString();
    while (backend->popOutput(&out)) {
      ASSERT_TRUE(out.status.isOk()) << out.status.toString();
      if (counting) ++counted_outputs;
      ++outputs;
    }
  }
  ASSERT_GE(counted_outputs, 90);  // 5 keyframes per second
  const double per_keyframe =
      static_cast<double>(canopy::test::span().operator_new_calls) / counted_outputs;
  EXPECT_LE(per_keyframe, kBoundPerKeyframe);
  EXPECT_GT(per_keyframe, 0.0);  // the counter counts (a test that can fail both ways)
  RecordProperty("allocations_per_keyframe", std::to_string(per_keyframe));
  std::printf("allocations per steady keyframe: %.1f\n", per_keyframe);
}

}  // namespace
}  // namespace canopy::vio
