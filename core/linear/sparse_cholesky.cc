#include "core/linear/sparse_cholesky.h"

#include <cholmod.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>

#include "core/common/check.h"

namespace canopy {
namespace {

// A pattern-only cholmod_sparse header over the system's upper-triangular CSC arrays.
cholmod_sparse patternView(const SparseNormalEquations& s) {
  cholmod_sparse A{};
  A.nrow = A.ncol = static_cast<size_t>(s.dim());
  A.nzmax = s.rowIdx().size();
  A.p = const_cast<int*>(s.colPtr().data());
  A.i = const_cast<int*>(s.rowIdx().data());
  A.stype = 1;  // upper triangle
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_PATTERN;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  return A;
}

// First pivot at which an unblocked Cholesky of the k×k lower triangle of M breaks down
// (called only after a failure, on a copy taken before the blocked factorization).
int firstFailingPivot(Eigen::Map<Eigen::MatrixXd> M, const double* diagonal) {
  const int k = static_cast<int>(M.rows());
  for (int j = 0; j < k; ++j) {
    const double d = M(j, j) - M.row(j).head(j).squaredNorm();
    if (!(d > 0.0 && d >= SparseCholesky::kPivotTolerance * diagonal[j])) return j;
    M(j, j) = std::sqrt(d);
    for (int i = j + 1; i < k; ++i) {
      M(i, j) = (M(i, j) - M.row(i).head(j).dot(M.row(j).head(j))) / M(j, j);
    }
  }
  return k - 1;  // only rounding separated the blocked and unblocked results
}

}  // namespace

Status SparseCholesky::analyze(const SparseNormalEquations& system) {
  factorized_ = false;
  n_ = system.dim();
  if (n_ == 0) return Status(StatusCode::kInvalidArgument, "empty linear system");
  CANOPY_RETURN_IF_ERROR(analyzeSymbolic(system));
  ++num_analyses_;
  mapAssembly(system);
  return Status::ok();
}

Status SparseCholesky::analyzeSymbolic(const SparseNormalEquations& system) {
  cholmod_common common;
  cholmod_start(&common);
  common.print = 0;  // report through Status, never print
  common.nmethods = 1;
  common.method[0].ordering = CHOLMOD_NATURAL;  // the system is already in elimination order
  common.postorder = 1;
  common.supernodal = CHOLMOD_SUPERNODAL;
  cholmod_sparse A = patternView(system);
  cholmod_factor* L = cholmod_analyze(&A, &common);
  if (L == nullptr) {
    const int code = common.status;
    cholmod_finish(&common);
    return Status(StatusCode::kFailedPrecondition,
                  "CHOLMOD analysis failed with status " + std::to_string(code));
  }
  const int num_super = static_cast<int>(L->nsuper);
  const int* super = static_cast<const int*>(L->super);
  const int* pi = static_cast<const int*>(L->pi);
  const int* px = static_cast<const int*>(L->px);
  const int* ls = static_cast<const int*>(L->s);
  const int* perm = static_cast<const int*>(L->Perm);
  super_.assign(super, super + num_super + 1);
  row_begin_.assign(pi, pi + num_super + 1);
  rows_.assign(ls, ls + pi[num_super]);
  value_begin_.assign(px, px + num_super + 1);
  value_begin_[num_super] = L->xsize;
  perm_.assign(perm, perm + n_);
  factor_nonzeros_ = common.lnz;
  cholmod_free_factor(&L, &common);
  cholmod_finish(&common);

  supernode_of_.resize(n_);
  for (int s = 0; s < num_super; ++s) {
    std::fill(supernode_of_.begin() + super_[s], supernode_of_.begin() + super_[s + 1], s);
  }
  return Status::ok();
}

void SparseCholesky::mapAssembly(const SparseNormalEquations& system) {
  std::vector<int> inverse(n_);
  for (int k = 0; k < n_; ++k) inverse[perm_[k]] = k;
  const std::vector<int>& col_ptr = system.colPtr();
  const std::vector<int>& row_idx = system.rowIdx();
  entry_target_.resize(row_idx.size());
  for (int j = 0; j < n_; ++j) {
    for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
      const int a = inverse[row_idx[e]];
      const int b = inverse[j];
      const int row = std::max(a, b);
      const int col = std::min(a, b);  // L is lower triangular in the permuted numbering
      const int s = supernode_of_[col];
      const auto first = rows_.begin() + row_begin_[s];
      const auto last = rows_.begin() + row_begin_[s + 1];
      const auto it = std::lower_bound(first, last, row);
      CANOPY_CHECK(it != last && *it == row)
          << "entry (" << row << ", " << col << ") is not in the symbolic factor";
      const std::size_t num_rows = last - first;
      entry_target_[e] = value_begin_[s] + (col - super_[s]) * num_rows + (it - first);
    }
  }

  // Workspace: the largest diagonal block, below-diagonal row set and update block.
  std::size_t max_cols = 0, max_below = 0, max_update = 0;
  for (int s = 0; s + 1 < static_cast<int>(super_.size()); ++s) {
    const int k = super_[s + 1] - super_[s];
    const int m = row_begin_[s + 1] - row_begin_[s] - k;
    max_cols = std::max<std::size_t>(max_cols, k);
    max_below = std::max<std::size_t>(max_below, m);
    const int* below = rows_.data() + row_begin_[s] + k;
    for (int p = 0; p < m;) {
      const int t = supernode_of_[below[p]];
      int p_end = p;
      while (p_end < m && below[p_end] < super_[t + 1]) ++p_end;
      max_update = std::max<std::size_t>(max_update, std::size_t(m - p) * (p_end - p));
      p = p_end;
    }
  }
  values_.assign(value_begin_.back(), 0.0);
  diagonal_.assign(n_, 0.0);
  row_position_.assign(n_, 0);
  relative_.assign(max_below, 0);
  run_start_.assign(max_below + 1, 0);
  update_.assign(max_update, 0.0);
  pivot_copy_.assign(max_cols * max_cols, 0.0);
  y_.setZero(n_);
  gathered_.setZero(static_cast<Eigen::Index>(max_below));
}

void SparseCholesky::assemble(const SparseNormalEquations& system, const Eigen::VectorXd* damping) {
  std::fill(values_.begin(), values_.end(), 0.0);
  const std::vector<double>& h = system.values();
  for (std::size_t e = 0; e < h.size(); ++e) values_[entry_target_[e]] += h[e];
  for (int k = 0; k < n_; ++k) {
    const std::size_t target = entry_target_[system.diagonalIndex(perm_[k])];
    if (damping != nullptr) values_[target] += (*damping)[perm_[k]];
    diagonal_[k] = values_[target];
  }
}

Status SparseCholesky::factorize(const SparseNormalEquations& system,
                                 const Eigen::VectorXd* damping) {
  if (super_.empty() || system.dim() != n_) {
    return Status(StatusCode::kFailedPrecondition,
                  "factorize: the system (" + std::to_string(system.dim()) +
                      " scalars) was not analyzed first");
  }
  if (damping != nullptr && damping->size() != n_) {
    return Status(StatusCode::kInvalidArgument,
                  "factorize: damping has " + std::to_string(damping->size()) +
                      " entries, the system " + std::to_string(n_));
  }
  factorized_ = false;
  failed_column_ = -1;
  assemble(system, damping);
  // Right-looking: when supernode s is reached, every descendant has already subtracted its
  // update, so s is factored and then pushes its own update to its ancestors.
  const int num_super = static_cast<int>(super_.size()) - 1;
  for (int s = 0; s < num_super; ++s) {
    CANOPY_RETURN_IF_ERROR(factorSupernode(s));
    updateAncestors(s);
  }
  factorized_ = true;
  return Status::ok();
}

Status SparseCholesky::factorSupernode(int s) {
  const int k = super_[s + 1] - super_[s];
  const int num_rows = row_begin_[s + 1] - row_begin_[s];
  MatrixMap block(values_.data() + value_begin_[s], num_rows, k);
  auto diag = block.topRows(k);
  MatrixMap copy(pivot_copy_.data(), k, k);
  copy = diag;
  // L_ss·L_ssᵀ = H_ss (in place, lower triangle).
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(diag);
  const double* d = diagonal_.data() + super_[s];
  if (llt.info() != Eigen::Success) {
    return pivotFailure(super_[s] + firstFailingPivot(copy, d));
  }
  for (int j = 0; j < k; ++j) {
    const double pivot = diag(j, j);
    if (!(pivot * pivot >= kPivotTolerance * d[j])) return pivotFailure(super_[s] + j);
  }
  if (num_rows == k) return Status::ok();
  // L_below = H_below·L_ss⁻ᵀ.
  auto below = block.bottomRows(num_rows - k);
  diag.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(below);
  return Status::ok();
}

void SparseCholesky::updateAncestors(int s) {
  const int k = super_[s + 1] - super_[s];
  const int num_rows = row_begin_[s + 1] - row_begin_[s];
  const int m = num_rows - k;
  if (m == 0) return;
  const StridedMap below(values_.data() + value_begin_[s] + k, m, k,
                         Eigen::OuterStride<>(num_rows));
  const int* rows = rows_.data() + row_begin_[s] + k;
  // The below-diagonal rows that fall in one ancestor t's columns form a run [p, p_end);
  // t receives rows [p, m) of L_below·L_belowᵀ in those columns (Davis 2006, §9.1).
  for (int p = 0; p < m;) {
    const int t = supernode_of_[rows[p]];
    int p_end = p;
    while (p_end < m && rows[p_end] < super_[t + 1]) ++p_end;
    subtractUpdate(below, rows, p, p_end, t);
    p = p_end;
  }
}

void SparseCholesky::subtractUpdate(const StridedMap& below, const int* rows, int p, int p_end,
                                    int t) {
  const int m = static_cast<int>(below.rows());
  const int num_rows = m - p;
  const int num_cols = p_end - p;
  // C = L_below[p:m]·L_below[p:p_end]ᵀ; its top square is symmetric, so only its lower half.
  MatrixMap C(update_.data(), num_rows, num_cols);
  const auto cols = below.middleRows(p, num_cols);
  C.topRows(num_cols).triangularView<Eigen::Lower>() = cols * cols.transpose();
  if (num_rows > num_cols) {
    C.bottomRows(num_rows - num_cols).noalias() = below.bottomRows(m - p_end) * cols.transpose();
  }
  // Scatter: the rows of s are a subset of the rows of t (the supernodal structure).
  const int t_rows = row_begin_[t + 1] - row_begin_[t];
  const int* t_row = rows_.data() + row_begin_[t];
  for (int q = 0; q < t_rows; ++q) row_position_[t_row[q]] = q;
  for (int r = p; r < m; ++r) relative_[r - p] = row_position_[rows[r]];
  // Rows of s that are consecutive rows of t (a whole variable, often many) form runs;
  // each run of each column is then one vector operation.
  int num_runs = 0;
  for (int r = 0; r < num_rows; ++r) {
    if (r == 0 || relative_[r] != relative_[r - 1] + 1) run_start_[num_runs++] = r;
  }
  run_start_[num_runs] = num_rows;
  double* target = values_.data() + value_begin_[t];
  int first_run = 0;
  for (int c = 0; c < num_cols; ++c) {
    double* column = target + std::size_t(rows[p + c] - super_[t]) * t_rows;
    const double* src = C.data() + std::size_t(c) * num_rows;
    while (run_start_[first_run + 1] <= c) ++first_run;
    for (int run = first_run; run < num_runs; ++run) {
      const int begin = std::max(c, run_start_[run]);
      const int length = run_start_[run + 1] - begin;
      const int offset = relative_[begin];
      Eigen::Map<Eigen::VectorXd>(column + offset, length) -=
          Eigen::Map<const Eigen::VectorXd>(src + begin, length);
    }
  }
}

Status SparseCholesky::pivotFailure(int c) {
  failed_column_ = perm_[c];
  return Status(
      StatusCode::kNotPositiveDefinite,
      "linear system is not positive definite at scalar column " + std::to_string(failed_column_));
}

Status SparseCholesky::solve(const Eigen::VectorXd& b, Eigen::VectorXd* x) {
  if (!factorized_ || b.size() != n_) {
    return Status(StatusCode::kFailedPrecondition,
                  "solve: the right-hand side has " + std::to_string(b.size()) +
                      " entries and the system was not factorized at that size");
  }
  for (int k = 0; k < n_; ++k) y_[k] = b[perm_[k]];
  const int num_super = static_cast<int>(super_.size()) - 1;
  // Forward: L·z = P·b.
  for (int s = 0; s < num_super; ++s) {
    const int k = super_[s + 1] - super_[s];
    const int num_rows = row_begin_[s + 1] - row_begin_[s];
    const int m = num_rows - k;
    const MatrixMap block(values_.data() + value_begin_[s], num_rows, k);
    auto ys = y_.segment(super_[s], k);
    block.topRows(k).triangularView<Eigen::Lower>().solveInPlace(ys);
    if (m == 0) continue;
    auto g = gathered_.head(m);
    g.noalias() = block.bottomRows(m) * ys;
    const int* rows = rows_.data() + row_begin_[s] + k;
    for (int r = 0; r < m; ++r) y_[rows[r]] -= g[r];
  }
  // Backward: Lᵀ·w = z.
  for (int s = num_super - 1; s >= 0; --s) {
    const int k = super_[s + 1] - super_[s];
    const int num_rows = row_begin_[s + 1] - row_begin_[s];
    const int m = num_rows - k;
    const MatrixMap block(values_.data() + value_begin_[s], num_rows, k);
    auto ys = y_.segment(super_[s], k);
    if (m > 0) {
      auto g = gathered_.head(m);
      const int* rows = rows_.data() + row_begin_[s] + k;
      for (int r = 0; r < m; ++r) g[r] = y_[rows[r]];
      ys.noalias() -= block.bottomRows(m).transpose() * g;
    }
    block.topRows(k).triangularView<Eigen::Lower>().transpose().solveInPlace(ys);
  }
  if (x->size() != n_) x->resize(n_);
  for (int k = 0; k < n_; ++k) (*x)[perm_[k]] = y_[k];
  return Status::ok();
}

}  // namespace canopy
