// SmartStereoFactor against its definition: explicit landmark + StereoProjectionFactors,
// linearized densely and the landmark eliminated by a dense Schur complement, must give the
// same Hessian, gradient and error (1e-9, relative to the largest entry) for 2 to 10 views;
// the Jacobian (null-space) mode must give the same quadratic and Gauss-Newton step; the
// gradient must be the numerical gradient of error(). Then creation errors, degeneracy
// handling and the retriangulation cache.
#include "smart_factors/smart_stereo_factor.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "smart_factors/stereo_projection_factor.h"
#include "tests/smart_factors/scene.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::unique_ptr<SmartStereoFactor> makeFactor(const test::Scene& s,
                                              const SmartStereoParams& params = {}) {
  auto f = SmartStereoFactor::create(test::observationsOf(s), s.camera, params);
  CANOPY_CHECK(f.isOk()) << f.status().toString();
  return std::move(f).value();
}

struct DenseSchur {
  Eigen::MatrixXd G;
  Eigen::VectorXd g;
  double f = 0.0;
  double error = 0.0;
  Eigen::MatrixXd H_full;  // [poses, landmark] Hessian
  Eigen::VectorXd g_full;
};

// Explicit landmark at `p_w`: stack the whitened StereoProjectionFactor Jacobians over
// (δx_1 … δx_m, δp), then eliminate δp densely.
DenseSchur explicitSchur(const test::Scene& s, const Values& poses, const Eigen::Vector3d& p_w,
                         const NoiseModel& noise) {
  const int m = static_cast<int>(s.measured.size());
  const int n = 6 * m;
  Values values = poses;
  EXPECT_TRUE(values.insert(L(0), p_w).isOk());
  std::vector<int> rows;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * m, n + 3);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * m);
  DenseSchur out;
  for (int i = 0; i < m; ++i) {
    StereoProjectionFactor f(X(i), L(0), s.measured[i], s.camera, noise);
    JacobianFactor jf;
    EXPECT_TRUE(f.linearize(values, &jf).isOk());
    A.block(3 * i, 6 * i, 3, 6) = jf.A(0);
    A.block(3 * i, n, 3, 3) = jf.A(1);
    b.segment<3>(3 * i) = jf.b();
    double e = 0.0;
    EXPECT_TRUE(f.error(values, &e).isOk());
    out.error += e;
  }
  out.H_full = A.transpose() * A;
  out.g_full = A.transpose() * b;
  const Eigen::MatrixXd Hpp_inv = out.H_full.bottomRightCorner(3, 3).inverse();
  const Eigen::MatrixXd Hxp = out.H_full.topRightCorner(n, 3);
  out.G = out.H_full.topLeftCorner(n, n) - Hxp * Hpp_inv * Hxp.transpose();
  out.g = out.g_full.head(n) - Hxp * Hpp_inv * out.g_full.tail(3);
  out.f = b.squaredNorm() - out.g_full.tail(3).dot(Hpp_inv * out.g_full.tail(3));
  return out;
}

double scaleOf(const Eigen::MatrixXd& M) { return std::max(1.0, M.cwiseAbs().maxCoeff()); }

void expectHessianMatches(const HessianFactor& h, const DenseSchur& ref, double tol = 1e-9) {
  const int n = h.cols();
  ASSERT_EQ(n, ref.G.rows());
  const Eigen::MatrixXd& info = h.augmentedInformation();
  const double sG = scaleOf(ref.G);
  EXPECT_LT((info.topLeftCorner(n, n) - ref.G).cwiseAbs().maxCoeff(), tol * sG);
  EXPECT_LT((info.topRightCorner(n, 1) - ref.g).cwiseAbs().maxCoeff(), tol * scaleOf(ref.g));
  EXPECT_NEAR(info(n, n), ref.f, tol * std::max(1.0, std::abs(ref.f)));
  // Both triangles are written.
  EXPECT_LT((info - info.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scaleOf(info));
}

// Noisy measurements (some mono), perturbed poses: a general linearization point.
struct Case {
  test::Scene scene;
  Values values;
};
Case makeCase(std::mt19937& rng, int m) {
  std::vector<int> mono;
  if (m >= 3) mono = {1};
  if (m >= 6) mono.push_back(4);
  Case c{test::makeScene(rng, m, 0.8, mono), Values()};
  c.values = test::poseValues(rng, c.scene, 0.01);
  return c;
}

TEST(SmartStereoFactor, SchurComplementEqualsExplicitLandmark) {
  std::mt19937 rng(21);
  for (int m = 2; m <= 10; ++m) {
    // Without refinement the landmark is the linear solution, where Eᵀb ≠ 0: every term of
    // the Schur complement matters.
    for (const bool refine : {true, false}) {
      const Case c = makeCase(rng, m);
      SmartStereoParams params;
      params.pixel_sigma = 0.7;
      if (!refine) params.triangulation.max_iterations = 0;
      const auto factor = makeFactor(c.scene, params);
      HessianFactor h;
      ASSERT_TRUE(factor->linearizeHessian(c.values, &h).isOk());
      ASSERT_EQ(factor->state(), SmartStereoFactor::State::kValid) << "m " << m;
      ASSERT_EQ(h.numKeys(), m);
      for (int i = 0; i < m; ++i) EXPECT_EQ(h.key(i), X(i));
      const DenseSchur ref =
          explicitSchur(c.scene, c.values, factor->point(), NoiseModel::isotropic(3, 0.7).value());
      SCOPED_TRACE("m = " + std::to_string(m) + (refine ? " refined" : " linear"));
      expectHessianMatches(h, ref);
      double e = 0.0;
      ASSERT_TRUE(factor->error(c.values, &e).isOk());
      EXPECT_NEAR(e, ref.error, 1e-9 * std::max(1.0, ref.error));
      if (refine) {
        // At the refined point the landmark gradient vanishes, so ½f is the error.
        EXPECT_LT(ref.g_full.tail(3).norm(), 1e-6 * scaleOf(ref.g_full));
        EXPECT_NEAR(0.5 * h.f(), e, 1e-6 * std::max(1.0, e));
      } else {
        EXPECT_GT(ref.g_full.tail(3).norm(), 1e-6 * scaleOf(ref.g_full));
      }
    }
  }
}

TEST(SmartStereoFactor, RobustLossMatchesExplicitRobustFactors) {
  std::mt19937 rng(22);
  for (int m = 2; m <= 6; ++m) {
    Case c = makeCase(rng, m);
    c.scene.measured[0][2] += 4.0;  // an observation in the Huber tail
    SmartStereoParams params;
    params.robust = RobustLoss::huber(1.345);
    const auto factor = makeFactor(c.scene, params);
    HessianFactor h;
    ASSERT_TRUE(factor->linearizeHessian(c.values, &h).isOk());
    ASSERT_EQ(factor->state(), SmartStereoFactor::State::kValid);
    const NoiseModel noise =
        NoiseModel::isotropic(3, 1.0).value().withRobustLoss(RobustLoss::huber(1.345)).value();
    const DenseSchur ref = explicitSchur(c.scene, c.values, factor->point(), noise);
    SCOPED_TRACE("m = " + std::to_string(m));
    expectHessianMatches(h, ref);
    double e = 0.0;
    ASSERT_TRUE(factor->error(c.values, &e).isOk());
    EXPECT_NEAR(e, ref.error, 1e-9 * std::max(1.0, ref.error));
  }
}

TEST(SmartStereoFactor, JacobianModeGivesTheSameQuadraticAndStep) {
  std::mt19937 rng(23);
  for (int m = 2; m <= 10; ++m) {
    const Case c = makeCase(rng, m);
    const auto factor = makeFactor(c.scene);
    HessianFactor h;
    JacobianFactor j;
    ASSERT_TRUE(factor->linearizeHessian(c.values, &h).isOk());
    ASSERT_TRUE(factor->linearize(c.values, &j).isOk());
    const int stereo = m - (m >= 3 ? 1 : 0) - (m >= 6 ? 1 : 0);
    EXPECT_EQ(j.rows(), 3 * stereo + 2 * (m - stereo) - 3);
    const HessianFactor from_j(j);
    SCOPED_TRACE("m = " + std::to_string(m));
    const Eigen::MatrixXd& H = h.augmentedInformation();
    EXPECT_LT((from_j.augmentedInformation() - H).cwiseAbs().maxCoeff(), 1e-9 * scaleOf(H));

    // Gauss-Newton step with a weak prior on every pose (one landmark leaves the poses
    // under-determined): Hessian mode, Jacobian mode, and the explicit-landmark system.
    const int n = 6 * m;
    const double prior = 1e-2 * scaleOf(H);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    const Eigen::VectorXd step_h =
        (H.topLeftCorner(n, n) + prior * I).ldlt().solve(H.topRightCorner(n, 1));
    const Eigen::VectorXd step_j =
        (j.matrix().leftCols(n).transpose() * j.matrix().leftCols(n) + prior * I)
            .ldlt()
            .solve(j.matrix().leftCols(n).transpose() * j.b());
    const DenseSchur ref =
        explicitSchur(c.scene, c.values, factor->point(), NoiseModel::isotropic(3, 1.0).value());
    Eigen::MatrixXd H_full = ref.H_full;
    H_full.topLeftCorner(n, n) += prior * I;
    const Eigen::VectorXd step_full = H_full.ldlt().solve(ref.g_full).head(n);
    const double s = std::max(1e-12, step_full.cwiseAbs().maxCoeff());
    EXPECT_LT((step_h - step_full).cwiseAbs().maxCoeff(), 1e-8 * s);
    EXPECT_LT((step_j - step_full).cwiseAbs().maxCoeff(), 1e-8 * s);
  }
}

// E(x ⊞ δ) = error with the landmark re-optimized; its gradient at δ = 0 is -g (the
// landmark's own gradient is zero there), and the Gauss-Newton Hessian G is what the
// Jacobian of the stacked residual gives.
TEST(SmartStereoFactor, GradientIsTheNumericalGradientOfTheError) {
  std::mt19937 rng(24);
  for (int m : {2, 4, 7}) {
    const Case c = makeCase(rng, m);
    SmartStereoParams params;
    params.triangulation.retriangulation_threshold = 0.0;  // always re-triangulate
    params.triangulation.max_iterations = 50;
    const auto factor = makeFactor(c.scene, params);
    HessianFactor h;
    ASSERT_TRUE(factor->linearizeHessian(c.values, &h).isOk());
    const auto error_at = [&](const Eigen::VectorXd& delta) {
      Values v = c.values;
      for (int i = 0; i < m; ++i) EXPECT_TRUE(v.boxplusInPlace(X(i), delta.data() + 6 * i).isOk());
      double e = 0.0;
      EXPECT_TRUE(factor->error(v, &e).isOk());
      return Eigen::Matrix<double, 1, 1>(e);
    };
    const Eigen::MatrixXd grad = test::numericalJacobian<Eigen::Matrix<double, 1, 1>>(
        error_at, Eigen::VectorXd(Eigen::VectorXd::Zero(6 * m)), 1e-6);
    const Eigen::VectorXd g = h.augmentedInformation().topRightCorner(6 * m, 1);
    EXPECT_TRUE(test::jacobianNear(-g.transpose(), grad, 1e-5 * scaleOf(g))) << "m " << m;
  }
}

// First-estimate Jacobians (smart_stereo_factor.h): F and E at the poses' first estimates x̄
// and the point p triangulated at the current poses x, b = -r at (x, p), then the landmark
// eliminated. Checked against that model built from numerical derivatives of the stereo
// projection (so the analytic F_i, E_i at x̄ are checked too) and eliminated densely; the
// null-space (Jacobian) form must give the same quadratic.
DenseSchur numericalFejSchur(const test::Scene& s, const Values& x, const Values& x_bar,
                             const Eigen::Vector3d& p_w, double sigma) {
  const int m = static_cast<int>(s.measured.size());
  const int n = 6 * m;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * m, n + 3);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * m);
  for (int i = 0; i < m; ++i) {
    const StereoMeasurement& z = s.measured[i];
    const bool mono = std::isnan(z[1]);
    auto residual = [&](const Pose3& T, const Eigen::Vector3d& p) {
      StereoMeasurement zhat;
      EXPECT_TRUE(s.camera.project(T, p, &zhat));
      Eigen::Vector3d r = (zhat - z) / sigma;
      if (mono) r[1] = 0.0;
      return r;
    };
    const Pose3& T_bar = x_bar.exists(X(i)) ? x_bar.at<Pose3>(X(i)) : x.at<Pose3>(X(i));
    A.block(3 * i, 6 * i, 3, 6) = test::numericalJacobian<Eigen::Vector3d>(
        [&](const Pose3& T) { return residual(T, p_w); }, T_bar);
    A.block(3 * i, n, 3, 3) = test::numericalJacobian<Eigen::Vector3d>(
        [&](const Eigen::Vector3d& p) { return residual(T_bar, p); }, p_w);
    b.segment<3>(3 * i) = -residual(x.at<Pose3>(X(i)), p_w);
  }
  DenseSchur out;
  out.H_full = A.transpose() * A;
  out.g_full = A.transpose() * b;
  const Eigen::MatrixXd Hpp_inv = out.H_full.bottomRightCorner(3, 3).inverse();
  const Eigen::MatrixXd Hxp = out.H_full.topRightCorner(n, 3);
  out.G = out.H_full.topLeftCorner(n, n) - Hxp * Hpp_inv * Hxp.transpose();
  out.g = out.g_full.head(n) - Hxp * Hpp_inv * out.g_full.tail(3);
  out.f = b.squaredNorm() - out.g_full.tail(3).dot(Hpp_inv * out.g_full.tail(3));
  return out;
}

TEST(SmartStereoFactor, FirstEstimateJacobiansMatchTheNumericalModel) {
  std::mt19937 rng(27);
  for (int m : {2, 5, 8}) {
    const Case c = makeCase(rng, m);
    // First estimates for every other pose, a few centimetres and centiradians off.
    Values x_bar;
    for (int i = 0; i < m; i += 2) {
      ASSERT_TRUE(
          x_bar.insert(X(i), c.values.at<Pose3>(X(i)).boxplus(test::randomVector<6>(rng, 0.03)))
              .isOk());
    }
    SmartStereoParams params;
    params.pixel_sigma = 0.7;
    const auto factor = makeFactor(c.scene, params);
    HessianFactor h;
    ASSERT_TRUE(factor->linearizeHessianFej(c.values, x_bar, &h).isOk());
    ASSERT_EQ(factor->state(), SmartStereoFactor::State::kValid) << "m " << m;
    SCOPED_TRACE("m = " + std::to_string(m));
    const DenseSchur ref = numericalFejSchur(c.scene, c.values, x_bar, factor->point(), 0.7);
    expectHessianMatches(h, ref, 1e-7);
    // Not the plain linearization: the Jacobians moved.
    HessianFactor plain;
    ASSERT_TRUE(factor->linearizeHessian(c.values, &plain).isOk());
    const int n = h.cols();
    EXPECT_GT((plain.augmentedInformation().topLeftCorner(n, n) - ref.G).cwiseAbs().maxCoeff(),
              1e-4 * scaleOf(ref.G));
    // The null-space form of the same model: AᵀA = G, Aᵀb = g, bᵀb = f.
    SmartStereoParams jp = params;
    jp.linearization = SmartStereoParams::Linearization::kJacobian;
    const auto jfactor = makeFactor(c.scene, jp);
    JacobianFactor jf;
    ASSERT_TRUE(jfactor->linearizeFej(c.values, x_bar, &jf).isOk());
    const Eigen::MatrixXd Aj = jf.matrix().leftCols(n);
    EXPECT_LT((Aj.transpose() * Aj - ref.G).cwiseAbs().maxCoeff(), 1e-7 * scaleOf(ref.G));
    EXPECT_LT((Aj.transpose() * jf.b() - ref.g).cwiseAbs().maxCoeff(), 1e-7 * scaleOf(ref.g));
    EXPECT_NEAR(jf.b().squaredNorm(), ref.f, 1e-7 * std::max(1.0, ref.f));
  }
}

// Where the first estimates are the current values (or hold none of the poses), the FEJ
// linearizations are the plain ones, bit for bit, in all three forms.
TEST(SmartStereoFactor, FirstEstimateLinearizationIsPlainAtCoincidingPoints) {
  std::mt19937 rng(28);
  for (int m : {2, 6}) {
    const Case c = makeCase(rng, m);
    Values unrelated;
    ASSERT_TRUE(unrelated.insert(X(100), Pose3()).isOk());
    for (const Values* x_bar : {&c.values, static_cast<const Values*>(&unrelated)}) {
      const auto factor = makeFactor(c.scene);
      HessianFactor h, h_fej;
      ASSERT_TRUE(factor->linearizeHessian(c.values, &h).isOk());
      ASSERT_TRUE(factor->linearizeHessianFej(c.values, *x_bar, &h_fej).isOk());
      EXPECT_TRUE((h.augmentedInformation().array() == h_fej.augmentedInformation().array()).all());
      SchurFactor sf, sf_fej;
      ASSERT_TRUE(factor->linearizeSchur(c.values, &sf).isOk());
      ASSERT_TRUE(factor->linearizeSchurFej(c.values, *x_bar, &sf_fej).isOk());
      HessianFactor from_sf, from_sf_fej;
      sf.toHessian(&from_sf);
      sf_fej.toHessian(&from_sf_fej);
      EXPECT_TRUE(
          (from_sf.augmentedInformation().array() == from_sf_fej.augmentedInformation().array())
              .all());
      JacobianFactor j, j_fej;
      ASSERT_TRUE(factor->linearize(c.values, &j).isOk());
      ASSERT_TRUE(factor->linearizeFej(c.values, *x_bar, &j_fej).isOk());
      EXPECT_TRUE((j.matrix().array() == j_fej.matrix().array()).all());
    }
  }
}

TEST(SmartStereoFactor, LinearFormFollowsTheParameters) {
  std::mt19937 rng(25);
  const test::Scene s = test::makeScene(rng, 3);
  EXPECT_EQ(makeFactor(s)->linearForm(), NonlinearFactor::LinearForm::kHessian);
  SmartStereoParams params;
  params.linearization = SmartStereoParams::Linearization::kJacobian;
  EXPECT_EQ(makeFactor(s, params)->linearForm(), NonlinearFactor::LinearForm::kJacobian);
}

TEST(SmartStereoFactor, DuplicatePoseIsAnError) {
  std::mt19937 rng(26);
  const test::Scene s = test::makeScene(rng, 3);
  std::vector<StereoObservation> obs = test::observationsOf(s);
  obs.push_back({X(1), s.measured[0]});
  const auto bad = SmartStereoFactor::create(obs, s.camera);
  ASSERT_FALSE(bad.isOk());
  EXPECT_EQ(bad.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(bad.status().message().find("x1"), std::string::npos) << bad.status().message();

  const auto factor = makeFactor(s);
  const auto again = factor->withObservation({X(2), s.measured[2]});
  ASSERT_FALSE(again.isOk());
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  const auto more = factor->withObservation({X(7), s.measured[2]});
  ASSERT_TRUE(more.isOk());
  EXPECT_EQ(more.value()->numViews(), 4);
  EXPECT_EQ(more.value()->keys().back(), X(7));
}

// addObservation() extends the factor in place into exactly the factor withObservation()
// makes, and undoAddObservation() gives back exactly the factor it was, its cached
// triangulation included (what a failed smoother update relies on).
TEST(SmartStereoFactor, AddObservationInPlaceEqualsWithObservationAndUndoRestoresIt) {
  std::mt19937 rng(32);
  const test::Scene s = test::makeScene(rng, 6, 0.5);
  std::vector<StereoObservation> obs = test::observationsOf(s);
  const StereoObservation extra = obs.back();
  obs.pop_back();
  const Values a = test::poseValues(rng, s, 0.01);
  SmartStereoParams params;
  params.view_capacity = 8;
  auto in_place = SmartStereoFactor::create(obs, s.camera, params).value();
  const auto twin = SmartStereoFactor::create(obs, s.camera, params).value();
  HessianFactor h_in_place, h_twin, h_copy;
  ASSERT_TRUE(in_place->linearizeHessian(a, &h_in_place).isOk());
  ASSERT_TRUE(twin->linearizeHessian(a, &h_twin).isOk());
  ASSERT_EQ(in_place->state(), SmartStereoFactor::State::kValid);

  const auto copy = in_place->withObservation(extra).value();
  ASSERT_TRUE(in_place->addObservation(extra).isOk());
  EXPECT_EQ(in_place->keys(), copy->keys());
  EXPECT_EQ(in_place->numViews(), 6);
  ASSERT_TRUE(in_place->linearizeHessian(a, &h_in_place).isOk());
  ASSERT_TRUE(copy->linearizeHessian(a, &h_copy).isOk());
  EXPECT_EQ(h_in_place.augmentedInformation(), h_copy.augmentedInformation());
  EXPECT_EQ(in_place->point(), copy->point());
  // A second observation of the same pose is refused and changes nothing.
  EXPECT_EQ(in_place->addObservation(extra).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(in_place->numViews(), 6);

  in_place->undoAddObservation();
  EXPECT_EQ(in_place->keys(), twin->keys());
  EXPECT_EQ(in_place->point(), twin->point());
  EXPECT_EQ(in_place->state(), twin->state());
  // Poses moved by less than the re-triangulation threshold: both use their cached point,
  // which must be the one of before the extension.
  Values b = a;
  for (const StereoObservation& o : obs) {
    b.insertOrAssign(o.pose, a.at<Pose3>(o.pose).boxplus(test::randomVector<6>(rng, 1e-9)));
  }
  ASSERT_TRUE(in_place->linearizeHessian(b, &h_in_place).isOk());
  ASSERT_TRUE(twin->linearizeHessian(b, &h_twin).isOk());
  EXPECT_EQ(h_in_place.augmentedInformation(), h_twin.augmentedInformation());
  // Undo only takes back an extension once.
  in_place->undoAddObservation();
  EXPECT_EQ(in_place->numViews(), 5);
}

TEST(SmartStereoFactor, InvalidInputIsAnError) {
  std::mt19937 rng(27);
  const test::Scene s = test::makeScene(rng, 2);
  SmartStereoParams params;
  params.pixel_sigma = 0.0;
  EXPECT_EQ(SmartStereoFactor::create(test::observationsOf(s), s.camera, params).status().code(),
            StatusCode::kInvalidArgument);
  params = SmartStereoParams();
  params.robust = RobustLoss::huber(-1.0);
  EXPECT_EQ(SmartStereoFactor::create(test::observationsOf(s), s.camera, params).status().code(),
            StatusCode::kInvalidArgument);
  std::vector<StereoObservation> obs = test::observationsOf(s);
  obs[1].z[2] = kNaN;
  EXPECT_EQ(SmartStereoFactor::create(obs, s.camera).status().code(), StatusCode::kInvalidArgument);
}

TEST(SmartStereoFactor, MissingPoseIsAStatusNamingTheKey) {
  std::mt19937 rng(28);
  const test::Scene s = test::makeScene(rng, 3);
  const auto factor = makeFactor(s);
  Values v = test::poseValues(rng, s, 0.0);
  v.erase(X(2));
  double e = 0.0;
  const Status st = factor->error(v, &e);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("x2"), std::string::npos) << st.message();
  HessianFactor h;
  EXPECT_EQ(factor->linearizeHessian(v, &h).code(), StatusCode::kNotFound);
}

void expectDegenerate(const SmartStereoFactor& factor, const Values& values,
                      SmartStereoFactor::State expected) {
  double e = 1.0;
  ASSERT_TRUE(factor.error(values, &e).isOk());
  EXPECT_EQ(factor.state(), expected) << toString(factor.state());
  EXPECT_EQ(e, 0.0);
  HessianFactor h;
  JacobianFactor j;
  ASSERT_TRUE(factor.linearizeHessian(values, &h).isOk());
  ASSERT_TRUE(factor.linearize(values, &j).isOk());
  EXPECT_EQ(j.rows(), 0);
  if (factor.params().degeneracy == SmartStereoParams::Degeneracy::kZeroFactor) {
    EXPECT_EQ(h.keys(), factor.keys());
    EXPECT_EQ(j.keys(), factor.keys());
    EXPECT_TRUE(h.augmentedInformation().isZero(0.0));
  } else {
    EXPECT_EQ(h.numKeys(), 0);
    EXPECT_EQ(j.numKeys(), 0);
    EXPECT_EQ(h.f(), 0.0);
  }
  EXPECT_FALSE(factor.freeze(values).isOk());
  EXPECT_EQ(factor.freeze(values).status().code(), StatusCode::kFailedPrecondition);
}

TEST(SmartStereoFactor, DegeneracyModes) {
  using State = SmartStereoFactor::State;
  for (auto mode : {SmartStereoParams::Degeneracy::kZeroFactor,
                    SmartStereoParams::Degeneracy::kNoInformation}) {
    SCOPED_TRACE(mode == SmartStereoParams::Degeneracy::kZeroFactor ? "zero" : "no information");
    SmartStereoParams params;
    params.degeneracy = mode;
    std::mt19937 rng(29);
    // One mono view.
    {
      const test::Scene s = test::makeScene(rng, 1, 0.0, {0});
      expectDegenerate(*makeFactor(s, params), test::poseValues(rng, s, 0.0), State::kDegenerate);
    }
    // No observations at all: refused with a status (never a factor without keys).
    {
      const auto f = SmartStereoFactor::create({}, test::sceneCamera(), params);
      ASSERT_FALSE(f.isOk());
      EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
    }
    // One stereo view: triangulated, but no information on the pose (3 equations, 3 unknowns).
    {
      const test::Scene s = test::makeScene(rng, 1);
      const auto f = makeFactor(s, params);
      const Values v = test::poseValues(rng, s, 0.0);
      HessianFactor h;
      JacobianFactor j;
      ASSERT_TRUE(f->linearizeHessian(v, &h).isOk());
      ASSERT_TRUE(f->linearize(v, &j).isOk());
      EXPECT_EQ(f->state(), State::kValid);
      EXPECT_EQ(j.rows(), 0);
      EXPECT_LT(h.augmentedInformation().cwiseAbs().maxCoeff(), 1e-6);
    }
    // Far point, outlier.
    {
      const test::Scene s = test::makeScene(rng, 3);
      SmartStereoParams far = params;
      far.triangulation.landmark_distance_threshold = 2.0;
      expectDegenerate(*makeFactor(s, far), test::poseValues(rng, s, 0.0), State::kFarPoint);
      test::Scene o = s;
      o.measured[1][0] += 30.0;
      SmartStereoParams outlier = params;
      outlier.triangulation.outlier_threshold = 5.0;
      expectDegenerate(*makeFactor(o, outlier), test::poseValues(rng, o, 0.0), State::kOutlier);
    }
    // The cached point ends up behind a camera that turned around (moved less than the
    // retriangulation threshold would allow only with a huge threshold).
    {
      const test::Scene s = test::makeScene(rng, 3);
      SmartStereoParams lazy = params;
      lazy.triangulation.retriangulation_threshold = 100.0;
      const auto f = makeFactor(s, lazy);
      Values v = test::poseValues(rng, s, 0.0);
      double e = 0.0;
      ASSERT_TRUE(f->error(v, &e).isOk());
      ASSERT_EQ(f->state(), State::kValid);
      const Pose3 turned = v.at<Pose3>(X(0)) * Pose3(Rot3::exp(Eigen::Vector3d(0.0, 0.0, 3.14159)),
                                                     Eigen::Vector3d::Zero());
      ASSERT_TRUE(v.update(X(0), turned).isOk());
      expectDegenerate(*f, v, State::kBehindCamera);
    }
  }
}

TEST(SmartStereoFactor, RetriangulatesOnlyWhenPosesMoveBeyondTheThreshold) {
  std::mt19937 rng(30);
  const test::Scene s = test::makeScene(rng, 4, 0.5);
  SmartStereoParams params;
  params.triangulation.retriangulation_threshold = 1e-3;
  const auto factor = makeFactor(s, params);
  Values v = test::poseValues(rng, s, 0.0);
  ASSERT_EQ(factor->triangulate(v).value(), SmartStereoFactor::State::kValid);
  const Eigen::Vector3d p0 = factor->point();
  // A move below the threshold keeps the point...
  Eigen::Matrix<double, 6, 1> small;
  small << 0, 0, 0, 2e-4, 0, 0;
  EXPECT_TRUE(v.boxplusInPlace(X(1), small.data()).isOk());
  ASSERT_TRUE(factor->triangulate(v).isOk());
  EXPECT_EQ(factor->point(), p0);
  // ...one above it re-triangulates.
  Eigen::Matrix<double, 6, 1> large;
  large << 0, 0, 0, 0.05, 0, 0;
  EXPECT_TRUE(v.boxplusInPlace(X(1), large.data()).isOk());
  ASSERT_TRUE(factor->triangulate(v).isOk());
  EXPECT_GT((factor->point() - p0).norm(), 1e-6);
}

TEST(SmartStereoFactor, StateNames) {
  EXPECT_STREQ(toString(SmartStereoFactor::State::kValid), "valid");
  EXPECT_STREQ(toString(SmartStereoFactor::State::kBehindCamera), "behind camera");
}

// The pool behind create() (SmartStereoFactor::recycle) keeps storage, never state: a factor
// used to the full (other camera, noise, robust loss, linearization mode, view capacity;
// triangulated, relinearized, extended in place) and recycled comes back from create() as
// what a new factor of the new arguments is: the same keys, views, state, parameters and
// bit for bit the same triangulation, error and linearization, and nothing to undo.
TEST(SmartStereoFactor, RecycledFactorIsANewFactor) {
  std::mt19937 rng(53);
  const test::Scene used = test::makeScene(rng, 9, 0.5, {1});
  const test::Scene s = test::makeScene(rng, 4, 0.5, {2});
  SmartStereoParams used_params;
  used_params.pixel_sigma = 2.5;
  used_params.robust = RobustLoss::huber(1.2);
  used_params.linearization = SmartStereoParams::Linearization::kJacobian;
  used_params.view_capacity = 12;
  const std::vector<StereoObservation> used_obs = test::observationsOf(used);
  auto old = SmartStereoFactor::create({used_obs.begin(), used_obs.end() - 1},
                                       StereoCamera(StereoCalibration::create(400, 410, 0, 300,
                                                                              200, 0.2)
                                                        .value()),
                                       used_params)
                 .value();
  const Values used_values = test::poseValues(rng, used, 0.01);
  JacobianFactor j;
  ASSERT_TRUE(old->linearize(used_values, &j).isOk());
  ASSERT_TRUE(old->addObservation(used_obs.back()).isOk());  // something to undo
  ASSERT_TRUE(old->triangulate(used_values).isOk());
  const SmartStereoFactor* address = old.get();
  while (SmartStereoFactor::pooledFactors() > 0) {  // an empty pool: `old` comes back next
    ASSERT_TRUE(SmartStereoFactor::create(test::observationsOf(s), s.camera).isOk());
  }
  SmartStereoFactor::recycle(std::move(old));
  ASSERT_EQ(SmartStereoFactor::pooledFactors(), 1);

  const std::vector<StereoObservation> obs = test::observationsOf(s);
  SmartStereoParams params;
  params.view_capacity = 5;
  auto reused = SmartStereoFactor::create(obs, s.camera, params).value();
  EXPECT_EQ(reused.get(), address);  // from the pool
  EXPECT_EQ(SmartStereoFactor::pooledFactors(), 0);
  auto fresh = SmartStereoFactor::create(obs, s.camera, params).value();  // pool empty: new
  EXPECT_NE(fresh.get(), address);

  reused->undoAddObservation();  // nothing to undo: no change
  EXPECT_EQ(reused->keys(), fresh->keys());
  EXPECT_EQ(reused->numViews(), 4);
  EXPECT_EQ(reused->state(), SmartStereoFactor::State::kUntriangulated);
  EXPECT_EQ(reused->point(), fresh->point());
  EXPECT_EQ(reused->residualDim(), fresh->residualDim());
  EXPECT_TRUE(reused->noiseModel().sqrtInformation() == fresh->noiseModel().sqrtInformation());
  EXPECT_EQ(reused->noiseModel().robustLoss().kind, RobustLoss::Kind::kNone);
  EXPECT_EQ(reused->linearForm(), NonlinearFactor::LinearForm::kHessian);
  EXPECT_EQ(reused->camera().calibration().fx, s.camera.calibration().fx);
  EXPECT_EQ(reused->params().pixel_sigma, params.pixel_sigma);
  EXPECT_TRUE(reused->construction().isOk());
  for (std::size_t i = 0; i < obs.size(); ++i) {
    EXPECT_EQ(reused->observations()[i].pose, obs[i].pose);
  }

  const Values values = test::poseValues(rng, s, 0.01);
  ASSERT_EQ(reused->triangulate(values).value(), fresh->triangulate(values).value());
  EXPECT_EQ(reused->point(), fresh->point());
  double er = 0.0, ef = 0.0;
  ASSERT_TRUE(reused->error(values, &er).isOk());
  ASSERT_TRUE(fresh->error(values, &ef).isOk());
  EXPECT_EQ(er, ef);
  HessianFactor hr, hf;
  ASSERT_TRUE(reused->linearizeHessian(values, &hr).isOk());
  ASSERT_TRUE(fresh->linearizeHessian(values, &hf).isOk());
  EXPECT_EQ(hr.keys(), hf.keys());
  EXPECT_TRUE(hr.augmentedInformation() == hf.augmentedInformation());
  // Extended in place as a new factor is, and taken back.
  const StereoObservation more{X(9), obs.back().z};
  ASSERT_TRUE(reused->addObservation(more).isOk());
  ASSERT_TRUE(fresh->addObservation(more).isOk());
  EXPECT_EQ(reused->keys(), fresh->keys());
  reused->undoAddObservation();
  fresh->undoAddObservation();
  EXPECT_EQ(reused->keys(), fresh->keys());
  EXPECT_EQ(reused->state(), fresh->state());
}

// recycle() destroys what it does not pool: other factors, and smart factors beyond its
// capacity.
TEST(SmartStereoFactor, PoolHoldsOnlySmartFactorsUpToItsCapacity) {
  std::mt19937 rng(59);
  const test::Scene s = test::makeScene(rng, 3);
  const int before = SmartStereoFactor::pooledFactors();
  SmartStereoFactor::recycle(
      std::make_unique<StereoProjectionFactor>(X(0), Key('l', 0), s.measured[0], s.camera,
                                               NoiseModel::isotropic(3, 1.0).value()));
  EXPECT_EQ(SmartStereoFactor::pooledFactors(), before);
  std::vector<std::unique_ptr<SmartStereoFactor>> factors;
  for (int i = 0; i < SmartStereoFactor::kPoolCapacity + 3; ++i) {
    factors.push_back(SmartStereoFactor::create(test::observationsOf(s), s.camera).value());
  }
  for (auto& f : factors) SmartStereoFactor::recycle(std::move(f));
  EXPECT_EQ(SmartStereoFactor::pooledFactors(), SmartStereoFactor::kPoolCapacity);
}

}  // namespace
}  // namespace canopy
