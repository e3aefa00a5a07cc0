// Real data: GTSAM's KITTI-derived stereo VO problem (VO_stereo_factors_large.txt, 26 poses,
// 2634 landmarks, 8189 observations; formats in ../shared/data/README.md). Batch LM with one
// smart factor per landmark must reach the same poses as batch LM with explicit landmarks
// and stereo projection factors, and the same final error. x1 is pinned by a tight prior
// (GTSAM's examples use a NonlinearEquality).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/graph/prior_factor.h"
#include "smart_factors/smart_stereo_factor.h"
#include "smart_factors/stereo_projection_factor.h"
#include "tests/support/data_path.h"

namespace canopy {
namespace {

constexpr const char* kDir = "gtsam_examples_data/";

struct VoData {
  StereoCalibration K;
  std::map<int, Pose3> poses;  // T_w_c; the body is the left camera
  struct Row {
    int pose, landmark;
    StereoMeasurement z;
    Eigen::Vector3d p_c;
  };
  std::vector<Row> rows;
};

::testing::AssertionResult load(VoData* data) {
  const std::string cal = test::dataPath(std::string(kDir) + "VO_calibration.txt");
  std::ifstream fc(cal);
  double fx, fy, s, u0, v0, b;
  if (!(fc >> fx >> fy >> s >> u0 >> v0 >> b)) return ::testing::AssertionFailure() << cal;
  data->K = StereoCalibration::create(fx, fy, s, u0, v0, b).value();
  const std::string posef = test::dataPath(std::string(kDir) + "VO_camera_poses_large.txt");
  std::ifstream fp(posef);
  std::string line;
  int lineno = 0;
  while (std::getline(fp, line)) {
    ++lineno;
    std::istringstream is(line);
    int id;
    Eigen::Matrix4d M;
    if (!(is >> id)) continue;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c)
        if (!(is >> M(r, c))) return ::testing::AssertionFailure() << posef << ":" << lineno;
    data->poses[id] = Pose3::fromMatrix(M);
  }
  const std::string obsf = test::dataPath(std::string(kDir) + "VO_stereo_factors_large.txt");
  std::ifstream fo(obsf);
  lineno = 0;
  while (std::getline(fo, line)) {
    ++lineno;
    std::istringstream is(line);
    VoData::Row r;
    if (!(is >> r.pose)) continue;
    if (!(is >> r.landmark >> r.z[0] >> r.z[1] >> r.z[2] >> r.p_c[0] >> r.p_c[1] >> r.p_c[2]))
      return ::testing::AssertionFailure() << obsf << ":" << lineno;
    data->rows.push_back(r);
  }
  return ::testing::AssertionSuccess();
}

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(SmartFactorsRealData, KittiStereoVoSmartEqualsExplicitLandmarks) {
  CANOPY_SKIP_IF_NO_DATA(std::string(kDir) + "VO_stereo_factors_large.txt");
  CANOPY_SKIP_IF_NO_DATA(std::string(kDir) + "VO_camera_poses_large.txt");
  CANOPY_SKIP_IF_NO_DATA(std::string(kDir) + "VO_calibration.txt");
  VoData data;
  ASSERT_TRUE(load(&data));
  ASSERT_EQ(data.poses.size(), 26u);
  ASSERT_EQ(data.rows.size(), 8189u);
  const StereoCamera camera(data.K);  // body = left camera
  SmartStereoParams params;
  const NoiseModel pixel = NoiseModel::isotropic(3, params.pixel_sigma).value();
  const int first = data.poses.begin()->first;

  Values poses;
  for (const auto& [id, T] : data.poses) ASSERT_TRUE(poses.insert(X(id), T).isOk());
  const NoiseModel pin = NoiseModel::isotropic(6, 1e-6).value();

  // Explicit: landmarks initialised from their first observation (camPose.transformFrom).
  FactorGraph explicit_graph;
  Values explicit_values = poses;
  explicit_graph.emplace<PriorFactor<Pose3>>(X(first), data.poses.at(first), pin);
  std::map<int, std::vector<StereoObservation>> tracks;
  for (const VoData::Row& r : data.rows) {
    StereoMeasurement z = r.z;
    // The smart factor's rule (triangulation.h): too small a disparity is mono.
    if (!(z[0] - z[1] >= params.triangulation.min_disparity)) z[1] = std::nan("");
    explicit_graph.emplace<StereoProjectionFactor>(X(r.pose), L(r.landmark), z, camera, pixel);
    if (!explicit_values.exists(L(r.landmark))) {
      ASSERT_TRUE(explicit_values.insert(L(r.landmark), data.poses.at(r.pose) * r.p_c).isOk());
    }
    tracks[r.landmark].push_back({X(r.pose), r.z});
  }
  ASSERT_EQ(tracks.size(), 2634u);

  BatchOptions options;
  options.relative_error_tol = 1e-12;
  options.absolute_error_tol = 1e-12;
  options.max_iterations = 200;
  auto t0 = std::chrono::steady_clock::now();
  const BatchSummary se = optimizeBatch(explicit_graph, options, &explicit_values);
  const double t_explicit = seconds(t0);
  ASSERT_TRUE(se.status.isOk()) << se.toString();
  EXPECT_TRUE(se.converged()) << se.toString();

  for (const double threshold : {0.0, params.triangulation.retriangulation_threshold}) {
    SmartStereoParams smart_params = params;
    smart_params.triangulation.retriangulation_threshold = threshold;
    FactorGraph smart_graph;
    Values smart_values = poses;
    smart_graph.emplace<PriorFactor<Pose3>>(X(first), data.poses.at(first), pin);
    for (const auto& [id, obs] : tracks) {
      auto f = SmartStereoFactor::create(obs, camera, smart_params);
      ASSERT_TRUE(f.isOk()) << "landmark " << id << ": " << f.status().toString();
      smart_graph.add(std::move(f).value());
    }

    t0 = std::chrono::steady_clock::now();
    const BatchSummary ss = optimizeBatch(smart_graph, options, &smart_values);
    const double t_smart = seconds(t0);
    ASSERT_TRUE(ss.status.isOk()) << ss.toString();
    EXPECT_TRUE(ss.converged()) << ss.toString();

    int usable = 0;
    for (FactorSlot s = 1; s < smart_graph.numSlots(); ++s) {
      const auto* f = static_cast<const SmartStereoFactor*>(smart_graph.at(s));
      double e = 0.0;
      ASSERT_TRUE(f->error(smart_values, &e).isOk());
      usable += f->state() == SmartStereoFactor::State::kValid ? 1 : 0;
    }

    double max_dt = 0.0, max_dR = 0.0, max_moved = 0.0;
    for (const auto& [id, T0] : data.poses) {
      const Pose3& a = explicit_values.at<Pose3>(X(id));
      const Pose3& b = smart_values.at<Pose3>(X(id));
      max_dt = std::max(max_dt, (a.translation() - b.translation()).norm());
      max_dR = std::max(max_dR, a.rotation().boxminus(b.rotation()).norm());
      max_moved = std::max(max_moved, (a.translation() - T0.translation()).norm());
    }
    std::printf(
        "{\"test\": \"kitti_vo_large\", \"retriangulation_threshold\": %g, \"explicit_error\": "
        "%.10g, \"smart_error\": %.10g, "
        "\"explicit_initial_error\": %.10g, \"smart_initial_error\": %.10g, "
        "\"explicit_iterations\": %d, \"smart_iterations\": %d, \"max_translation_diff_m\": %.3g, "
        "\"max_rotation_diff_rad\": %.3g, \"max_pose_moved_m\": %.3g, \"usable_smart_factors\": "
        "%d, "
        "\"explicit_s\": %.3f, \"smart_s\": %.3f}\n",
        threshold, se.final_error, ss.final_error, se.initial_error, ss.initial_error,
        se.iterations, ss.iterations, max_dt, max_dR, max_moved, usable, t_explicit, t_smart);
    // The optimization moved the poses (the test is not comparing two copies of the input)...
    EXPECT_GT(max_moved, 1e-3);
    // ...to the same place.
    // Re-triangulating at every step, the two problems are the same up to round-off; with the
    // default cache a point is kept while its poses move less than 1e-5, which perturbs the
    // optimum at that scale.
    const bool exact = threshold == 0.0;
    EXPECT_LT(max_dt, exact ? 1e-7 : 3e-5);
    EXPECT_LT(max_dR, exact ? 1e-8 : 3e-6);
    EXPECT_NEAR(ss.final_error, se.final_error, (exact ? 1e-9 : 1e-6) * se.final_error);
  }
}

}  // namespace
}  // namespace canopy
