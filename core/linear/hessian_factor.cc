#include "core/linear/hessian_factor.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/common/check.h"
#include "core/common/grow_capacity.h"

namespace canopy {

void HessianFactor::setKeys(const std::vector<Key>& keys, const std::vector<int>& dims) {
  CANOPY_CHECK(keys.size() == dims.size()) << keys.size() << " keys but " << dims.size() << " dims";
  assignGrowing(keys, &keys_);  // headroom: a recycled clique's marginal often grows a little
  offsets_.reserve(grownSize(offsets_.capacity(), keys.size() + 1));
  offsets_.resize(keys.size() + 1);
  offsets_[0] = 0;
  for (std::size_t i = 0; i < dims.size(); ++i) offsets_[i + 1] = offsets_[i] + dims[i];
}

void HessianFactor::reset(const std::vector<Key>& keys, const std::vector<int>& dims) {
  setKeys(keys, dims);
  info_.reshape(cols() + 1, cols() + 1);
}

HessianFactor::HessianFactor(const JacobianFactor& jf) {
  std::vector<int> dims(jf.numKeys());
  for (int i = 0; i < jf.numKeys(); ++i) dims[i] = jf.dim(i);
  setKeys(jf.keys(), dims);
  const int n = cols() + 1;
  info_.reshape(n, n);
  Eigen::Map<Eigen::MatrixXd> info = info_.matrix();
  // [A b]ᵀ[A b] = [AᵀA Aᵀb; bᵀA bᵀb]: one symmetric rank update of the whole matrix.
  info.setZero();
  info.selfadjointView<Eigen::Upper>().rankUpdate(jf.matrix().transpose());
  info.triangularView<Eigen::StrictlyLower>() = info.transpose();
}

HessianFactor::HessianFactor(const std::vector<Key>& keys, const std::vector<int>& dims,
                             const Eigen::MatrixXd& G, const Eigen::VectorXd& g, double f) {
  setKeys(keys, dims);
  const int n = cols();
  CANOPY_CHECK(G.rows() == n && G.cols() == n && g.size() == n)
      << "HessianFactor: G is " << G.rows() << "x" << G.cols() << ", g has " << g.size()
      << " entries, keys span " << n;
  info_.reshape(n + 1, n + 1);
  Eigen::Map<Eigen::MatrixXd> info = info_.matrix();
  info.topLeftCorner(n, n) = G;
  info.topRightCorner(n, 1) = g;
  info.bottomLeftCorner(1, n) = g.transpose();
  info(n, n) = f;
}

HessianFactor::HessianFactor(const std::vector<Key>& keys, const std::vector<int>& dims,
                             const Eigen::Ref<const Eigen::MatrixXd>& augmented) {
  setKeys(keys, dims);
  CANOPY_CHECK(augmented.rows() == cols() + 1 && augmented.cols() == cols() + 1)
      << "HessianFactor: augmented information is " << augmented.rows() << "x" << augmented.cols()
      << ", keys span " << cols();
  info_.reshape(augmented.rows(), augmented.cols());
  info_.matrix() = augmented;
}

void HessianFactor::toJacobian(JacobianFactor* out) const {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(info_.matrix());
  const Eigen::VectorXd& lambda = es.eigenvalues();
  const double tol = 1e-12 * std::max(1.0, lambda.cwiseAbs().maxCoeff());
  int rows = 0;
  for (int i = 0; i < lambda.size(); ++i) rows += lambda[i] > tol ? 1 : 0;
  std::vector<int> dims(keys_.size());
  for (int i = 0; i < numKeys(); ++i) dims[i] = dim(i);
  out->reset(keys_, dims, rows);
  int r = 0;
  for (int i = 0; i < lambda.size(); ++i) {
    if (lambda[i] > tol) {
      out->matrix().row(r++) = std::sqrt(lambda[i]) * es.eigenvectors().col(i).transpose();
    }
  }
}

double HessianFactor::error(const VectorValues& delta) const {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(cols());
  for (int i = 0; i < numKeys(); ++i) {
    if (const Eigen::VectorXd* d = delta.find(keys_[i])) {
      CANOPY_CHECK(d->size() == dim(i)) << "delta of " << keys_[i] << " has size " << d->size();
      x.segment(offsets_[i], dim(i)) = *d;
    }
  }
  const int n = cols();
  const auto info = info_.matrix();
  const double quad = x.dot(info.topLeftCorner(n, n) * x);
  return 0.5 * (quad - 2.0 * x.dot(info.topRightCorner(n, 1).col(0)) + f());
}

}  // namespace canopy
