// Sparse normal-equation assembly and the CHOLMOD wrapper, checked against dense algebra.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "core/linear/hessian_factor.h"
#include "core/linear/jacobian_factor.h"
#include "core/linear/sparse_cholesky.h"
#include "core/linear/sparse_normal_equations.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

// Random factors on variables of mixed dimensions; positions are the variables themselves.
struct RandomSystem {
  std::vector<int> dims;
  std::vector<std::vector<int>> positions;
  std::vector<JacobianFactor> factors;
  Eigen::MatrixXd A;  // stacked dense Jacobian over all variables
  Eigen::VectorXd b;
};

RandomSystem makeSystem(std::mt19937& rng, int n, int m) {
  RandomSystem s;
  std::uniform_int_distribution<int> dim(1, 6);
  for (int k = 0; k < n; ++k) s.dims.push_back(dim(rng));
  std::vector<int> offsets(n + 1, 0);
  for (int k = 0; k < n; ++k) offsets[k + 1] = offsets[k] + s.dims[k];
  std::uniform_int_distribution<int> var(0, n - 1);
  int total_rows = 0;
  std::vector<std::pair<std::vector<int>, Eigen::MatrixXd>> dense;
  for (int f = 0; f < m; ++f) {
    // Unary factors on every variable keep H positive definite; the rest couple 2-3 variables.
    std::vector<int> vars = {f < n ? f : var(rng)};
    if (f >= n) {
      for (int extra = 0; extra < 1 + f % 2; ++extra) {
        const int v = var(rng);
        if (std::find(vars.begin(), vars.end(), v) == vars.end()) vars.push_back(v);
      }
    }
    std::vector<Key> keys;
    std::vector<int> dims;
    for (int v : vars) {
      keys.push_back(X(v));
      dims.push_back(s.dims[v]);
    }
    JacobianFactor jf;
    const int rows = 2 + f % 5 + (f < n ? s.dims[vars[0]] : 0);
    jf.reset(keys, dims, rows);
    jf.matrix() = test::randomMatrix(rng, rows, jf.cols() + 1);
    s.factors.push_back(jf);
    s.positions.push_back(vars);
    total_rows += rows;
  }
  s.A = Eigen::MatrixXd::Zero(total_rows, offsets[n]);
  s.b = Eigen::VectorXd::Zero(total_rows);
  int row = 0;
  for (std::size_t f = 0; f < s.factors.size(); ++f) {
    const JacobianFactor& jf = s.factors[f];
    for (int i = 0; i < jf.numKeys(); ++i) {
      s.A.block(row, offsets[s.positions[f][i]], jf.rows(), jf.dim(i)) = jf.A(i);
    }
    s.b.segment(row, jf.rows()) = jf.b();
    row += jf.rows();
  }
  return s;
}

TEST(SparseNormalEquations, JacobianAssemblyMatchesDense) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    RandomSystem s = makeSystem(rng, 5 + trial, 12 + 3 * trial);
    SparseNormalEquations ne;
    ne.analyzePattern(s.dims, s.positions);
    ne.setZero();
    for (std::size_t f = 0; f < s.factors.size(); ++f) {
      ne.addJacobianFactor(s.factors[f], s.positions[f].data());
    }
    const Eigen::MatrixXd H = s.A.transpose() * s.A;
    EXPECT_LT((ne.toDense() - H).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LT((ne.rhs() - s.A.transpose() * s.b).cwiseAbs().maxCoeff(), 1e-10);

    const Eigen::VectorXd x = test::randomVectorX(rng, ne.dim());
    Eigen::VectorXd y;
    ne.multiply(x, &y);
    EXPECT_LT((y - H * x).cwiseAbs().maxCoeff(), 1e-10);

    // Refilling the same pattern gives the same matrix (setZero resets everything).
    ne.setZero();
    for (std::size_t f = 0; f < s.factors.size(); ++f) {
      ne.addHessianFactor(HessianFactor(s.factors[f]), s.positions[f].data());
    }
    EXPECT_LT((ne.toDense() - H).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(SparseNormalEquations, ScalarToVariableMap) {
  SparseNormalEquations ne;
  ne.analyzePattern({3, 6, 1}, {{0, 1}, {1, 2}});
  EXPECT_EQ(ne.dim(), 10);
  EXPECT_EQ(ne.variableOfScalar(0), 0);
  EXPECT_EQ(ne.variableOfScalar(2), 0);
  EXPECT_EQ(ne.variableOfScalar(3), 1);
  EXPECT_EQ(ne.variableOfScalar(8), 1);
  EXPECT_EQ(ne.variableOfScalar(9), 2);
}

TEST(SparseCholesky, SolveMatchesDense) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    RandomSystem s = makeSystem(rng, 6 + 2 * trial, 20 + 4 * trial);
    SparseNormalEquations ne;
    ne.analyzePattern(s.dims, s.positions);
    ne.setZero();
    for (std::size_t f = 0; f < s.factors.size(); ++f) {
      ne.addJacobianFactor(s.factors[f], s.positions[f].data());
    }
    SparseCholesky chol;
    ASSERT_TRUE(chol.analyze(ne).isOk());
    ASSERT_TRUE(chol.factorize(ne).isOk());
    Eigen::VectorXd x;
    ASSERT_TRUE(chol.solve(ne.rhs(), &x).isOk());
    const Eigen::MatrixXd H = ne.toDense();
    const Eigen::VectorXd expected = H.llt().solve(ne.rhs());
    EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + expected.cwiseAbs().maxCoeff()));

    // With damping: (H + D) x = g.
    const Eigen::VectorXd damping = Eigen::VectorXd::Constant(ne.dim(), 0.5);
    ASSERT_TRUE(chol.factorize(ne, &damping).isOk());
    ASSERT_TRUE(chol.solve(ne.rhs(), &x).isOk());
    const Eigen::MatrixXd Hd = H + Eigen::MatrixXd(damping.asDiagonal());
    EXPECT_LT((x - Hd.llt().solve(ne.rhs())).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(SparseCholesky, IndefiniteSystemNamesTheColumn) {
  // Variable 1 (scalar columns 2..3) has no information at all: H is singular there.
  SparseNormalEquations ne;
  ne.analyzePattern({2, 2}, {{0}, {1}});
  ne.setZero();
  JacobianFactor jf;
  jf.reset({X(0)}, {2}, 2);
  jf.matrix().setZero();
  jf.A(0).setIdentity();
  const int pos0 = 0;
  ne.addJacobianFactor(jf, &pos0);
  SparseCholesky chol;
  ASSERT_TRUE(chol.analyze(ne).isOk());
  const Status st = chol.factorize(ne);
  ASSERT_EQ(st.code(), StatusCode::kNotPositiveDefinite) << st.toString();
  EXPECT_GE(chol.failedColumn(), 2);
  EXPECT_EQ(ne.variableOfScalar(chol.failedColumn()), 1);
}

}  // namespace
}  // namespace canopy
