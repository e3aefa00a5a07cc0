// SparseCholesky: supernodal sparse Cholesky (CHOLMOD) of a SparseNormalEquations matrix,
// whose variables are already in elimination order (CHOLMOD only postorders its
// elimination tree, which creates no fill). Symbolic analysis once per pattern, numeric
// factorization per linearization, and solves. Failures are statuses: a matrix that is not
// positive definite reports the first scalar column where the factorization broke down.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "core/common/status.h"
#include "core/linear/sparse_normal_equations.h"

namespace canopy {

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // Symbolic factorization of the pattern of `system`.
  Status analyze(const SparseNormalEquations& system);
  // Numeric factorization of `system` (same pattern as analyzed), with `damping` added to
  // the diagonal when non-null (one entry per scalar column; for Levenberg-Marquardt).
  // kNotPositiveDefinite names the failing scalar column in failedColumn().
  Status factorize(const SparseNormalEquations& system, const Eigen::VectorXd* damping = nullptr);
  // x = H⁻¹·b with the last factorization.
  Status solve(const Eigen::VectorXd& b, Eigen::VectorXd* x);

  int failedColumn() const { return failed_column_; }
  // Non-zeros of the factor L (for statistics).
  double factorNonZeros() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int failed_column_ = -1;
};

}  // namespace canopy
