// Triangulation: exact recovery of noise-free points (stereo, mono, mixed, 1..10 views),
// optimality of the Gauss-Newton refinement on noisy data, and each failure status on a
// constructed case.
#include "smart_factors/triangulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tests/smart_factors/scene.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<Pose3> cameraPoses(const test::Scene& s) {
  std::vector<Pose3> T;
  for (const Pose3& T_w_b : s.T_w_b) T.push_back(s.camera.cameraPose(T_w_b));
  return T;
}

TEST(Triangulation, RecoversNoiseFreePointsExactly) {
  std::mt19937 rng(7);
  const TriangulationParams params;
  for (int n = 1; n <= 10; ++n) {
    for (int variant = 0; variant < 3; ++variant) {
      // 0: all stereo, 1: all mono (n ≥ 2), 2: every other view mono.
      if (variant == 1 && n < 2) continue;
      std::vector<int> mono;
      for (int i = 0; i < n; ++i) {
        if (variant == 1 || (variant == 2 && i % 2 == 1)) mono.push_back(i);
      }
      const test::Scene s = test::makeScene(rng, n, 0.0, mono);
      const TriangulationResult r =
          triangulate(s.camera.calibration(), cameraPoses(s), s.measured, params);
      ASSERT_EQ(r.status, TriangulationStatus::kValid) << "n " << n << " variant " << variant;
      EXPECT_LT((r.point - s.landmark).norm(), 1e-9 * s.landmark.norm())
          << "n " << n << " variant " << variant;
      EXPECT_LT(r.max_reprojection_error, 1e-6);
    }
  }
}

TEST(Triangulation, SingleStereoViewByDisparity) {
  std::mt19937 rng(8);
  const test::Scene s = test::makeScene(rng, 1);
  const Pose3 T_w_c = s.camera.cameraPose(s.T_w_b[0]);
  const TriangulationResult r =
      triangulateStereo(s.camera.calibration(), T_w_c, s.measured[0], TriangulationParams());
  ASSERT_TRUE(r.valid());
  EXPECT_LT((r.point - s.landmark).norm(), 1e-10 * s.landmark.norm());
}

// On noisy data the refined point is a stationary point of the reprojection error:
// Σ Jᵢᵀ rᵢ = 0 (to round-off when the step tolerance asks for it), and it is no worse than
// the linear solution. The default tolerance stops within step_tolerance·(1 + ‖p‖) of it.
TEST(Triangulation, GaussNewtonReachesAStationaryPoint) {
  std::mt19937 rng(9);
  for (int n = 2; n <= 8; ++n) {
    const test::Scene s = test::makeScene(rng, n, 1.0, {0});
    const std::vector<Pose3> T = cameraPoses(s);
    TriangulationParams params;
    params.step_tolerance = 1e-12;
    const TriangulationResult r = triangulate(s.camera.calibration(), T, s.measured, params);
    ASSERT_TRUE(r.valid());
    const TriangulationParams defaults;
    const TriangulationResult r_default =
        triangulate(s.camera.calibration(), T, s.measured, defaults);
    ASSERT_TRUE(r_default.valid());
    EXPECT_LT((r_default.point - r.point).norm(),
              defaults.step_tolerance * (1.0 + r.point.norm()))
        << "n " << n;
    TriangulationParams linear_only = params;
    linear_only.max_iterations = 0;
    const TriangulationResult lin = triangulate(s.camera.calibration(), T, s.measured, linear_only);
    ASSERT_TRUE(lin.valid());
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    double cost = 0.0, cost_lin = 0.0;
    for (int i = 0; i < n; ++i) {
      StereoMeasurement z, z_lin;
      Eigen::Matrix3d J;
      ASSERT_TRUE(s.camera.project(s.T_w_b[i], r.point, &z, nullptr, &J));
      ASSERT_TRUE(s.camera.project(s.T_w_b[i], lin.point, &z_lin));
      Eigen::Vector3d e = z - s.measured[i], e_lin = z_lin - s.measured[i];
      if (i == 0) {
        e[1] = e_lin[1] = 0.0;
        J.row(1).setZero();
      }
      grad += J.transpose() * e;
      cost += e.squaredNorm();
      cost_lin += e_lin.squaredNorm();
    }
    EXPECT_LT(grad.norm(), 1e-7) << "n " << n;
    EXPECT_LE(cost, cost_lin + 1e-12) << "n " << n;
  }
}

TEST(Triangulation, FromAPreviousPointEqualsFromScratch) {
  // Warm starts near the answer (the previous linearization's point) and far from it, and
  // starts behind the cameras, which fall back to the linear solution: the same point and
  // status as triangulate() (both refined to round-off here, so that the comparison is of
  // the points they converge to, not of where the default tolerance stops them).
  std::mt19937 rng(13);
  for (int n = 2; n <= 12; ++n) {
    const test::Scene s = test::makeScene(rng, n, 1.0, {0});
    const std::vector<Pose3> T = cameraPoses(s);
    TriangulationParams params;
    params.step_tolerance = 1e-12;
    const TriangulationResult ref = triangulate(s.camera.calibration(), T, s.measured, params);
    ASSERT_TRUE(ref.valid());
    const Eigen::Vector3d behind = 2.0 * T[0].translation() - ref.point;
    for (const Eigen::Vector3d& start :
         {Eigen::Vector3d(ref.point + test::randomVector<3>(rng, 0.01)),
          Eigen::Vector3d(ref.point + test::randomVector<3>(rng, 0.5)), behind}) {
      const TriangulationResult r =
          triangulateFrom(s.camera.calibration(), T, s.measured, start, params);
      ASSERT_EQ(r.status, ref.status) << "n " << n;
      EXPECT_LT((r.point - ref.point).norm(), 1e-9 * (1.0 + ref.point.norm())) << "n " << n;
    }
  }
  // The rank test still applies: parallel mono rays from one place are degenerate.
  const test::Scene one = test::makeScene(rng, 1, 0.0, {0});
  const Pose3 T0 = one.camera.cameraPose(one.T_w_b[0]);
  const std::vector<StereoMeasurement> z(2, one.measured[0]);
  EXPECT_EQ(triangulateFrom(one.camera.calibration(), {T0, T0}, z, one.landmark, TriangulationParams())
                .status,
            TriangulationStatus::kDegenerate);
}

TEST(Triangulation, OneMonoViewIsDegenerate) {
  std::mt19937 rng(10);
  const test::Scene s = test::makeScene(rng, 1, 0.0, {0});
  const TriangulationResult r =
      triangulate(s.camera.calibration(), cameraPoses(s), s.measured, TriangulationParams());
  EXPECT_EQ(r.status, TriangulationStatus::kDegenerate);
}

TEST(Triangulation, ZeroDisparityIsDegenerate) {
  std::mt19937 rng(12);
  test::Scene s = test::makeScene(rng, 1);
  s.measured[0][1] = s.measured[0][0];  // point at infinity
  const TriangulationResult r =
      triangulate(s.camera.calibration(), cameraPoses(s), s.measured, TriangulationParams());
  EXPECT_EQ(r.status, TriangulationStatus::kDegenerate);
  // Above min_disparity the same view is fine.
  s.measured[0][1] = s.measured[0][0] - 0.5;
  EXPECT_TRUE(triangulate(s.camera.calibration(), cameraPoses(s), s.measured, TriangulationParams())
                  .valid());
}

TEST(Triangulation, ParallelMonoRaysAreDegenerate) {
  // Two mono views from one camera centre (pure rotation): the rays meet everywhere on a
  // line, so the rank test must refuse.
  std::mt19937 rng(13);
  const test::Scene s = test::makeScene(rng, 1, 0.0, {0});
  const Pose3 T0 = s.camera.cameraPose(s.T_w_b[0]);
  const Pose3 T1(T0.rotation() * Rot3::exp(Eigen::Vector3d(0.0, 0.05, 0.0)), T0.translation());
  StereoMeasurement z1;
  ASSERT_TRUE(StereoCamera::projectCamera(s.camera.calibration(), T1.inverse() * s.landmark, &z1));
  z1[1] = kNaN;
  const TriangulationResult r =
      triangulate(s.camera.calibration(), {T0, T1}, {s.measured[0], z1}, TriangulationParams());
  EXPECT_EQ(r.status, TriangulationStatus::kDegenerate);
}

TEST(Triangulation, PointBehindTheCameras) {
  // Pixels of a point behind two cameras (the projection formula with z < 0): the rays meet
  // behind them.
  const StereoCalibration K = test::sceneCalibration();
  const Eigen::Vector3d p_w(0.3, 0.2, -6.0);
  std::vector<Pose3> T = {Pose3(), Pose3(Rot3(), Eigen::Vector3d(1.0, 0.0, 0.0))};
  std::vector<StereoMeasurement> z;
  for (const Pose3& Tc : T) {
    const Eigen::Vector3d p = Tc.inverse() * p_w;
    z.emplace_back(K.fx * p.x() / p.z() + K.skew * p.y() / p.z() + K.cx, kNaN,
                   K.fy * p.y() / p.z() + K.cy);
  }
  const TriangulationResult r = triangulate(K, T, z, TriangulationParams());
  EXPECT_EQ(r.status, TriangulationStatus::kBehindCamera);
  // checkTriangulation reports the same for the point itself.
  EXPECT_EQ(checkTriangulation(K, T, z, p_w, TriangulationParams()).status,
            TriangulationStatus::kBehindCamera);
}

TEST(Triangulation, FarPoint) {
  std::mt19937 rng(14);
  const test::Scene s = test::makeScene(rng, 3);
  TriangulationParams params;
  params.landmark_distance_threshold = 3.0;  // the scene's landmark is 4 to 8 m away
  EXPECT_EQ(triangulate(s.camera.calibration(), cameraPoses(s), s.measured, params).status,
            TriangulationStatus::kFarPoint);
  params.landmark_distance_threshold = 20.0;
  EXPECT_TRUE(triangulate(s.camera.calibration(), cameraPoses(s), s.measured, params).valid());
}

TEST(Triangulation, OutlierByMaximumReprojectionError) {
  std::mt19937 rng(15);
  test::Scene s = test::makeScene(rng, 4, 0.3);
  TriangulationParams params;
  params.outlier_threshold = 3.0;
  const TriangulationResult clean =
      triangulate(s.camera.calibration(), cameraPoses(s), s.measured, params);
  ASSERT_TRUE(clean.valid());
  EXPECT_LT(clean.max_reprojection_error, 3.0);
  s.measured[2][2] += 25.0;  // one view 25 px off in v
  const TriangulationResult bad =
      triangulate(s.camera.calibration(), cameraPoses(s), s.measured, params);
  EXPECT_EQ(bad.status, TriangulationStatus::kOutlier);
  EXPECT_GT(bad.max_reprojection_error, 3.0);
}

TEST(Triangulation, StatusNames) {
  EXPECT_STREQ(toString(TriangulationStatus::kValid), "valid");
  EXPECT_STREQ(toString(TriangulationStatus::kFarPoint), "far point");
}

}  // namespace
}  // namespace canopy
