#include "core/linear/jacobian_factor.h"

namespace canopy {

void JacobianFactor::reset(const std::vector<Key>& keys, const std::vector<int>& dims, int rows) {
  CANOPY_CHECK(keys.size() == dims.size()) << keys.size() << " keys but " << dims.size() << " dims";
  keys_ = keys;
  offsets_.resize(keys.size() + 1);
  offsets_[0] = 0;
  for (std::size_t i = 0; i < dims.size(); ++i) offsets_[i + 1] = offsets_[i] + dims[i];
  Ab_.resize(rows, offsets_.back() + 1);
}

double JacobianFactor::error(const VectorValues& delta) const {
  Eigen::VectorXd e = -b();
  for (int i = 0; i < numKeys(); ++i) {
    if (const Eigen::VectorXd* d = delta.find(keys_[i])) {
      CANOPY_CHECK(d->size() == dim(i)) << "delta of " << keys_[i] << " has size " << d->size();
      e.noalias() += A(i) * *d;
    }
  }
  return 0.5 * e.squaredNorm();
}

}  // namespace canopy
