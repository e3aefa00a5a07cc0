#include "core/linear/sparse_cholesky.h"

#include <cholmod.h>

#include <string>
#include <vector>

#include "core/common/check.h"

namespace canopy {

struct SparseCholesky::Impl {
  cholmod_common common;
  cholmod_factor* L = nullptr;
  std::vector<double> damped;  // values with damping added to the diagonal
  int n = 0;

  Impl() {
    cholmod_start(&common);
    common.print = 0;  // report through Status, never print
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_NATURAL;
    common.postorder = 1;
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.final_ll = 0;
  }
  ~Impl() {
    if (L != nullptr) cholmod_free_factor(&L, &common);
    cholmod_finish(&common);
  }

  // A cholmod_sparse header over the system's arrays (no copy).
  cholmod_sparse view(const SparseNormalEquations& s, const double* values) const {
    cholmod_sparse A{};
    A.nrow = A.ncol = static_cast<size_t>(s.dim());
    A.nzmax = s.rowIdx().size();
    A.p = const_cast<int*>(s.colPtr().data());
    A.i = const_cast<int*>(s.rowIdx().data());
    A.x = const_cast<double*>(values);
    A.stype = 1;  // upper triangle
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
  }
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;

Status SparseCholesky::analyze(const SparseNormalEquations& system) {
  if (impl_->L != nullptr) cholmod_free_factor(&impl_->L, &impl_->common);
  impl_->n = system.dim();
  if (impl_->n == 0) return Status(StatusCode::kInvalidArgument, "empty linear system");
  cholmod_sparse A = impl_->view(system, system.values().data());
  impl_->L = cholmod_analyze(&A, &impl_->common);
  if (impl_->L == nullptr) {
    return Status(StatusCode::kFailedPrecondition,
                  "CHOLMOD analysis failed with status " + std::to_string(impl_->common.status));
  }
  return Status::ok();
}

Status SparseCholesky::factorize(const SparseNormalEquations& system,
                                 const Eigen::VectorXd* damping) {
  if (impl_->L == nullptr || system.dim() != impl_->n) {
    return Status(StatusCode::kFailedPrecondition,
                  "factorize: the system (" + std::to_string(system.dim()) +
                      " scalars) was not analyzed first");
  }
  const double* values = system.values().data();
  if (damping != nullptr) {
    if (damping->size() != impl_->n) {
      return Status(StatusCode::kInvalidArgument,
                    "factorize: damping has " + std::to_string(damping->size()) +
                        " entries, the system " + std::to_string(impl_->n));
    }
    impl_->damped = system.values();
    for (int s = 0; s < impl_->n; ++s) impl_->damped[system.diagonalIndex(s)] += (*damping)[s];
    values = impl_->damped.data();
  }
  cholmod_sparse A = impl_->view(system, values);
  failed_column_ = -1;
  const int ok = cholmod_factorize(&A, impl_->L, &impl_->common);
  if (ok == 0 || impl_->common.status < CHOLMOD_OK) {
    return Status(StatusCode::kFailedPrecondition, "CHOLMOD factorization failed with status " +
                                                       std::to_string(impl_->common.status));
  }
  if (impl_->L->minor < impl_->L->n) {
    // L->minor is in the permuted (postordered) numbering; map it back.
    const int* perm = static_cast<const int*>(impl_->L->Perm);
    const int k = static_cast<int>(impl_->L->minor);
    failed_column_ = perm != nullptr ? perm[k] : k;
    return Status(StatusCode::kNotPositiveDefinite,
                  "linear system is not positive definite at scalar column " +
                      std::to_string(failed_column_));
  }
  return Status::ok();
}

Status SparseCholesky::solve(const Eigen::VectorXd& b, Eigen::VectorXd* x) {
  if (impl_->L == nullptr || b.size() != impl_->n) {
    return Status(StatusCode::kFailedPrecondition,
                  "solve: the right-hand side has " + std::to_string(b.size()) +
                      " entries and the system was not factorized at that size");
  }
  cholmod_dense B{};
  B.nrow = static_cast<size_t>(impl_->n);
  B.ncol = 1;
  B.nzmax = B.nrow;
  B.d = B.nrow;
  B.x = const_cast<double*>(b.data());
  B.xtype = CHOLMOD_REAL;
  B.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* X = cholmod_solve(CHOLMOD_A, impl_->L, &B, &impl_->common);
  if (X == nullptr) {
    return Status(StatusCode::kFailedPrecondition,
                  "CHOLMOD solve failed with status " + std::to_string(impl_->common.status));
  }
  *x = Eigen::Map<const Eigen::VectorXd>(static_cast<const double*>(X->x), impl_->n);
  cholmod_free_dense(&X, &impl_->common);
  return Status::ok();
}

double SparseCholesky::factorNonZeros() const {
  return impl_->L != nullptr ? impl_->common.lnz : 0.0;
}

}  // namespace canopy
