#include "core/linear/sparse_normal_equations.h"

#include <algorithm>

#include "core/common/check.h"

namespace canopy {

void SparseNormalEquations::analyzePattern(const std::vector<int>& dims,
                                           const std::vector<std::vector<int>>& factor_positions) {
  const int n = static_cast<int>(dims.size());
  dims_ = dims;
  scalar_offsets_.assign(n + 1, 0);
  for (int k = 0; k < n; ++k) scalar_offsets_[k + 1] = scalar_offsets_[k] + dims[k];

  // Block pattern: for each column j the rows i ≤ j coupled to it by some factor.
  std::vector<std::vector<int>> rows_of(n);
  for (int j = 0; j < n; ++j) rows_of[j].push_back(j);
  for (const auto& f : factor_positions) {
    for (int a : f) {
      // Internal invariant: the batch solver numbers the positions from its own key list.
      CANOPY_CHECK(a >= 0 && a < n) << "factor position " << a << " of " << n;
      for (int b : f) {
        if (a < b) rows_of[b].push_back(a);
      }
    }
  }
  block_col_begin_.assign(n + 1, 0);
  block_rows_.clear();
  block_row_offsets_.clear();
  for (int j = 0; j < n; ++j) {
    auto& r = rows_of[j];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    int offset = 0;
    for (int i : r) {
      block_rows_.push_back(i);
      block_row_offsets_.push_back(offset);
      offset += dims_[i];
    }
    block_col_begin_[j + 1] = static_cast<int>(block_rows_.size());
  }

  // Scalar CSC: column c of block column j holds the rows of its off-diagonal blocks,
  // then the diagonal block's rows up to c.
  const int N = scalar_offsets_[n];
  col_ptr_.assign(N + 1, 0);
  row_idx_.clear();
  for (int j = 0; j < n; ++j) {
    for (int cc = 0; cc < dims_[j]; ++cc) {
      const int c = scalar_offsets_[j] + cc;
      for (int e = block_col_begin_[j]; e < block_col_begin_[j + 1]; ++e) {
        const int i = block_rows_[e];
        const int rows = i == j ? cc + 1 : dims_[i];
        for (int r = 0; r < rows; ++r) row_idx_.push_back(scalar_offsets_[i] + r);
      }
      col_ptr_[c + 1] = static_cast<int>(row_idx_.size());
    }
  }
  values_.assign(row_idx_.size(), 0.0);
  rhs_.setZero(N);
}

int SparseNormalEquations::variableOfScalar(int s) const {
  auto it = std::upper_bound(scalar_offsets_.begin(), scalar_offsets_.end(), s);
  return static_cast<int>(it - scalar_offsets_.begin()) - 1;
}

void SparseNormalEquations::setZero() {
  std::fill(values_.begin(), values_.end(), 0.0);
  rhs_.setZero();
}

int SparseNormalEquations::blockRowOffset(int i, int j) const {
  const auto begin = block_rows_.begin() + block_col_begin_[j];
  const auto end = block_rows_.begin() + block_col_begin_[j + 1];
  const auto it = std::lower_bound(begin, end, i);
  CANOPY_DCHECK(it != end && *it == i) << "block (" << i << ", " << j << ") is not in the pattern";
  return block_row_offsets_[it - block_rows_.begin()];
}

void SparseNormalEquations::scatter(const Eigen::Ref<const Eigen::MatrixXd>& W, int num_keys,
                                    const int* offsets, const int* positions) {
  const int n = static_cast<int>(W.rows()) - 1;
  for (int a = 0; a < num_keys; ++a) {
    const int pa = positions[a];
    rhs_.segment(scalar_offsets_[pa], dims_[pa]) += W.block(offsets[a], n, dims_[pa], 1);
    for (int b = 0; b < num_keys; ++b) {
      const int pb = positions[b];
      if (pa > pb) continue;  // only the upper triangle (i ≤ j) is stored
      const int rb = blockRowOffset(pa, pb);
      for (int cc = 0; cc < dims_[pb]; ++cc) {
        double* col = values_.data() + col_ptr_[scalar_offsets_[pb] + cc] + rb;
        const int rows = pa == pb ? cc + 1 : dims_[pa];
        const double* src = W.data() + (offsets[b] + cc) * W.outerStride() + offsets[a];
        for (int r = 0; r < rows; ++r) col[r] += src[r];
      }
    }
  }
}

void SparseNormalEquations::addJacobianFactor(const JacobianFactor& jf, const int* positions) {
  const int n = jf.cols();
  // The workspace only grows, so factors of alternating sizes do not reallocate it.
  if (work_.rows() < n + 1) work_.resize(n + 1, n + 1);
  auto W = work_.topLeftCorner(n + 1, n + 1);
  // W = [A b]ᵀ[A b]; only its upper triangle is read by scatter() for diagonal blocks, but
  // off-diagonal blocks (a, b) with positions pa < pb may lie below W's diagonal, so
  // complete the lower triangle too.
  W.setZero();
  W.selfadjointView<Eigen::Upper>().rankUpdate(jf.matrix().transpose());
  W.triangularView<Eigen::StrictlyLower>() = W.transpose();
  work_offsets_.resize(jf.numKeys());
  for (int k = 0; k < jf.numKeys(); ++k) {
    CANOPY_DCHECK(jf.dim(k) == dims_[positions[k]]) << "dimension mismatch for " << jf.key(k);
    work_offsets_[k] = jf.offset(k);
  }
  scatter(W, jf.numKeys(), work_offsets_.data(), positions);
}

void SparseNormalEquations::addHessianFactor(const HessianFactor& hf, const int* positions) {
  work_offsets_.resize(hf.numKeys());
  for (int k = 0; k < hf.numKeys(); ++k) work_offsets_[k] = hf.offset(k);
  scatter(hf.augmentedInformation(), hf.numKeys(), work_offsets_.data(), positions);
}

void SparseNormalEquations::multiply(const Eigen::VectorXd& x, Eigen::VectorXd* y) const {
  const int N = dim();
  y->setZero(N);
  for (int c = 0; c < N; ++c) {
    for (int e = col_ptr_[c]; e < col_ptr_[c + 1]; ++e) {
      const int r = row_idx_[e];
      (*y)[r] += values_[e] * x[c];
      if (r != c) (*y)[c] += values_[e] * x[r];
    }
  }
}

Eigen::MatrixXd SparseNormalEquations::toDense() const {
  const int N = dim();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
  for (int c = 0; c < N; ++c) {
    for (int e = col_ptr_[c]; e < col_ptr_[c + 1]; ++e) {
      H(row_idx_[e], c) = values_[e];
      H(c, row_idx_[e]) = values_[e];
    }
  }
  return H;
}

}  // namespace canopy
