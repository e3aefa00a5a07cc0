// Inputs that are wrong but look fine (issue 15, section 3), at the back end: observations of
// zero or negative disparity are used as monocular and counted, pixels outside the image are
// refused per observation and counted, and a camera with non-finite extrinsics is refused at
// creation instead of making every keyframe IMU-only.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "vio/backend/backend.h"

namespace canopy::vio {
namespace {

constexpr std::int64_t kImuStepNs = 5'000'000;

StereoCamera camera(int width, int height) {
  StereoCalibration K = StereoCalibration::create(458, 457, 0, 367, 248, 0.11).value();
  K.width = width;
  K.height = height;
  return StereoCamera(K);
}

ImuSample still(std::int64_t t) {
  ImuSample s;
  s.t_ns = t;
  s.acc = Eigen::Vector3d(0, 0, 9.81);
  return s;
}

// The observations of one frame of a still camera: 30 good stereo tracks (disparity 10 px), and
// per frame 3 of zero or negative disparity, 2 with the left pixel outside the 752x480 image
// and 1 with the right pixel outside it.
StereoFrame frame(std::int64_t t_ns) {
  StereoFrame f;
  f.t_ns = t_ns;
  for (int j = 0; j < 30; ++j) {
    const double u = 100.0 + 17.0 * j, v = 100.0 + 9.0 * j;
    f.observations.push_back({j, u, v, u - 10.0});
  }
  f.observations.push_back({100, 300.0, 200.0, 300.0});  // zero disparity
  f.observations.push_back({101, 310.0, 210.0, 312.5});  // negative
  f.observations.push_back({102, 320.0, 220.0, 400.0});  // negative
  f.observations.push_back({103, -40.0, 200.0, -60.0});  // left outside
  f.observations.push_back({104, 500.0, 1e6, 490.0});    // left outside (v)
  f.observations.push_back({105, 5.0, 200.0, -30.0});    // right outside
  f.observations.push_back({106, 751.4, 479.4, 741.0});  // inside, at the border
  return f;
}

struct StillRun {
  int keyframes = 0, failed = 0, mono = 0, outside = 0;
};

StillRun runStill(std::unique_ptr<Backend> b) {
  StillRun r;
  EXPECT_TRUE(b->initialize(0, NavState(), ImuBias()).isOk());
  std::int64_t t = 0;
  KeyframeOutput out;
  for (int k = 0; k < 12; ++k) {
    for (int i = 0; i < 40; ++i, t += kImuStepNs) EXPECT_TRUE(b->addImu(still(t)).isOk());
    EXPECT_TRUE(b->addFrame(frame(t - kImuStepNs)).isOk());
    while (b->popOutput(&out)) {
      ++r.keyframes;
      r.failed += out.keyframe_status == KeyframeStatus::kFailed ? 1 : 0;
      EXPECT_EQ(out.stats.mono_disparity_observations, 3) << "keyframe " << out.index;
      r.mono += out.stats.mono_disparity_observations;
      r.outside += out.stats.outside_image_observations;
      EXPECT_LT(out.T_w_b.translation().norm(), 0.05) << "keyframe " << out.index;
    }
  }
  return r;
}

TEST(BackendBadInputs, NoStereoMatchIsTheDefault) {
  const TrackObservation o;
  EXPECT_TRUE(std::isnan(o.u_right));
}

TEST(BackendBadInputs, BadDisparityIsMonoAndOutsidePixelsAreRefusedAndCounted) {
  const StillRun r =
      runStill(Backend::create(BackendParams(), ImuParams::euroc(), camera(752, 480)).value());
  ASSERT_GE(r.keyframes, 10);
  EXPECT_EQ(r.failed, 0);
  EXPECT_EQ(r.mono, 3 * r.keyframes);
  EXPECT_EQ(r.outside, 3 * r.keyframes);
}

TEST(BackendBadInputs, UnknownImageSizeDisablesTheImageCheck) {
  const StillRun r =
      runStill(Backend::create(BackendParams(), ImuParams::euroc(), camera(0, 0)).value());
  ASSERT_GE(r.keyframes, 10);
  EXPECT_EQ(r.failed, 0);
  EXPECT_EQ(r.outside, 0);
  // Track 103's right pixel gives a positive disparity; 105's too: only the three remain mono.
  EXPECT_EQ(r.mono, 3 * r.keyframes);
}

TEST(BackendBadInputs, NonFiniteExtrinsicsOrImageSizeAreRefusedAtCreation) {
  const StereoCalibration K = StereoCalibration::create(458, 457, 0, 367, 248, 0.11).value();
  const Pose3 T_b_c(Rot3(), Eigen::Vector3d(std::nan(""), 0.0, 0.0));
  const Expected<std::unique_ptr<Backend>> nan_t =
      Backend::create(BackendParams(), ImuParams::euroc(), StereoCamera(K, T_b_c));
  ASSERT_FALSE(nan_t.isOk());
  EXPECT_EQ(nan_t.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(nan_t.status().message().find("T_b_c are not finite"), std::string::npos)
      << nan_t.status().message();
  const Expected<std::unique_ptr<Backend>> size =
      Backend::create(BackendParams(), ImuParams::euroc(), camera(-1, 480));
  ASSERT_FALSE(size.isOk());
  EXPECT_NE(size.status().message().find("image size -1x480"), std::string::npos);
}

}  // namespace
}  // namespace canopy::vio
