// LinearizedFactor: the first-order model about its linearization point, in Jacobian and
// Hessian form, against the linear factor it was made from.
#include "core/graph/linearized_factor.h"

#include <gtest/gtest.h>

#include <random>

#include "core/manifold/pose3.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::randomMatrix;
using test::randomVectorX;

const Key a('a', 0), p('p', 1);

Values point(std::mt19937& rng) {
  Values v;
  EXPECT_TRUE(v.insert(a, randomVectorX(rng, 3)).isOk());
  EXPECT_TRUE(v.insert(p, Pose3::exp(test::randomVector<6>(rng, 0.5))).isOk());
  return v;
}

JacobianFactor randomJacobian(std::mt19937& rng, int rows) {
  JacobianFactor jf;
  jf.reset({a, p}, {3, 6}, rows);
  jf.matrix() = randomMatrix(rng, rows, 10);
  return jf;
}

// x0 moved by (δa, δp) on the right: x ⊟ x0 = δ exactly for both types.
Values moved(const Values& x0, const Eigen::VectorXd& d) {
  Values x = x0;
  EXPECT_TRUE(x.boxplusInPlace(a, d.data()).isOk());
  EXPECT_TRUE(x.boxplusInPlace(p, d.data() + 3).isOk());
  return x;
}

TEST(LinearizedFactor, JacobianFormIsTheFirstOrderModel) {
  std::mt19937 rng(3);
  const Values x0 = point(rng);
  const JacobianFactor jf = randomJacobian(rng, 8);
  auto f = LinearizedFactor::fromJacobian(jf, x0);
  ASSERT_TRUE(f.isOk()) << f.status().toString();
  EXPECT_FALSE((*f)->isHessian());
  EXPECT_EQ((*f)->linearForm(), NonlinearFactor::LinearForm::kJacobian);
  const Eigen::VectorXd d = randomVectorX(rng, 9, 0.3);
  const Values x = moved(x0, d);
  const Eigen::MatrixXd A = jf.matrix().leftCols(9);
  const Eigen::VectorXd b = jf.matrix().col(9);
  double e = 0.0;
  ASSERT_TRUE((*f)->error(x, &e).isOk());
  EXPECT_NEAR(e, 0.5 * (A * d - b).squaredNorm(), 1e-10);
  JacobianFactor lin;
  ASSERT_TRUE((*f)->linearize(x, &lin).isOk());
  EXPECT_LT((lin.matrix().leftCols(9) - A).norm(), 1e-14);
  EXPECT_LT((lin.b() - (b - A * d)).norm(), 1e-10);
  EXPECT_NEAR(0.5 * lin.b().squaredNorm(), e, 1e-10);
  // Its Hessian linearization is the same quadratic.
  HessianFactor h;
  ASSERT_TRUE((*f)->linearizeHessian(x, &h).isOk());
  EXPECT_LT((h.augmentedInformation().topLeftCorner(9, 9) - A.transpose() * A).norm(), 1e-10);
}

TEST(LinearizedFactor, HessianFormIsTheFirstOrderModelAlsoWhenRankDeficient) {
  std::mt19937 rng(5);
  const Values x0 = point(rng);
  for (int rows : {12, 4}) {  // full rank, then rank 4 of 9
    const JacobianFactor jf = randomJacobian(rng, rows);
    auto f = LinearizedFactor::fromHessian(HessianFactor(jf), x0);
    ASSERT_TRUE(f.isOk());
    EXPECT_EQ((*f)->linearForm(), NonlinearFactor::LinearForm::kHessian);
    const Eigen::VectorXd d = randomVectorX(rng, 9, 0.3);
    const Values x = moved(x0, d);
    const Eigen::MatrixXd A = jf.matrix().leftCols(9);
    const Eigen::VectorXd b = jf.matrix().col(9);
    double e = 0.0;
    ASSERT_TRUE((*f)->error(x, &e).isOk());
    EXPECT_NEAR(e, 0.5 * (A * d - b).squaredNorm(), 1e-9);
    HessianFactor h;
    ASSERT_TRUE((*f)->linearizeHessian(x, &h).isOk());
    const HessianFactor expected([&] {
      JacobianFactor shifted = jf;
      shifted.b() = b - A * d;
      return shifted;
    }());
    EXPECT_LT((h.augmentedInformation() - expected.augmentedInformation()).norm(), 1e-9);
    // Rows from the Hessian: the same G, gradient and constant, one row per rank of [A b].
    JacobianFactor rowsOut;
    ASSERT_TRUE((*f)->linearize(x, &rowsOut).isOk());
    EXPECT_EQ(rowsOut.rows(), std::min(rows, 10));
    EXPECT_NEAR(0.5 * rowsOut.b().squaredNorm(), e, 1e-9);
    const Eigen::MatrixXd Ar = rowsOut.matrix().leftCols(9);
    EXPECT_LT((Ar.transpose() * Ar - A.transpose() * A).norm(), 1e-9);
    EXPECT_LT((Ar.transpose() * rowsOut.b() - A.transpose() * (b - A * d)).norm(), 1e-9);
  }
}

// assign() re-fills a factor in place (Isam2's spare marginal factors): afterwards it is the
// factor fromJacobian / fromHessian makes, bit for bit in what it evaluates, whatever it held
// before (another form, other keys); a bad input leaves it as it was.
TEST(LinearizedFactor, AssignIsTheNewFactor) {
  std::mt19937 rng(13);
  const Values x0 = point(rng);
  Values other = x0;
  const Key c('c', 2);
  ASSERT_TRUE(other.insert(c, Eigen::Vector3d(0.1, 0.2, 0.3)).isOk());
  JacobianFactor jc;
  jc.reset({c}, {3}, 3);
  jc.matrix() = randomMatrix(rng, 3, 4);
  auto f = LinearizedFactor::fromJacobian(jc, other);
  ASSERT_TRUE(f.isOk());
  const Values x = moved(x0, randomVectorX(rng, 9, 0.3));
  auto expectSame = [&](const LinearizedFactor& fresh, const LinearizedFactor& filled) {
    EXPECT_EQ(filled.keys(), fresh.keys());
    EXPECT_EQ(filled.isHessian(), fresh.isHessian());
    EXPECT_EQ(filled.noiseModel().dim(), fresh.noiseModel().dim());
    EXPECT_EQ(filled.linearizationPoint().size(), fresh.linearizationPoint().size());
    double e0 = 0.0, e1 = 0.0;
    ASSERT_TRUE(fresh.error(x, &e0).isOk());
    ASSERT_TRUE(filled.error(x, &e1).isOk());
    EXPECT_EQ(e1, e0);
    HessianFactor h0, h1;
    ASSERT_TRUE(fresh.linearizeHessian(x, &h0).isOk());
    ASSERT_TRUE(filled.linearizeHessian(x, &h1).isOk());
    EXPECT_EQ(h1.keys(), h0.keys());
    EXPECT_EQ(Eigen::MatrixXd(h1.augmentedInformation()),
              Eigen::MatrixXd(h0.augmentedInformation()));
    JacobianFactor j0, j1;
    ASSERT_TRUE(fresh.linearize(x, &j0).isOk());
    ASSERT_TRUE(filled.linearize(x, &j1).isOk());
    EXPECT_EQ(j1.matrix(), j0.matrix());
  };
  // Hessian into the Jacobian factor on c, then a larger Jacobian, then a Hessian again.
  const HessianFactor h(randomJacobian(rng, 12));
  ASSERT_TRUE((*f)->assign(h, x0).isOk());
  expectSame(*LinearizedFactor::fromHessian(h, x0).value(), **f);
  const JacobianFactor j = randomJacobian(rng, 8);
  ASSERT_TRUE((*f)->assign(j, x0).isOk());
  expectSame(*LinearizedFactor::fromJacobian(j, x0).value(), **f);
  const HessianFactor h2(randomJacobian(rng, 4));
  ASSERT_TRUE((*f)->assign(h2, x0).isOk());
  expectSame(*LinearizedFactor::fromHessian(h2, x0).value(), **f);
  // Refused: a key without a point, a non-finite factor. Nothing changes.
  Values missing = x0;
  missing.erase(p);
  EXPECT_EQ((*f)->assign(h, missing).code(), StatusCode::kInvalidArgument);
  JacobianFactor nan = randomJacobian(rng, 3);
  nan.matrix()(1, 1) = std::nan("");
  EXPECT_EQ((*f)->assign(nan, x0).code(), StatusCode::kInvalidArgument);
  expectSame(*LinearizedFactor::fromHessian(h2, x0).value(), **f);
}

TEST(LinearizedFactor, BadInputIsAStatus) {
  std::mt19937 rng(9);
  const Values x0 = point(rng);
  Values missing = x0;
  missing.erase(p);
  const Status s1 = LinearizedFactor::fromJacobian(randomJacobian(rng, 3), missing).status();
  EXPECT_EQ(s1.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s1.message().find("p1"), std::string::npos) << s1.message();
  Values wrong_dim = x0;
  wrong_dim.erase(a);
  ASSERT_TRUE(wrong_dim.insert(a, Eigen::VectorXd::Zero(2).eval()).isOk());
  EXPECT_EQ(LinearizedFactor::fromJacobian(randomJacobian(rng, 3), wrong_dim).status().code(),
            StatusCode::kInvalidArgument);
  JacobianFactor nan = randomJacobian(rng, 3);
  nan.matrix()(0, 0) = std::nan("");
  EXPECT_EQ(LinearizedFactor::fromJacobian(nan, x0).status().code(), StatusCode::kInvalidArgument);
  auto f = LinearizedFactor::fromJacobian(randomJacobian(rng, 3), x0);
  ASSERT_TRUE(f.isOk());
  double e;
  EXPECT_EQ((*f)->error(missing, &e).code(), StatusCode::kNotFound);
  Values wrong_type = x0;
  wrong_type.erase(p);
  ASSERT_TRUE(wrong_type.insert(p, Eigen::Vector3d::Zero().eval()).isOk());
  EXPECT_EQ((*f)->error(wrong_type, &e).code(), StatusCode::kWrongType);
  // Only the factor's keys are kept from the linearization point.
  Values extra = x0;
  ASSERT_TRUE(extra.insert(Key('z', 0), Eigen::Vector3d::Zero().eval()).isOk());
  auto g = LinearizedFactor::fromJacobian(randomJacobian(rng, 3), extra);
  ASSERT_TRUE(g.isOk());
  EXPECT_EQ((*g)->linearizationPoint().size(), 2u);
}

}  // namespace
}  // namespace canopy
