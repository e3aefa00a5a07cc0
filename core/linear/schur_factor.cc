#include "core/linear/schur_factor.h"

#include <algorithm>

#include "core/common/check.h"
#include "core/common/grow_capacity.h"

namespace canopy {

void SchurFactor::reset(const std::vector<Key>& keys, const std::vector<int>& dims) {
  CANOPY_CHECK(keys.size() == dims.size()) << keys.size() << " keys but " << dims.size() << " dims";
  assignGrowing(keys, &keys_);
  assignGrowing(dims, &dims_);
  offsets_.reserve(grownSize(offsets_.capacity(), keys.size() + 1));
  offsets_.resize(keys.size() + 1);
  offsets_[0] = 0;
  int max_dim = 0;
  for (std::size_t i = 0; i < dims.size(); ++i) {
    offsets_[i + 1] = offsets_[i] + dims[i];
    max_dim = std::max(max_dim, dims[i]);
  }
  const Eigen::Index n = cols();
  if (D_.rows() < n || D_.cols() < max_dim) {
    D_.resize(grownSize(D_.rows(), n), std::max<Eigen::Index>(D_.cols(), max_dim));
  }
  if (d_.size() < n) d_.resize(grownSize(d_.size(), n));
  if (U_.rows() < n + 1) U_.resize(grownSize(U_.rows(), n + 1), kRank);
}

void SchurFactor::setZero() {
  D_.topRows(cols()).setZero();
  d_.head(cols()).setZero();
  c_ = 0.0;
  U_.topRows(cols() + 1).setZero();
}

void SchurFactor::toHessian(HessianFactor* out) const {
  out->reset(keys_, dims_);
  Eigen::Map<Eigen::MatrixXd> info = out->augmentedInformation();
  const int n = cols();
  info.noalias() = -U() * U().transpose();
  for (int i = 0; i < numKeys(); ++i) {
    info.block(offsets_[i], offsets_[i], dim(i), dim(i)) += D(i);
    info.block(offsets_[i], n, dim(i), 1) += d(i);
    info.block(n, offsets_[i], 1, dim(i)) += d(i).transpose();
  }
  info(n, n) += c_;
}

}  // namespace canopy
