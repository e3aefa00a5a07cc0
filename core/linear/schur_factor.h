// SchurFactor: the information that eliminating one 3-dimensional variable (a landmark)
// leaves on the keys it was connected to, kept in factored form instead of as a dense
// matrix:
//   [G g; gᵀ f] = [D d; dᵀ c] - U·Uᵀ,
// with D = blockdiag(D_1..D_k) (one dim_i x dim_i block per key), d = [d_1; ..; d_k], c a
// scalar, and U = [U_1; ..; U_k; u_bᵀ] of (n+1) x 3 (n = Σ dim_i).
//
// For a landmark seen through whitened blocks F_i (on key i), E_i (on the point) and b_i,
// with EᵀE = L·Lᵀ (Cholesky), the Schur complement of the point (Triggs et al., "Bundle
// adjustment — a modern synthesis", 2000, §6.1) is
//   D_i = F_iᵀF_i,  d_i = F_iᵀb_i,  c = bᵀb,  U_i = F_iᵀE_i·L⁻ᵀ,  u_b = L⁻¹·Eᵀb,
// since FᵀE·(EᵀE)⁻¹·EᵀF = (FᵀE·L⁻ᵀ)(FᵀE·L⁻ᵀ)ᵀ. Storage is O(k) and a clique adds it to its
// dense front without ever forming the (n+1)² matrix (clique_elimination.cc): the
// block-diagonal part, then the U of all the clique's SchurFactors in one rank update.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "core/graph/key.h"
#include "core/linear/hessian_factor.h"

namespace canopy {

class SchurFactor {
 public:
  static constexpr int kRank = 3;
  // Rows of U are contiguous (row-major), so the block of one key is one contiguous span.
  using UMatrix = Eigen::Matrix<double, Eigen::Dynamic, kRank, Eigen::RowMajor>;

  SchurFactor() = default;
  // Shape the factor for keys of tangent dimensions `dims`; contents unspecified. Storage
  // only grows: it is reused for any shape up to the largest one so far (factors that
  // relinearize in place, or gain a key in place, allocate nothing).
  void reset(const std::vector<Key>& keys, const std::vector<int>& dims);
  // Sets every entry to zero (a factor that carries no information on its keys).
  void setZero();

  int numKeys() const { return static_cast<int>(keys_.size()); }
  const std::vector<Key>& keys() const { return keys_; }
  int dim(int i) const { return offsets_[i + 1] - offsets_[i]; }
  int offset(int i) const { return offsets_[i]; }
  int cols() const { return offsets_.empty() ? 0 : offsets_.back(); }
  // The largest cols() a reset() reaches without allocating its matrices (for keys no wider
  // than the widest so far): for handing a buffer to the factor that fits it best.
  int capacity() const {
    return static_cast<int>(std::min<Eigen::Index>(std::min(D_.rows(), d_.size()), U_.rows() - 1));
  }

  // D_i: rows offset(i).., columns 0..dim(i) of a cols() x maxDim matrix.
  Eigen::Block<Eigen::MatrixXd> D(int i) { return D_.block(offsets_[i], 0, dim(i), dim(i)); }
  Eigen::Block<const Eigen::MatrixXd> D(int i) const {
    return D_.block(offsets_[i], 0, dim(i), dim(i));
  }
  Eigen::VectorBlock<Eigen::VectorXd> d(int i) { return d_.segment(offsets_[i], dim(i)); }
  Eigen::VectorBlock<const Eigen::VectorXd> d(int i) const {
    return d_.segment(offsets_[i], dim(i));
  }
  double& c() { return c_; }
  double c() const { return c_; }
  // U_i (dim(i) x 3) and u_bᵀ (the last row).
  Eigen::Block<UMatrix, Eigen::Dynamic, kRank, true> U(int i) {
    return U_.middleRows(offsets_[i], dim(i));
  }
  Eigen::Block<const UMatrix, Eigen::Dynamic, kRank, true> U(int i) const {
    return U_.middleRows(offsets_[i], dim(i));
  }
  Eigen::Block<UMatrix, 1, kRank, true> ub() { return U_.row(cols()); }
  Eigen::Block<const UMatrix, 1, kRank, true> ub() const { return U_.row(cols()); }
  Eigen::Block<const UMatrix, Eigen::Dynamic, kRank, true> U() const {
    return U_.topRows(cols() + 1);
  }

  // The same quadratic as a dense HessianFactor (for QR, generic callers and tests).
  void toHessian(HessianFactor* out) const;

 private:
  std::vector<Key> keys_;
  std::vector<int> dims_;
  std::vector<int> offsets_;
  // At least cols() x max dim, cols() and cols() + 1 rows; the blocks sit from row 0 (the
  // rows and columns beyond are unused capacity).
  Eigen::MatrixXd D_;
  Eigen::VectorXd d_;
  double c_ = 0.0;
  UMatrix U_;
};

}  // namespace canopy
