// Sparse normal-equation assembly and the supernodal Cholesky (CHOLMOD's symbolic analysis,
// our numeric factorization and solves), checked against dense algebra.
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

// A pose-graph-like system: a chain of 6-dof variables with 3-dof ones hung off it and
// loop closures, in natural order. It has supernodes of many widths, relaxed supernodes
// with explicit zeros, and updates that scatter into non-consecutive rows of an ancestor.
RandomSystem makeChainSystem(std::mt19937& rng, int n, int closures) {
  RandomSystem s;
  for (int k = 0; k < n; ++k) s.dims.push_back(k % 7 == 3 ? 3 : 6);
  std::vector<std::vector<int>> vars;
  for (int k = 0; k < n; ++k) vars.push_back({k});
  for (int k = 0; k + 1 < n; ++k) vars.push_back({k, k + 1});
  std::uniform_int_distribution<int> var(0, n - 1);
  for (int c = 0; c < closures; ++c) {
    const int a = var(rng), b = var(rng);
    if (a != b) vars.push_back({a, b});
  }
  std::vector<int> offsets(n + 1, 0);
  for (int k = 0; k < n; ++k) offsets[k + 1] = offsets[k] + s.dims[k];
  std::vector<Eigen::MatrixXd> blocks;
  int total_rows = 0;
  for (const std::vector<int>& v : vars) {
    std::vector<Key> keys;
    std::vector<int> dims;
    for (int k : v) {
      keys.push_back(X(k));
      dims.push_back(s.dims[k]);
    }
    JacobianFactor jf;
    jf.reset(keys, dims, 6);
    jf.matrix() = test::randomMatrix(rng, 6, jf.cols() + 1);
    s.factors.push_back(jf);
    s.positions.push_back(v);
    total_rows += 6;
  }
  s.A = Eigen::MatrixXd::Zero(total_rows, offsets[n]);
  s.b = Eigen::VectorXd::Zero(total_rows);
  for (std::size_t f = 0; f < s.factors.size(); ++f) {
    const JacobianFactor& jf = s.factors[f];
    for (int i = 0; i < jf.numKeys(); ++i) {
      s.A.block(6 * f, offsets[s.positions[f][i]], 6, jf.dim(i)) = jf.A(i);
    }
    s.b.segment(6 * f, 6) = jf.b();
  }
  return s;
}

void assemble(const RandomSystem& s, SparseNormalEquations* ne) {
  ne->setZero();
  for (std::size_t f = 0; f < s.factors.size(); ++f) {
    ne->addJacobianFactor(s.factors[f], s.positions[f].data());
  }
}

TEST(SparseCholesky, LargePatternsMatchDenseAndAnalyzeOnce) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    RandomSystem s = trial % 2 == 0 ? makeChainSystem(rng, 80 + 20 * trial, 20 + 5 * trial)
                                    : makeSystem(rng, 40 + 10 * trial, 100 + 20 * trial);
    SparseNormalEquations ne;
    ne.analyzePattern(s.dims, s.positions);
    assemble(s, &ne);
    SparseCholesky chol;
    ASSERT_TRUE(chol.analyze(ne).isOk());
    // New values on the same pattern, with and without damping: factorizations only.
    for (int refill = 0; refill < 3; ++refill) {
      for (JacobianFactor& jf : s.factors) {
        jf.matrix() = test::randomMatrix(rng, jf.rows(), jf.cols() + 1);
      }
      assemble(s, &ne);
      const Eigen::MatrixXd H = ne.toDense();
      Eigen::VectorXd damping = test::randomVectorX(rng, ne.dim()).cwiseAbs();
      if (refill == 1) damping.setZero();
      ASSERT_TRUE(chol.factorize(ne, &damping).isOk()) << "trial " << trial;
      Eigen::VectorXd x;
      ASSERT_TRUE(chol.solve(ne.rhs(), &x).isOk());
      const Eigen::MatrixXd Hd = H + Eigen::MatrixXd(damping.asDiagonal());
      const Eigen::VectorXd expected = Hd.llt().solve(ne.rhs());
      EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + expected.cwiseAbs().maxCoeff()))
          << "trial " << trial << " refill " << refill;
    }
    EXPECT_EQ(chol.numAnalyses(), 1);
    EXPECT_GT(chol.factorNonZeros(), 0.0);
  }
}

TEST(SparseCholesky, UndeterminedVariableInsideAChainIsNamed) {
  // A chain whose middle variable is tied to nothing: H is singular in its columns only.
  std::mt19937 rng(5);
  const int n = 40, culprit = 23;
  RandomSystem s = makeChainSystem(rng, n, 0);
  for (std::size_t f = 0; f < s.factors.size(); ++f) {
    const std::vector<int>& v = s.positions[f];
    for (int i = 0; i < static_cast<int>(v.size()); ++i) {
      if (v[i] == culprit) s.factors[f].A(i).setZero();
    }
  }
  SparseNormalEquations ne;
  ne.analyzePattern(s.dims, s.positions);
  assemble(s, &ne);
  SparseCholesky chol;
  ASSERT_TRUE(chol.analyze(ne).isOk());
  const Status st = chol.factorize(ne);
  ASSERT_EQ(st.code(), StatusCode::kNotPositiveDefinite) << st.toString();
  EXPECT_EQ(ne.variableOfScalar(chol.failedColumn()), culprit);
  // Damping makes it definite again.
  const Eigen::VectorXd damping = Eigen::VectorXd::Constant(ne.dim(), 1e-3);
  EXPECT_TRUE(chol.factorize(ne, &damping).isOk());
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
