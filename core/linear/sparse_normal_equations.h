// SparseNormalEquations: the Gauss-Newton system H·δ = g, H = Σ AᵀA, g = Σ Aᵀb, assembled
// from linear factors into a compressed-sparse-column matrix (upper triangle, CHOLMOD's
// stype = 1) whose variables are already in elimination order.
//
// The block pattern is built once per graph structure (analyzePattern) and re-filled at
// every linearization without allocating. Block (i, j), i < j, of H occupies, in each
// scalar column of block column j, one contiguous run of dim(i) rows; the diagonal block
// stores only its upper triangle.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/linear/hessian_factor.h"
#include "core/linear/jacobian_factor.h"

namespace canopy {

class SparseNormalEquations {
 public:
  // `dims[k]` is the tangent dimension of the k-th variable in elimination order;
  // `factor_positions[f]` lists the positions of the variables factor f touches.
  void analyzePattern(const std::vector<int>& dims,
                      const std::vector<std::vector<int>>& factor_positions);

  void setZero();
  // Adds AᵀA to H and Aᵀb to g; key i of `jf` sits at position positions[i].
  void addJacobianFactor(const JacobianFactor& jf, const int* positions);
  // Adds G to H and g to g.
  void addHessianFactor(const HessianFactor& hf, const int* positions);

  int numVariables() const { return static_cast<int>(dims_.size()); }
  int dim() const { return scalar_offsets_.empty() ? 0 : scalar_offsets_.back(); }
  // First scalar row/column of variable `position`.
  int scalarOffset(int position) const { return scalar_offsets_[position]; }
  // The variable whose scalar range holds scalar index `s`.
  int variableOfScalar(int s) const;

  // CSC arrays (upper triangle, rows sorted within each column).
  const std::vector<int>& colPtr() const { return col_ptr_; }
  const std::vector<int>& rowIdx() const { return row_idx_; }
  std::vector<double>& values() { return values_; }
  const std::vector<double>& values() const { return values_; }
  Eigen::VectorXd& rhs() { return rhs_; }
  const Eigen::VectorXd& rhs() const { return rhs_; }
  // Index of diagonal entry s in values().
  int diagonalIndex(int s) const { return col_ptr_[s + 1] - 1; }

  // y = H·x (using the symmetry of the stored upper triangle).
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd* y) const;
  // H as a dense symmetric matrix (tests and small problems).
  Eigen::MatrixXd toDense() const;

 private:
  // Offset, within each scalar column of block column j, of block row i (i ≤ j).
  int blockRowOffset(int i, int j) const;
  // Adds the symmetric (n+1)x(n+1) augmented information W = [G g; gᵀ f] of a factor
  // whose variable blocks sit at `positions` (dims `dims`, offsets `offsets` within W).
  void scatter(const Eigen::Ref<const Eigen::MatrixXd>& W, int num_keys, const int* offsets,
               const int* positions);

  std::vector<int> dims_;
  std::vector<int> scalar_offsets_;
  // For block column j: its block rows (sorted) and their row offsets, in
  // [block_col_begin_[j], block_col_begin_[j+1]).
  std::vector<int> block_col_begin_;
  std::vector<int> block_rows_;
  std::vector<int> block_row_offsets_;
  std::vector<int> col_ptr_;
  std::vector<int> row_idx_;
  std::vector<double> values_;
  Eigen::VectorXd rhs_;
  Eigen::MatrixXd work_;  // augmented information of one factor (top-left corner)
  std::vector<int> work_offsets_;
};

}  // namespace canopy
