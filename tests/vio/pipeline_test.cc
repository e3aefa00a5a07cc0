// vio::Pipeline (vio/backend/pipeline.h): results bit-identical to calling the Backend
// directly, timestamp order of the hand-off, flush/stop semantics, the overload policies,
// the bounded IMU queue, and producer threads at 200 Hz IMU / 20 Hz frames (time compressed)
// with a consumer and a predict() caller. Built with -fsanitize=thread as the TSan test.
#include "vio/backend/pipeline.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "tests/vio/sim_driver.h"

namespace canopy::vio {
namespace {

constexpr std::int64_t kT0 = 1'000'000'000;
constexpr std::int64_t kMs = 1'000'000;

// A simulated sequence, read once: the inputs in arrival order and the initial state.
struct Sequence {
  std::vector<ImuSample> imu;
  std::vector<StereoFrame> frames;
  std::vector<std::size_t> frame_after_imu;  // frames[i] arrives after imu[frame_after_imu[i]]
  std::int64_t init_t_ns = 0;
  NavState init_state;
  ImuBias init_bias;
  ImuParams imu_params;
  StereoCamera camera;
};

Sequence simulate(double duration_s) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", duration_s, 0.0), duration_s, 3);
  Sequence s{{}, {}, {}, 0, {}, {}, test::imuParamsOf(sim), test::cameraOf(sim)};
  datasets::SimulationStep step;
  while (sim.next(&step)) {
    s.imu.push_back({step.imu.t_ns, step.imu.acc, step.imu.gyro});
    if (!step.has_frame) continue;
    if (s.frames.empty()) {
      s.init_t_ns = step.state.t_ns;
      s.init_state = NavState(step.state.T_w_b, step.state.v_w);
      s.init_bias = ImuBias(step.state.bias_acc, step.state.bias_gyro);
    }
    s.frames.push_back(test::toBackendFrame(step.frame, false));
    s.frame_after_imu.push_back(s.imu.size() - 1);
  }
  return s;
}

BackendParams simParams() {
  BackendParams p;
  p.lag_s = 2.0;
  p.covariance_every_n_keyframes = 1;
  return p;
}

std::unique_ptr<Backend> initializedBackend(const Sequence& s, const BackendParams& params) {
  std::unique_ptr<Backend> b = Backend::create(params, s.imu_params, s.camera).value();
  EXPECT_TRUE(b->initialize(s.init_t_ns, s.init_state, s.init_bias).isOk());
  return b;
}

void expectIdentical(const KeyframeOutput& a, const KeyframeOutput& b) {
  EXPECT_EQ(a.status.code(), b.status.code());
  EXPECT_EQ(a.keyframe_status, b.keyframe_status);
  EXPECT_EQ(a.t_ns, b.t_ns);
  EXPECT_EQ(a.index, b.index);
  EXPECT_TRUE(a.T_w_b.matrix() == b.T_w_b.matrix()) << "keyframe " << a.index;
  EXPECT_TRUE(a.v_w == b.v_w) << "keyframe " << a.index;
  EXPECT_TRUE(a.bias.vector() == b.bias.vector()) << "keyframe " << a.index;
  ASSERT_EQ(a.covariance.has_value(), b.covariance.has_value());
  if (a.covariance) {
    EXPECT_TRUE(*a.covariance == *b.covariance) << "keyframe " << a.index;
  }
}

// The outputs of the Backend called directly with the whole sequence.
std::vector<KeyframeOutput> direct(const Sequence& s, const BackendParams& params) {
  std::unique_ptr<Backend> b = initializedBackend(s, params);
  std::vector<KeyframeOutput> outputs;
  std::size_t f = 0;
  for (std::size_t i = 0; i < s.imu.size(); ++i) {
    EXPECT_TRUE(b->addImu(s.imu[i]).isOk());
    for (; f < s.frames.size() && s.frame_after_imu[f] == i; ++f) {
      EXPECT_TRUE(b->addFrame(s.frames[f]).isOk());
    }
    KeyframeOutput out;
    while (b->popOutput(&out)) outputs.push_back(out);
  }
  return outputs;
}

TEST(Pipeline, FlushedAfterEveryFrameItIsBitIdenticalToTheBackend) {
  const Sequence s = simulate(4.0);
  std::unique_ptr<Backend> reference = initializedBackend(s, simParams());
  std::unique_ptr<Pipeline> p =
      Pipeline::create(initializedBackend(s, simParams()), PipelineParams()).value();
  std::size_t f = 0, compared = 0, predicted = 0;
  for (std::size_t i = 0; i < s.imu.size(); ++i) {
    ASSERT_TRUE(reference->addImu(s.imu[i]).isOk());
    ASSERT_TRUE(p->addImu(s.imu[i]).isOk());
    for (; f < s.frames.size() && s.frame_after_imu[f] == i; ++f) {
      ASSERT_TRUE(reference->addFrame(s.frames[f]).isOk());
      ASSERT_TRUE(p->addFrame(s.frames[f]).isOk());
      ASSERT_TRUE(p->flush().isOk());
      KeyframeOutput a, b;
      while (reference->popOutput(&a)) {
        ASSERT_TRUE(p->popOutput(&b));
        expectIdentical(a, b);
        ++compared;
      }
      EXPECT_FALSE(p->popOutput(&b));
      // The IMU-rate state the worker published is the Backend's.
      const Expected<ImuRateState> x = reference->predict(s.imu[i].t_ns);
      const Expected<ImuRateState> y = p->predict(s.imu[i].t_ns);
      ASSERT_EQ(x.isOk(), y.isOk());
      if (x.isOk()) {
        EXPECT_TRUE(x->T_w_b.matrix() == y->T_w_b.matrix());
        EXPECT_TRUE(*x->covariance == *y->covariance);
        ++predicted;
      }
    }
  }
  EXPECT_GE(compared, 19u);  // 5 Hz keyframes over 4 s
  EXPECT_GE(predicted, 70u);
  ASSERT_TRUE(p->flush().isOk());  // the samples after the last frame
  const PipelineStats st = p->stats();
  EXPECT_EQ(st.imu_processed, s.imu.size());
  EXPECT_EQ(st.frames_processed, s.frames.size());
  EXPECT_EQ(st.imu_rejected + st.frames_rejected, 0u);
  EXPECT_EQ(st.outputs, compared);
}

// Makes the worker wait inside its first on_output callback until released.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool entered = false, released = false;
  void enterAndWait() {
    std::unique_lock<std::mutex> lock(m);
    entered = true;
    cv.notify_all();
    cv.wait(lock, [&] { return released; });
  }
  void waitEntered() {
    std::unique_lock<std::mutex> lock(m);
    cv.wait(lock, [&] { return entered; });
  }
  void release() {
    std::lock_guard<std::mutex> lock(m);
    released = true;
    cv.notify_all();
  }
};

ImuSample still(std::int64_t t) {
  ImuSample s;
  s.t_ns = t;
  s.acc = Eigen::Vector3d(0, 0, 9.81);
  return s;
}

// A pipeline on a still platform without features, initialized at kT0, whose worker is held
// in the callback of the keyframe at kT0 (IMU up to kT0 queued).
std::unique_ptr<Pipeline> heldPipeline(Gate* gate, BackendParams bp, PipelineParams pp) {
  const StereoCamera camera(StereoCalibration::create(458, 457, 0, 367, 248, 0.11).value());
  std::unique_ptr<Backend> b = Backend::create(bp, ImuParams::euroc(), camera).value();
  EXPECT_TRUE(b->initialize(kT0, NavState(), ImuBias()).isOk());
  pp.on_output = [gate](const KeyframeOutput&) { gate->enterAndWait(); };
  std::unique_ptr<Pipeline> p = Pipeline::create(std::move(b), pp).value();
  for (std::int64_t t = kT0 - 50 * kMs; t <= kT0; t += 5 * kMs) {
    EXPECT_TRUE(p->addImu(still(t)).isOk());
  }
  EXPECT_TRUE(p->addFrame(StereoFrame{kT0, {}}).isOk());
  gate->waitEntered();
  return p;
}

std::vector<std::int64_t> outputTimes(Pipeline* p) {
  std::vector<std::int64_t> t;
  KeyframeOutput out;
  while (p->popOutput(&out)) t.push_back(out.t_ns - kT0);
  return t;
}

TEST(Pipeline, ImuUpToAFrameIsHandedOverBeforeTheFrame) {
  // With one pending frame allowed, a second frame before the IMU covering the first would
  // make the Backend process the first without IMU (faults().frames_without_imu).
  BackendParams bp;
  bp.max_pending_frames = 1;
  Gate gate;
  std::unique_ptr<Pipeline> p = heldPipeline(&gate, bp, PipelineParams());
  // Queued while the worker is held: both frames before the IMU that covers them.
  ASSERT_TRUE(p->addFrame(StereoFrame{kT0 + 200 * kMs, {}}).isOk());
  ASSERT_TRUE(p->addFrame(StereoFrame{kT0 + 400 * kMs, {}}).isOk());
  for (std::int64_t t = kT0 + 5 * kMs; t <= kT0 + 500 * kMs; t += 5 * kMs) {
    ASSERT_TRUE(p->addImu(still(t)).isOk());
  }
  gate.release();
  ASSERT_TRUE(p->flush().isOk());
  EXPECT_EQ(outputTimes(p.get()), (std::vector<std::int64_t>{0, 200 * kMs, 400 * kMs}));
  // flush() returned with everything processed: the IMU-rate state is at the last sample.
  EXPECT_TRUE(p->predict(kT0 + 500 * kMs).isOk());
  p->stop();
  EXPECT_EQ(p->backend().faults().frames_without_imu, 0);
  EXPECT_EQ(p->stats().discarded_at_stop, 0u);
}

// Frames at 20 Hz from 50 to 400 ms queued into 3 slots while the worker is held at the
// keyframe at 0 (keyframes every 200 ms).
std::vector<std::int64_t> overload(FrameOverload policy, PipelineStats* stats,
                                   const BackendParams& bp = BackendParams()) {
  PipelineParams pp;
  pp.frame_queue_capacity = 3;
  pp.frame_overload = policy;
  Gate gate;
  std::unique_ptr<Pipeline> p = heldPipeline(&gate, bp, pp);
  for (std::int64_t t = 50; t <= 400; t += 50) {
    EXPECT_TRUE(p->addFrame(StereoFrame{kT0 + t * kMs, {}}).isOk());
  }
  for (std::int64_t t = kT0 + 5 * kMs; t <= kT0 + 500 * kMs; t += 5 * kMs) {
    EXPECT_TRUE(p->addImu(still(t)).isOk());
  }
  gate.release();
  EXPECT_TRUE(p->flush().isOk());
  *stats = p->stats();
  return outputTimes(p.get());
}

TEST(Pipeline, OverloadDropsNonKeyframesFirst) {
  PipelineStats st;
  // Dropped 50, 100, 150 (not keyframes after 0), 250, 300 (not after 200): the keyframes
  // are those of the undropped stream.
  EXPECT_EQ(overload(FrameOverload::kDropNonKeyframesFirst, &st),
            (std::vector<std::int64_t>{0, 200 * kMs, 400 * kMs}));
  EXPECT_EQ(st.frames_dropped_non_keyframe, 5u);
  EXPECT_EQ(st.frames_dropped_oldest, 0u);
  EXPECT_EQ(st.frames_accepted, 9u);
  EXPECT_EQ(st.frames_processed, 4u);
  EXPECT_EQ(st.max_frames_queued, 3u);
}

// With keyframe rules besides the time rule, a frame from keyframes.min_interval_s to
// interval_s after the newest keyframe may be one (its tracks decide): only the frames before
// min_interval_s are certainly not keyframes, and the search for one stops at such a frame.
TEST(Pipeline, OverloadWithAdaptiveKeyframesDropsOnlyCertainNonKeyframes) {
  BackendParams bp;
  bp.keyframe_interval_s = 0.4;
  bp.keyframe_min_interval_s = 0.1;
  bp.max_parallax_px = 5.0;
  PipelineStats st;
  // Dropped 50 (before 100 ms), then the oldest: 100, 150, 200, 250. 300 and 350 have no
  // tracks (no parallax), 400 is at the maximum interval.
  EXPECT_EQ(overload(FrameOverload::kDropNonKeyframesFirst, &st, bp),
            (std::vector<std::int64_t>{0, 400 * kMs}));
  EXPECT_EQ(st.frames_dropped_non_keyframe, 1u);
  EXPECT_EQ(st.frames_dropped_oldest, 4u);
}

TEST(Pipeline, OverloadDropsTheOldestFrame) {
  PipelineStats st;
  // Dropped 50 to 250: 300 is the next keyframe, 350 and 400 are within 200 ms of it.
  EXPECT_EQ(overload(FrameOverload::kDropOldest, &st),
            (std::vector<std::int64_t>{0, 300 * kMs}));
  EXPECT_EQ(st.frames_dropped_oldest, 5u);
  EXPECT_EQ(st.frames_dropped_non_keyframe, 0u);
}

TEST(Pipeline, FullImuQueueRefusesAndStopDiscardsWhatIsQueued) {
  PipelineParams pp;
  pp.imu_queue_capacity = 12;  // the 11 samples up to kT0 fit
  Gate gate;
  std::unique_ptr<Pipeline> p = heldPipeline(&gate, BackendParams(), pp);
  const std::uint64_t processed = p->stats().imu_processed;
  EXPECT_EQ(processed, 11u);
  std::int64_t t = kT0;
  for (int k = 0; k < 12; ++k) ASSERT_TRUE(p->addImu(still(t += 5 * kMs)).isOk());
  const Status full = p->addImu(still(t += 5 * kMs));
  EXPECT_EQ(full.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(full.message().find("IMU queue full (12 samples)"), std::string::npos)
      << full.message();
  EXPECT_EQ(p->addImu(still(t - 10 * kMs)).code(), StatusCode::kInvalidArgument);  // order
  PipelineStats st = p->stats();
  EXPECT_EQ(st.imu_refused_full, 1u);
  EXPECT_EQ(st.max_imu_queued, 12u);
  // stop() while the worker is held: once add*() say "stopped", the worker is released and
  // ends without touching the queue.
  std::thread stopper([&] { p->stop(); });
  Status refused;
  do {
    refused = p->addImu(still(t += 5 * kMs));
  } while (refused.message().find("stopped") == std::string::npos);
  gate.release();
  stopper.join();
  st = p->stats();
  EXPECT_EQ(st.discarded_at_stop, 12u);
  EXPECT_EQ(st.imu_processed, processed);
  EXPECT_EQ(p->flush().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(p->addFrame(StereoFrame{t, {}}).code(), StatusCode::kFailedPrecondition);
  p->stop();  // idempotent
}

TEST(Pipeline, FinishProcessesTheFramesWaitingForImuAndTheOutputQueueIsBounded) {
  PipelineParams pp;
  pp.output_queue_capacity = 1;
  Gate gate;
  std::unique_ptr<Pipeline> p = heldPipeline(&gate, BackendParams(), pp);
  for (std::int64_t t = kT0 + 5 * kMs; t <= kT0 + 400 * kMs; t += 5 * kMs) {
    ASSERT_TRUE(p->addImu(still(t)).isOk());
  }
  ASSERT_TRUE(p->addFrame(StereoFrame{kT0 + 200 * kMs, {}}).isOk());
  ASSERT_TRUE(p->addFrame(StereoFrame{kT0 + 600 * kMs, {}}).isOk());  // after the last IMU
  gate.release();
  ASSERT_TRUE(p->flush().isOk());
  EXPECT_EQ(p->stats().outputs, 2u);  // 0 and 200 ms; 600 ms waits for the IMU
  ASSERT_TRUE(p->finish().isOk());
  PipelineStats st = p->stats();
  EXPECT_EQ(st.outputs, 3u);
  EXPECT_EQ(st.outputs_dropped, 2u);  // one slot: only the newest is left to poll
  EXPECT_EQ(outputTimes(p.get()), (std::vector<std::int64_t>{600 * kMs}));
  p->stop();
  EXPECT_EQ(p->backend().faults().frames_without_imu, 1);
}

TEST(Pipeline, ProducerThreadsAt200HzAnd20HzGiveTheDirectResults) {
  const Sequence s = simulate(4.0);
  const std::vector<KeyframeOutput> expected = direct(s, simParams());
  PipelineParams pp;
  pp.frame_queue_capacity = s.frames.size();  // no drops: the comparison is exact
  std::unique_ptr<Pipeline> p = Pipeline::create(initializedBackend(s, simParams()), pp).value();
  // The sensor clocks compressed 20x: 4 s of data in 0.2 s.
  const auto start = std::chrono::steady_clock::now();
  auto at = [&](std::int64_t t_ns) {
    return start + std::chrono::nanoseconds((t_ns - s.imu.front().t_ns) / 20);
  };
  std::atomic<std::int64_t> newest_imu{s.imu.front().t_ns};
  std::atomic<bool> producing{true};
  std::thread imu_thread([&] {
    for (const ImuSample& x : s.imu) {
      std::this_thread::sleep_until(at(x.t_ns));
      EXPECT_TRUE(p->addImu(x).isOk());
      newest_imu = x.t_ns;
    }
  });
  std::thread frame_thread([&] {
    for (const StereoFrame& f : s.frames) {
      std::this_thread::sleep_until(at(f.t_ns));
      EXPECT_TRUE(p->addFrame(f).isOk());
    }
  });
  std::vector<KeyframeOutput> got;
  std::thread consumer([&] {
    KeyframeOutput out;
    while (producing || got.size() < expected.size()) {
      if (p->popOutput(&out)) {
        got.push_back(out);
      } else if (!producing) {
        break;
      } else {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
  });
  int predictions = 0;
  std::thread predictor([&] {
    while (producing) {
      predictions += p->predict(newest_imu).isOk() ? 1 : 0;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });
  imu_thread.join();
  frame_thread.join();
  ASSERT_TRUE(p->flush().isOk());
  producing = false;
  consumer.join();
  predictor.join();
  KeyframeOutput out;
  while (p->popOutput(&out)) got.push_back(out);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) expectIdentical(got[i], expected[i]);
  const PipelineStats st = p->stats();
  EXPECT_EQ(st.imu_processed, s.imu.size());
  EXPECT_EQ(st.frames_processed, s.frames.size());
  EXPECT_EQ(st.imu_rejected + st.frames_rejected + st.outputs_dropped, 0u);
  EXPECT_GT(predictions, 0);
  std::printf(
      "{\"test\": \"pipeline_producers\", \"keyframes\": %zu, \"max_imu_queued\": %zu, "
      "\"max_frames_queued\": %zu, \"predictions\": %d}\n",
      got.size(), st.max_imu_queued, st.max_frames_queued, predictions);
}

}  // namespace
}  // namespace canopy::vio
