// StereoCamera: projection through the body-to-camera transform, back-projection, and
// every Jacobian against Ridders' numerical differences (right perturbation of T_w_b).
#include "smart_factors/stereo_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tests/smart_factors/scene.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianMatchesNumerical;

TEST(StereoCalibration, RejectsNonPositiveOrNonFinite) {
  EXPECT_TRUE(StereoCalibration::create(400, 400, 0, 320, 240, 0.1).isOk());
  EXPECT_EQ(StereoCalibration::create(0, 400, 0, 320, 240, 0.1).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(StereoCalibration::create(400, 400, 0, 320, 240, -0.1).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(StereoCalibration::create(400, std::nan(""), 0, 320, 240, 0.1).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(StereoCamera, ProjectionFormulaAndDisparity) {
  const StereoCalibration K = test::sceneCalibration();
  const Eigen::Vector3d p_c(0.4, -0.3, 5.0);
  StereoMeasurement z;
  ASSERT_TRUE(StereoCamera::projectCamera(K, p_c, &z));
  EXPECT_NEAR(z[0], K.fx * 0.4 / 5.0 + K.skew * -0.3 / 5.0 + K.cx, 1e-12);
  EXPECT_NEAR(z[2], K.fy * -0.3 / 5.0 + K.cy, 1e-12);
  EXPECT_NEAR(z[0] - z[1], K.fxb() / 5.0, 1e-12);  // right camera at +x baseline
  EXPECT_FALSE(StereoCamera::projectCamera(K, Eigen::Vector3d(0, 0, -1), &z));
  EXPECT_FALSE(StereoCamera::projectCamera(K, Eigen::Vector3d(0, 0, 0), &z));
}

TEST(StereoCamera, ProjectCameraJacobian) {
  const StereoCalibration K = test::sceneCalibration();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d p_c(test::uniform(rng, -2, 2), test::uniform(rng, -2, 2),
                              test::uniform(rng, 0.5, 20));
    StereoMeasurement z;
    Eigen::Matrix3d J;
    ASSERT_TRUE(StereoCamera::projectCamera(K, p_c, &z, &J));
    const auto f = [&](const Eigen::Vector3d& p) {
      StereoMeasurement out;
      EXPECT_TRUE(StereoCamera::projectCamera(K, p, &out));
      return out;
    };
    EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(J, f, p_c, 1e-7));
  }
}

TEST(StereoCamera, ProjectJacobiansThroughBodyToCamera) {
  const StereoCamera cam = test::sceneCamera();
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    test::Scene s = test::makeScene(rng, 1);
    const Pose3& T = s.T_w_b[0];
    StereoMeasurement z;
    StereoCamera::PoseJacobian J_T;
    Eigen::Matrix3d J_p;
    ASSERT_TRUE(cam.project(T, s.landmark, &z, &J_T, &J_p));
    // Same pixels as projecting the camera-frame point.
    StereoMeasurement z_c;
    ASSERT_TRUE(StereoCamera::projectCamera(cam.calibration(),
                                            cam.cameraPose(T).inverse() * s.landmark, &z_c));
    EXPECT_LT((z - z_c).norm(), 1e-9);
    const auto f_T = [&](const Pose3& Tx) {
      StereoMeasurement out;
      EXPECT_TRUE(cam.project(Tx, s.landmark, &out));
      return out;
    };
    const auto f_p = [&](const Eigen::Vector3d& p) {
      StereoMeasurement out;
      EXPECT_TRUE(cam.project(T, p, &out));
      return out;
    };
    EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(J_T, f_T, T, 1e-6));
    EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(J_p, f_p, s.landmark, 1e-7));
  }
}

// projectBody: the body-frame point, d z / d p_b against numerical differences, and the
// factored Jacobians (d z / d p_b · [hat(p_b) −I], d z / d p_b · R_w_bᵀ) equal project()'s.
TEST(StereoCamera, ProjectBodyFactorsBothJacobians) {
  const StereoCamera cam = test::sceneCamera();
  std::mt19937 rng(6);
  for (int trial = 0; trial < 20; ++trial) {
    test::Scene s = test::makeScene(rng, 1);
    const Pose3& T = s.T_w_b[0];
    StereoMeasurement z;
    Eigen::Vector3d p_b;
    Eigen::Matrix3d A;
    ASSERT_TRUE(cam.projectBody(T, s.landmark, &z, &p_b, &A));
    EXPECT_LT((p_b - T.inverse() * s.landmark).norm(), 1e-9);
    StereoMeasurement z_full;
    StereoCamera::PoseJacobian J_T;
    Eigen::Matrix3d J_p;
    ASSERT_TRUE(cam.project(T, s.landmark, &z_full, &J_T, &J_p));
    EXPECT_EQ(z, z_full);
    const auto f_b = [&](const Eigen::Vector3d& q) {
      StereoMeasurement out;
      Eigen::Vector3d unused;
      EXPECT_TRUE(cam.projectBody(Pose3(), q, &out, &unused));
      return out;
    };
    EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(A, f_b, p_b, 1e-7));
    StereoCamera::PoseJacobian factored;
    factored << A * Rot3::hat(p_b), -A;
    EXPECT_LT((factored - J_T).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + J_T.cwiseAbs().maxCoeff()));
    EXPECT_LT((A * T.rotation().matrix().transpose() - J_p).cwiseAbs().maxCoeff(),
              1e-12 * (1.0 + J_p.cwiseAbs().maxCoeff()));
  }
}

TEST(StereoCamera, BackprojectInvertsProjection) {
  const StereoCamera cam = test::sceneCamera();
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    test::Scene s = test::makeScene(rng, 1);
    Eigen::Vector3d p_w;
    Eigen::Matrix3d J;
    ASSERT_TRUE(cam.backproject(s.T_w_b[0], s.measured[0], &p_w, &J));
    EXPECT_LT((p_w - s.landmark).norm(), 1e-9);
    const auto f = [&](const Eigen::Vector3d& z) {
      Eigen::Vector3d out;
      EXPECT_TRUE(cam.backproject(s.T_w_b[0], z, &out));
      return out;
    };
    EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(J, f, s.measured[0], 1e-7));
  }
}

TEST(StereoCamera, BackprojectRefusesMonoAndNonPositiveDisparity) {
  const StereoCalibration K = test::sceneCalibration();
  Eigen::Vector3d p;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(isMono(StereoMeasurement(300, nan, 200)));
  EXPECT_FALSE(StereoCamera::backprojectCamera(K, StereoMeasurement(300, nan, 200), &p));
  EXPECT_FALSE(StereoCamera::backprojectCamera(K, StereoMeasurement(300, 300, 200), &p));
  EXPECT_FALSE(StereoCamera::backprojectCamera(K, StereoMeasurement(300, 301, 200), &p));
  EXPECT_TRUE(StereoCamera::backprojectCamera(K, StereoMeasurement(301, 300, 200), &p));
  EXPECT_NEAR(p.z(), K.fxb(), 1e-12);
}

}  // namespace
}  // namespace canopy
