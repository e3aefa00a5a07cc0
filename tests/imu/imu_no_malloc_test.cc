// integrate() and the factors' evaluate() and linearize() (after a warm-up call that shapes
// the JacobianFactor) do not allocate: this executable compiles the vio/imu sources with
// EIGEN_RUNTIME_NO_MALLOC, so any Eigen heap allocation in them aborts while it is forbidden.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build this test with EIGEN_RUNTIME_NO_MALLOC (tests/imu/CMakeLists.txt)"
#endif
#include <gtest/gtest.h>

#include "vio/imu/combined_imu_factor.h"
#include "vio/imu/imu_factor.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {
namespace {

TEST(ImuNoMalloc, IntegrateEvaluateAndLinearizeDoNotAllocate) {
  ImuParams params = ImuParams::euroc();
  params.T_b_s = Pose3(Rot3::exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d::Zero());
  ImuPreintegrator pim(params), plain(params, ImuBias(), ImuPreintegrator::Mode::kConstantBias);
  const Eigen::Vector3d acc(0.3, -0.2, 9.81), gyro(0.5, -0.4, 1.2);

  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 50; ++k) {
    EXPECT_TRUE(pim.integrate(acc, gyro, 0.005).isOk());
    EXPECT_TRUE(plain.integrate(acc, gyro, 0.005).isOk());
  }
  Eigen::internal::set_is_malloc_allowed(true);

  auto combined = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), pim);
  auto imu = ImuFactor::create(X(0), V(0), X(1), V(1), B(0), plain);
  ASSERT_TRUE(combined.isOk());
  ASSERT_TRUE(imu.isOk());
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(1, 0, 0)).isOk());
  ASSERT_TRUE(values.insert(B(0), ImuBias()).isOk());
  ASSERT_TRUE(values.insert(X(1), Pose3(Rot3(), Eigen::Vector3d(0.25, 0, 0))).isOk());
  ASSERT_TRUE(values.insert(V(1), Eigen::Vector3d(1, 0, 0)).isOk());
  ASSERT_TRUE(values.insert(B(1), ImuBias()).isOk());
  JacobianFactor jf15, jf9;
  ASSERT_TRUE((*combined)->linearize(values, &jf15).isOk());  // warm-up: shapes jf
  ASSERT_TRUE((*imu)->linearize(values, &jf9).isOk());

  CombinedImuFactor::Residual r;
  CombinedImuFactor::JPose J_T_i, J_T_j;
  CombinedImuFactor::JVel J_v_i, J_v_j;
  CombinedImuFactor::JBias J_b_i, J_b_j;
  const Pose3& T = values.at<Pose3>(X(1));
  Eigen::internal::set_is_malloc_allowed(false);
  EXPECT_TRUE((*combined)->evaluate(Pose3(), Eigen::Vector3d(1, 0, 0), ImuBias(), T,
                                    Eigen::Vector3d(1, 0, 0), ImuBias(), &r, &J_T_i, &J_v_i, &J_b_i,
                                    &J_T_j, &J_v_j, &J_b_j));
  EXPECT_TRUE((*combined)->linearize(values, &jf15).isOk());
  EXPECT_TRUE((*imu)->linearize(values, &jf9).isOk());
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(r.allFinite());
}

// The guard itself works in this build (eigen_assert is active: NDEBUG is undefined for
// this target), so the test above can fail.
TEST(ImuNoMallocDeathTest, ForbiddenAllocationAborts) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::MatrixXd m(20, 20);
        m.setZero();
      },
      "heap allocation is forbidden");
}

}  // namespace
}  // namespace canopy::vio
