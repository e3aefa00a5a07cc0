// Alignment: known transforms (and scale) recovered exactly by each method, position+yaw
// leaving roll/pitch errors in place, alignment on the first N frames, invalid requests.
#include "datasets/evaluation/alignment.h"

#include <gtest/gtest.h>

#include <random>

#include "datasets/evaluation/trajectory_metrics.h"
#include "tests/evaluation/eval_test_util.h"

namespace canopy::eval {
namespace {

using test::unalign;
using test::wobblyHelix;

constexpr double kRadToDeg = 180.0 / M_PI;

struct Pairs {
  std::vector<Pose3> gt, est;
};

Pairs transformed(int n, const Rot3& R, const Eigen::Vector3d& t, double s) {
  Pairs p;
  p.gt = wobblyHelix(n).T_w_b;
  for (const Pose3& T : p.gt) p.est.push_back(unalign(T, R, t, s));
  return p;
}

void expectRecovered(const Sim3Alignment& a, const Rot3& R, const Eigen::Vector3d& t, double s) {
  EXPECT_TRUE(a.R.isApprox(R, 1e-10)) << a.R.matrix() << "\nvs\n" << R.matrix();
  EXPECT_LT((a.t - t).norm(), 1e-10) << a.t.transpose();
  EXPECT_NEAR(a.scale, s, 1e-12);
}

TEST(Alignment, Sim3RecoversRotationTranslationAndScale) {
  const Rot3 R = Rot3::exp(Eigen::Vector3d(0.3, -0.2, 1.1));
  const Eigen::Vector3d t(1.0, -2.0, 0.5);
  const Pairs p = transformed(300, R, t, 1.7);
  const Expected<Sim3Alignment> a = alignTrajectory(p.gt, p.est, AlignmentType::kSim3);
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  expectRecovered(a.value(), R, t, 1.7);
  const AteResult ate = computeAte(p.gt, p.est, a.value());
  EXPECT_LT(ate.translation.max, 1e-10);
  EXPECT_LT(ate.rotation.max, 1e-7);  // deg
}

TEST(Alignment, Se3RecoversRigidTransform) {
  const Rot3 R = Rot3::exp(Eigen::Vector3d(-0.7, 0.4, 2.5));
  const Eigen::Vector3d t(-3.0, 0.25, 4.0);
  const Pairs p = transformed(300, R, t, 1.0);
  const Expected<Sim3Alignment> a = alignTrajectory(p.gt, p.est, AlignmentType::kSe3);
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  expectRecovered(a.value(), R, t, 1.0);
  EXPECT_LT(computeAte(p.gt, p.est, a.value()).translation.max, 1e-10);
}

TEST(Alignment, Se3DoesNotFitScale) {
  // A scaled estimate: se3 keeps s = 1 and leaves an error that sim3 removes.
  const Pairs p = transformed(300, Rot3(), Eigen::Vector3d::Zero(), 1.25);
  const Sim3Alignment se3 = alignTrajectory(p.gt, p.est, AlignmentType::kSe3).value();
  const Sim3Alignment sim3 = alignTrajectory(p.gt, p.est, AlignmentType::kSim3).value();
  EXPECT_EQ(se3.scale, 1.0);
  EXPECT_GT(computeAte(p.gt, p.est, se3).translation.rmse, 0.1);
  EXPECT_LT(computeAte(p.gt, p.est, sim3).translation.rmse, 1e-10);
}

TEST(Alignment, PosYawRecoversYawAndTranslation) {
  const Rot3 R = Rot3::fromYawPitchRoll(-2.2, 0.0, 0.0);
  const Eigen::Vector3d t(0.5, 7.0, -1.0);
  const Pairs p = transformed(300, R, t, 1.0);
  const Expected<Sim3Alignment> a = alignTrajectory(p.gt, p.est, AlignmentType::kPosYaw);
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  expectRecovered(a.value(), R, t, 1.0);
  const AteResult ate = computeAte(p.gt, p.est, a.value());
  EXPECT_LT(ate.translation.max, 1e-10);
  EXPECT_LT(ate.rotation.max, 1e-7);
}

TEST(Alignment, PosYawOnAHoverTakesTheYawFromOrientations) {
  // A 3 mm hover: with 1 mm position noise the positions alone give an arbitrary yaw; the
  // orientations (same offset Rz(0.8) up to 0.2 degree of noise) give it to that noise.
  std::mt19937 rng(7);
  std::normal_distribution<double> mm(0.0, 1e-3), small(0.0, 0.2 / kRadToDeg);
  const Rot3 R = Rot3::fromYawPitchRoll(0.8, 0.0, 0.0);
  const Eigen::Vector3d t(0.9, -0.3, 1.2);
  Pairs p;
  for (int k = 0; k < 100; ++k) {
    const double s = 0.1 * k;
    const Pose3 T_gt(Rot3::fromYawPitchRoll(0.3 * std::sin(s), 0.1 * std::cos(s), 0.05),
                     Eigen::Vector3d(1.0 + 3e-3 * std::sin(s), 2.0 + 3e-3 * std::cos(s), 1.5));
    p.gt.push_back(T_gt);
    const Pose3 T_est = unalign(T_gt, R, t, 1.0);
    p.est.emplace_back(
        T_est.rotation() * Rot3::exp(Eigen::Vector3d(small(rng), small(rng), small(rng))),
        T_est.translation() + Eigen::Vector3d(mm(rng), mm(rng), mm(rng)));
  }
  const Sim3Alignment a = alignTrajectory(p.gt, p.est, AlignmentType::kPosYaw).value();
  EXPECT_NEAR(a.R.matrix()(2, 2), 1.0, 1e-15);
  EXPECT_LT((a.R.inverse() * R).log().norm() * kRadToDeg, 0.1);
  EXPECT_LT(computeAte(p.gt, p.est, a).rotation.rmse, 0.5);
  EXPECT_LT(computeAte(p.gt, p.est, a).translation.rmse, 3e-3);
}

TEST(Alignment, PosYawLeavesRollAndPitchErrors) {
  // The estimate's world is tilted by 3 degrees of roll and 2 of pitch besides a yaw: a
  // gravity-aligned (VIO) estimate cannot be tilted, and posyaw must not hide that.
  const double roll = 3.0 / kRadToDeg, pitch = 2.0 / kRadToDeg;
  const Rot3 R = Rot3::fromYawPitchRoll(0.9, pitch, roll);
  const Pairs p = transformed(300, R, Eigen::Vector3d(1, 2, 3), 1.0);
  const Sim3Alignment yaw = alignTrajectory(p.gt, p.est, AlignmentType::kPosYaw).value();
  const Sim3Alignment se3 = alignTrajectory(p.gt, p.est, AlignmentType::kSe3).value();
  // The rotation is about z only, whatever the data.
  EXPECT_NEAR(yaw.R.matrix()(2, 2), 1.0, 1e-15);
  const AteResult ate_yaw = computeAte(p.gt, p.est, yaw);
  const AteResult ate_se3 = computeAte(p.gt, p.est, se3);
  EXPECT_LT(ate_se3.translation.max, 1e-10);
  EXPECT_GT(ate_yaw.translation.rmse, 0.05);  // a few cm over a trajectory of metres
  // A rotation that moves the vertical by γ turns by at least γ, and a rotation about z
  // does not move the vertical: no yaw can bring the error below the tilt of the estimate's
  // world, the angle between R_e·e_z and e_z, acos(cos(pitch)·cos(roll)).
  const double tilt_deg = std::acos(std::cos(pitch) * std::cos(roll)) * kRadToDeg;
  EXPECT_GE(ate_yaw.rotation.min, tilt_deg - 1e-9);
  EXPECT_LT(ate_yaw.rotation.max, tilt_deg + 0.5);
}

TEST(Alignment, FirstFramesOnly) {
  // The estimate follows the transform exactly for 40 poses and then drifts away: aligning
  // on the first 40 recovers the transform, aligning on all of them does not.
  const Rot3 R = Rot3::fromYawPitchRoll(0.4, 0.0, 0.0);
  const Eigen::Vector3d t(2.0, -1.0, 0.3);
  Pairs p = transformed(200, R, t, 1.0);
  for (std::size_t k = 40; k < p.est.size(); ++k) {
    p.est[k] = Pose3(p.est[k].rotation(),
                     p.est[k].translation() + Eigen::Vector3d(0.01, 0.004, -0.002) * (k - 39.0));
  }
  for (AlignmentType type : {AlignmentType::kSe3, AlignmentType::kPosYaw, AlignmentType::kSim3}) {
    const Sim3Alignment first = alignTrajectory(p.gt, p.est, type, 40).value();
    expectRecovered(first, R, t, 1.0);
    const Sim3Alignment all = alignTrajectory(p.gt, p.est, type, -1).value();
    EXPECT_GT((all.t - t).norm(), 1e-3) << toString(type);
  }
}

TEST(Alignment, SingleFrameUsesTheFirstPose) {
  // Noise on every pose but the first: one-frame alignment is exact from that pose alone.
  const Rot3 R = Rot3::fromYawPitchRoll(-1.0, 0.1, 0.05);
  const Eigen::Vector3d t(0.0, 3.0, 1.0);
  Pairs p = transformed(50, R, t, 1.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (std::size_t k = 1; k < p.est.size(); ++k) {
    p.est[k] = Pose3(p.est[k].rotation(),
                     p.est[k].translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  expectRecovered(alignTrajectory(p.gt, p.est, AlignmentType::kSe3, 1).value(), R, t, 1.0);
  // posyaw from one pose: the yaw of R_gt0 R_est0ᵀ (= R) that is nearest, here -1.0 rad.
  const Sim3Alignment yaw = alignTrajectory(p.gt, p.est, AlignmentType::kPosYaw, 1).value();
  const Eigen::Matrix3d M = R.matrix();
  EXPECT_NEAR(yaw.R.log().z(), std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1)), 1e-12);
  EXPECT_LT((yaw.apply(p.est[0].translation()) - p.gt[0].translation()).norm(), 1e-12);
}

TEST(Alignment, NoneIsIdentity) {
  const Pairs p = transformed(10, Rot3::fromYawPitchRoll(1, 0, 0), Eigen::Vector3d(1, 0, 0), 1);
  const Sim3Alignment a = alignTrajectory(p.gt, p.est, AlignmentType::kNone).value();
  EXPECT_TRUE(a.R.isApprox(Rot3(), 0.0));
  EXPECT_EQ(a.t, Eigen::Vector3d::Zero());
  EXPECT_EQ(a.scale, 1.0);
}

TEST(Alignment, RejectsInvalidRequests) {
  const Pairs p = transformed(10, Rot3(), Eigen::Vector3d::Zero(), 1.0);
  for (int bad : {0, -2, 11}) {
    const Expected<Sim3Alignment> a = alignTrajectory(p.gt, p.est, AlignmentType::kSe3, bad);
    ASSERT_FALSE(a.isOk()) << bad;
    EXPECT_EQ(a.status().code(), StatusCode::kInvalidArgument);
  }
  EXPECT_FALSE(alignTrajectory(p.gt, p.est, AlignmentType::kSim3, 1).isOk());
  EXPECT_FALSE(alignTrajectory({}, {}, AlignmentType::kSe3).isOk());
  // All estimate positions equal: the scale is undetermined.
  std::vector<Pose3> still(p.gt.size(), Pose3(Rot3(), Eigen::Vector3d(1, 1, 1)));
  const Expected<Sim3Alignment> a = alignTrajectory(p.gt, still, AlignmentType::kSim3);
  ASSERT_FALSE(a.isOk());
  EXPECT_NE(a.status().message().find("equal"), std::string::npos);
}

TEST(Alignment, ParsesTypeNames) {
  AlignmentType t = AlignmentType::kNone;
  for (const char* name : {"se3", "posyaw", "sim3", "none"}) {
    ASSERT_TRUE(parseAlignmentType(name, &t)) << name;
    EXPECT_STREQ(toString(t), name);
  }
  EXPECT_FALSE(parseAlignmentType("SE3", &t));
  EXPECT_FALSE(parseAlignmentType("4dof", &t));
}

}  // namespace
}  // namespace canopy::eval
