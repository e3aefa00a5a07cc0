// Linear factors: JacobianFactor (½‖A·δ - b‖²), HessianFactor (½(δᵀGδ - 2gᵀδ + f)) from a
// JacobianFactor and from explicit blocks, and VectorValues.
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/common/check.h"
#include "core/linear/hessian_factor.h"
#include "core/linear/jacobian_factor.h"
#include "core/linear/vector_values.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianNear;

// A random Jacobian factor on keys of the given dimensions.
JacobianFactor randomJacobianFactor(std::mt19937& rng, const std::vector<Key>& keys,
                                    const std::vector<int>& dims, int rows) {
  JacobianFactor jf;
  jf.reset(keys, dims, rows);
  jf.matrix() = test::randomMatrix(rng, rows, static_cast<int>(jf.matrix().cols()), 2.0);
  return jf;
}

VectorValues randomDelta(std::mt19937& rng, const std::vector<Key>& keys, const std::vector<int>& dims) {
  VectorValues delta;
  for (std::size_t i = 0; i < keys.size(); ++i) delta.insertOrAssign(keys[i], test::randomVectorX(rng, dims[i]));
  return delta;
}

// The stacked δ over `keys` (zero for keys missing from `delta`).
Eigen::VectorXd stacked(const VectorValues& delta, const std::vector<Key>& keys, const std::vector<int>& dims) {
  int n = 0;
  for (int d : dims) n += d;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  int offset = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (const Eigen::VectorXd* d = delta.find(keys[i])) x.segment(offset, dims[i]) = *d;
    offset += dims[i];
  }
  return x;
}

// ---- VectorValues -----------------------------------------------------------------------

TEST(VectorValues, InsertFindExists) {
  VectorValues vv;
  EXPECT_EQ(vv.size(), 0u);
  EXPECT_EQ(vv.find(X(0)), nullptr);
  vv.insertOrAssign(X(0), Eigen::Vector3d(1, 2, 3));
  vv.insertOrAssign(V(1), Eigen::VectorXd::Ones(5));
  EXPECT_EQ(vv.size(), 2u);
  EXPECT_TRUE(vv.exists(X(0)));
  EXPECT_FALSE(vv.exists(X(1)));
  ASSERT_NE(vv.find(X(0)), nullptr);
  EXPECT_EQ(*vv.find(X(0)), Eigen::VectorXd(Eigen::Vector3d(1, 2, 3)));
  vv.insertOrAssign(X(0), Eigen::Vector2d(7, 8));  // replaces, size may change
  EXPECT_EQ(vv.size(), 2u);
  EXPECT_EQ(*vv.find(X(0)), Eigen::VectorXd(Eigen::Vector2d(7, 8)));
  int count = 0;
  for (const auto& kv : vv) {
    EXPECT_TRUE(kv.first == X(0) || kv.first == V(1));
    ++count;
  }
  EXPECT_EQ(count, 2);
}

// ---- JacobianFactor ---------------------------------------------------------------------

TEST(JacobianFactor, ShapeAndBlocks) {
  JacobianFactor jf;
  EXPECT_EQ(jf.numKeys(), 0);
  EXPECT_EQ(jf.cols(), 0);
  jf.reset({X(1), V(1), B(1)}, {6, 3, 6}, 15);
  EXPECT_EQ(jf.numKeys(), 3);
  EXPECT_EQ(jf.keys(), (std::vector<Key>{X(1), V(1), B(1)}));
  EXPECT_EQ(jf.key(1), V(1));
  EXPECT_EQ(jf.rows(), 15);
  EXPECT_EQ(jf.cols(), 15);
  EXPECT_EQ(jf.dim(0), 6);
  EXPECT_EQ(jf.dim(1), 3);
  EXPECT_EQ(jf.dim(2), 6);
  EXPECT_EQ(jf.offset(0), 0);
  EXPECT_EQ(jf.offset(1), 6);
  EXPECT_EQ(jf.offset(2), 9);
  EXPECT_EQ(jf.matrix().rows(), 15);
  EXPECT_EQ(jf.matrix().cols(), 16);
  // Blocks are views into [A₁ A₂ A₃ | b].
  jf.matrix().setZero();
  jf.A(1).setConstant(2.0);
  jf.b().setConstant(-1.0);
  EXPECT_TRUE(jf.matrix().middleCols(6, 3).isConstant(2.0));
  EXPECT_TRUE(jf.matrix().col(15).isConstant(-1.0));
  EXPECT_TRUE(jf.matrix().leftCols(6).isZero(0.0));
  EXPECT_EQ(jf.A(2).rows(), 15);
  EXPECT_EQ(jf.A(2).cols(), 6);
  const JacobianFactor& cjf = jf;
  EXPECT_EQ(cjf.A(1)(0, 0), 2.0);
  EXPECT_EQ(cjf.b()(3), -1.0);
}

TEST(JacobianFactor, ResetReusesStorageWhenShapeUnchanged) {
  JacobianFactor jf;
  jf.reset({X(1), X(2)}, {6, 6}, 6);
  const double* data = jf.matrix().data();
  jf.reset({X(3), X(4)}, {6, 6}, 6);
  EXPECT_EQ(jf.matrix().data(), data);
  EXPECT_EQ(jf.keys(), (std::vector<Key>{X(3), X(4)}));
  // A new shape is taken.
  jf.reset({X(1)}, {3}, 2);
  EXPECT_EQ(jf.rows(), 2);
  EXPECT_EQ(jf.cols(), 3);
  EXPECT_EQ(jf.matrix().cols(), 4);
}

TEST(JacobianFactor, ErrorIsHalfSquaredResidual) {
  std::mt19937 rng(7);
  const std::vector<Key> keys = {X(0), V(0), L(5)};
  const std::vector<int> dims = {6, 3, 3};
  for (int trial = 0; trial < 10; ++trial) {
    const JacobianFactor jf = randomJacobianFactor(rng, keys, dims, 9);
    const VectorValues delta = randomDelta(rng, keys, dims);
    const Eigen::VectorXd x = stacked(delta, keys, dims);
    const Eigen::MatrixXd A = jf.matrix().leftCols(jf.cols());
    const double expected = 0.5 * (A * x - jf.b()).squaredNorm();
    EXPECT_NEAR(jf.error(delta), expected, 1e-12 * expected);
    // No delta at all: ½‖b‖².
    EXPECT_NEAR(jf.error(VectorValues()), 0.5 * jf.b().squaredNorm(), 1e-12 * jf.b().squaredNorm());
    // A key missing from delta counts as zero; extra keys are ignored.
    VectorValues partial;
    partial.insertOrAssign(V(0), *delta.find(V(0)));
    partial.insertOrAssign(X(99), Eigen::VectorXd::Ones(4));
    const Eigen::VectorXd xp = stacked(partial, keys, dims);
    EXPECT_NEAR(jf.error(partial), 0.5 * (A * xp - jf.b()).squaredNorm(), 1e-12 * expected + 1e-12);
  }
}

TEST(JacobianFactor, DeltaOfWrongSizeFiresCheck) {
  CheckFailureHandler previous =
      setCheckFailureHandler([](const std::string& m) { throw std::runtime_error(m); });
  std::mt19937 rng(7);
  const JacobianFactor jf = randomJacobianFactor(rng, {X(0)}, {6}, 6);
  VectorValues delta;
  delta.insertOrAssign(X(0), Eigen::VectorXd::Zero(3));
  EXPECT_THROW((void)jf.error(delta), std::runtime_error);
  JacobianFactor bad;
  EXPECT_THROW(bad.reset({X(0), X(1)}, {6}, 6), std::runtime_error);
  setCheckFailureHandler(previous);
}

// ---- HessianFactor ----------------------------------------------------------------------

TEST(HessianFactor, FromJacobianFactorIsNormalEquations) {
  std::mt19937 rng(7);
  const std::vector<Key> keys = {X(0), V(0), B(0)};
  const std::vector<int> dims = {6, 3, 6};
  for (int rows : {4, 15, 30}) {  // rank-deficient, square, tall
    const JacobianFactor jf = randomJacobianFactor(rng, keys, dims, rows);
    const HessianFactor hf(jf);
    EXPECT_EQ(hf.keys(), keys);
    EXPECT_EQ(hf.numKeys(), 3);
    EXPECT_EQ(hf.cols(), 15);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(hf.dim(i), dims[i]);
      EXPECT_EQ(hf.offset(i), jf.offset(i));
      EXPECT_EQ(hf.key(i), keys[i]);
    }
    const double scale = jf.matrix().squaredNorm();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_TRUE(jacobianNear(hf.G(i, j), jf.A(i).transpose() * jf.A(j), 1e-14 * scale))
            << "G(" << i << ", " << j << ")";
      }
      EXPECT_TRUE(jacobianNear(hf.g(i), jf.A(i).transpose() * jf.b(), 1e-14 * scale)) << "g(" << i << ")";
    }
    EXPECT_NEAR(hf.f(), jf.b().squaredNorm(), 1e-14 * scale);
    // The augmented matrix is [A b]ᵀ[A b], symmetric in full (both triangles filled).
    const Eigen::MatrixXd& aug = hf.augmentedInformation();
    ASSERT_EQ(aug.rows(), 16);
    ASSERT_EQ(aug.cols(), 16);
    EXPECT_TRUE(jacobianNear(aug, jf.matrix().transpose() * jf.matrix(), 1e-14 * scale));
    EXPECT_TRUE(jacobianNear(aug, aug.transpose(), 0.0));
  }
}

TEST(HessianFactor, SameErrorAsJacobianFactor) {
  std::mt19937 rng(7);
  const std::vector<Key> keys = {X(0), L(1)};
  const std::vector<int> dims = {6, 3};
  for (int trial = 0; trial < 20; ++trial) {
    const JacobianFactor jf = randomJacobianFactor(rng, keys, dims, 12);
    const HessianFactor hf(jf);
    const VectorValues delta = randomDelta(rng, keys, dims);
    const double e = jf.error(delta);
    EXPECT_NEAR(hf.error(delta), e, 1e-11 * std::max(1.0, e));
    EXPECT_NEAR(hf.error(VectorValues()), jf.error(VectorValues()), 1e-11 * std::max(1.0, e));
    VectorValues partial;
    partial.insertOrAssign(L(1), *delta.find(L(1)));
    EXPECT_NEAR(hf.error(partial), jf.error(partial), 1e-11 * std::max(1.0, e));
  }
  // At the least-squares solution both give the minimum, ½(f - gᵀG⁻¹g).
  const JacobianFactor jf = randomJacobianFactor(rng, keys, dims, 12);
  const HessianFactor hf(jf);
  const Eigen::MatrixXd A = jf.matrix().leftCols(9);
  const Eigen::VectorXd x = (A.transpose() * A).ldlt().solve(A.transpose() * jf.b());
  VectorValues opt;
  opt.insertOrAssign(X(0), x.head(6));
  opt.insertOrAssign(L(1), x.tail(3));
  const Eigen::VectorXd g = A.transpose() * jf.b();
  const double minimum = 0.5 * (hf.f() - g.dot(x));
  EXPECT_NEAR(jf.error(opt), minimum, 1e-10);
  EXPECT_NEAR(hf.error(opt), minimum, 1e-10);
}

TEST(HessianFactor, ExplicitConstructor) {
  std::mt19937 rng(7);
  const std::vector<Key> keys = {X(2), V(2)};
  const std::vector<int> dims = {6, 3};
  const Eigen::MatrixXd G = test::randomSpd(rng, 9, 0.5, 3.0);
  const Eigen::VectorXd g = test::randomVectorX(rng, 9);
  const double f = 4.5;
  const HessianFactor hf(keys, dims, G, g, f);
  EXPECT_EQ(hf.keys(), keys);
  EXPECT_EQ(hf.cols(), 9);
  EXPECT_EQ(hf.offset(1), 6);
  EXPECT_TRUE(jacobianNear(hf.G(0, 0), G.topLeftCorner(6, 6), 0.0));
  EXPECT_TRUE(jacobianNear(hf.G(0, 1), G.topRightCorner(6, 3), 0.0));
  EXPECT_TRUE(jacobianNear(hf.G(1, 0), G.bottomLeftCorner(3, 6), 0.0));
  EXPECT_TRUE(jacobianNear(hf.G(1, 1), G.bottomRightCorner(3, 3), 0.0));
  EXPECT_TRUE(jacobianNear(hf.g(0), g.head(6), 0.0));
  EXPECT_TRUE(jacobianNear(hf.g(1), g.tail(3), 0.0));
  EXPECT_EQ(hf.f(), f);
  const Eigen::MatrixXd& aug = hf.augmentedInformation();
  EXPECT_TRUE(jacobianNear(aug.topLeftCorner(9, 9), G, 0.0));
  EXPECT_TRUE(jacobianNear(aug.topRightCorner(9, 1), g, 0.0));
  EXPECT_TRUE(jacobianNear(aug.bottomLeftCorner(1, 9), g.transpose(), 0.0));
  EXPECT_EQ(aug(9, 9), f);
  for (int trial = 0; trial < 10; ++trial) {
    const VectorValues delta = randomDelta(rng, keys, dims);
    const Eigen::VectorXd x = stacked(delta, keys, dims);
    const double expected = 0.5 * (x.dot(G * x) - 2.0 * g.dot(x) + f);
    EXPECT_NEAR(hf.error(delta), expected, 1e-12 * std::max(1.0, std::abs(expected)));
  }
  EXPECT_DOUBLE_EQ(hf.error(VectorValues()), 0.5 * f);
}

TEST(HessianFactor, ExplicitConstructorChecksSizes) {
  CheckFailureHandler previous =
      setCheckFailureHandler([](const std::string& m) { throw std::runtime_error(m); });
  const Eigen::MatrixXd G = Eigen::MatrixXd::Identity(9, 9);
  const Eigen::VectorXd g = Eigen::VectorXd::Zero(9);
  EXPECT_THROW(HessianFactor({X(0)}, {6}, G, g, 0.0), std::runtime_error);
  EXPECT_THROW(HessianFactor({X(0), X(1)}, {6, 3}, G, Eigen::VectorXd::Zero(8), 0.0), std::runtime_error);
  EXPECT_THROW(HessianFactor({X(0), X(1)}, {6}, G, g, 0.0), std::runtime_error);
  EXPECT_NO_THROW(HessianFactor({X(0), X(1)}, {6, 3}, G, g, 0.0));
  setCheckFailureHandler(previous);
}

}  // namespace
}  // namespace canopy
