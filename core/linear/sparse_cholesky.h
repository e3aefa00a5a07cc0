// SparseCholesky: supernodal sparse Cholesky H = L·Lᵀ of a SparseNormalEquations matrix
// whose variables are already in elimination order.
//
// analyze() runs CHOLMOD's symbolic analysis once per pattern: the elimination tree is
// postordered (which creates no fill) and columns are grouped into relaxed supernodes. The
// numeric factorization and the solves are ours, on that supernodal structure, with Eigen's
// dense kernels: a right-looking supernodal Cholesky (Ng & Peyton, SIAM J. Sci. Comput.
// 14(5), 1993; Davis, "Direct Methods for Sparse Linear Systems", SIAM 2006, ch. 9).
// CHOLMOD's own numeric factorization spends its time in the system BLAS, which on a stock
// Debian host is the unoptimized reference BLAS (and CHOLMOD adds 4 OpenMP threads): a
// factorization and solve of sphere2500 took 0.30 s with it and 0.063 s with Eigen's
// kernels, interleaved on the same shared 2-vCPU host.
//
// After analyze(), factorize() and solve() allocate nothing themselves; Eigen's matrix
// products take their packing buffers from the heap only for blocks above its
// EIGEN_STACK_ALLOCATION_LIMIT (128 KB), i.e. the few largest supernodes of a big graph.
// Failures are statuses: a matrix that is not positive definite names the first scalar
// column (in the system's numbering) where the factorization broke down.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/common/status.h"
#include "core/linear/sparse_normal_equations.h"

namespace canopy {

class SparseCholesky {
 public:
  // Symbolic factorization of the pattern of `system`; sizes every workspace.
  Status analyze(const SparseNormalEquations& system);
  // Numeric factorization of `system` (the pattern analyzed), with `damping` added to the
  // diagonal when non-null (one entry per scalar column; for Levenberg-Marquardt).
  // kNotPositiveDefinite names the failing scalar column in failedColumn(). A pivot counts
  // as failed when it is not positive or keeps less than kPivotTolerance of its column's
  // diagonal (the same test as the Bayes-tree clique elimination).
  Status factorize(const SparseNormalEquations& system, const Eigen::VectorXd* damping = nullptr);
  // x = H⁻¹·b with the last successful factorization; allocates only when x has the wrong size.
  Status solve(const Eigen::VectorXd& b, Eigen::VectorXd* x);

  int failedColumn() const { return failed_column_; }
  // Non-zeros of the factor L (for statistics; the supernodal storage also holds the
  // explicit zeros of relaxed supernodes).
  double factorNonZeros() const { return factor_nonzeros_; }
  // How many symbolic analyses this object has run (statistics and tests).
  int numAnalyses() const { return num_analyses_; }

  // A pivot L_jj² below this fraction of the (damped) diagonal H_jj is a breakdown: the
  // variable is determined only by rounding noise.
  static constexpr double kPivotTolerance = 1e-12;

 private:
  using MatrixMap = Eigen::Map<Eigen::MatrixXd>;
  using StridedMap = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

  // Copies CHOLMOD's supernodal structure; fails with CHOLMOD's status.
  Status analyzeSymbolic(const SparseNormalEquations& system);
  // Where each stored entry of H lands in values_, and the workspace sizes.
  void mapAssembly(const SparseNormalEquations& system);
  // values_ ← the lower triangle of P·(H + diag(damping))·Pᵀ, in supernodal layout.
  void assemble(const SparseNormalEquations& system, const Eigen::VectorXd* damping);
  // Factors supernode s in place (its updates from descendants are already applied).
  Status factorSupernode(int s);
  // Subtracts supernode s's contribution L_below·L_belowᵀ from its ancestors.
  void updateAncestors(int s);
  // The part of it in the columns of ancestor t, whose rows in s are rows[p, p_end) of
  // `below` (s's below-diagonal block).
  void subtractUpdate(const StridedMap& below, const int* rows, int p, int p_end, int t);
  // The status for a failed pivot at permuted column `c`.
  Status pivotFailure(int c);

  int n_ = 0;
  int num_analyses_ = 0;
  int failed_column_ = -1;
  bool factorized_ = false;
  double factor_nonzeros_ = 0.0;

  // Supernode s owns permuted columns [super_[s], super_[s+1]); its row indices (permuted
  // numbering, the diagonal block's first) are rows_[row_begin_[s] .. row_begin_[s+1]); its
  // values are a dense column-major (rows × columns) block at values_[value_begin_[s]].
  std::vector<int> super_;
  std::vector<int> row_begin_;
  std::vector<int> rows_;
  std::vector<std::size_t> value_begin_;
  std::vector<int> supernode_of_;  // by permuted column
  std::vector<int> perm_;          // permuted column k is the system's column perm_[k]
  std::vector<double> values_;

  std::vector<std::size_t> entry_target_;  // per stored entry of H: its index in values_
  std::vector<double> diagonal_;           // assembled diagonal, by permuted column

  // Workspace.
  std::vector<int> row_position_;   // row → position in the current target supernode
  std::vector<int> relative_;       // positions of the updating rows in the target
  std::vector<int> run_start_;      // runs of them that are consecutive in the target
  std::vector<double> update_;      // one (rows × columns) block of L_below·L_belowᵀ
  std::vector<double> pivot_copy_;  // a diagonal block before its factorization
  Eigen::VectorXd y_;               // permuted right-hand side / solution
  Eigen::VectorXd gathered_;        // below-diagonal rows of one supernode
};

}  // namespace canopy
