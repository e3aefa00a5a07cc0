// HessianFactor: a linear Gaussian factor in information form,
//   E(δ) = ½ (δᵀ·G·δ - 2·gᵀ·δ + f),
// stored as the symmetric augmented matrix [G g; gᵀ f] over the stacked δ of its keys.
// From a JacobianFactor: G = AᵀA, g = Aᵀb, f = bᵀb (the same quadratic). Smart factors
// (landmark eliminated by a Schur complement) and marginals produce this form.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/graph/key.h"
#include "core/linear/grow_matrix.h"
#include "core/linear/jacobian_factor.h"
#include "core/linear/vector_values.h"

namespace canopy {

class HessianFactor {
 public:
  HessianFactor() = default;
  // Shape the factor for keys with tangent dimensions `dims`; contents unspecified. The
  // storage only grows: any shape up to the largest so far reuses it (a recycled clique's
  // marginal, a factor that relinearizes in place).
  void reset(const std::vector<Key>& keys, const std::vector<int>& dims);
  explicit HessianFactor(const JacobianFactor& jf);
  // G and g over keys of dimensions `dims`, f the constant term. G must be symmetric.
  HessianFactor(const std::vector<Key>& keys, const std::vector<int>& dims,
                const Eigen::MatrixXd& G, const Eigen::VectorXd& g, double f);

  // From the augmented information [G g; gᵀ f] itself (symmetric, Σdims + 1 square).
  HessianFactor(const std::vector<Key>& keys, const std::vector<int>& dims,
                const Eigen::Ref<const Eigen::MatrixXd>& augmented);

  int numKeys() const { return static_cast<int>(keys_.size()); }
  const std::vector<Key>& keys() const { return keys_; }
  Key key(int i) const { return keys_[i]; }
  int dim(int i) const { return offsets_[i + 1] - offsets_[i]; }
  int offset(int i) const { return offsets_[i]; }
  int cols() const { return offsets_.empty() ? 0 : offsets_.back(); }

  // Block (i, j) of G, dim(i) x dim(j).
  Eigen::Block<Eigen::Map<const Eigen::MatrixXd>> G(int i, int j) const {
    return info_.matrix().block(offsets_[i], offsets_[j], dim(i), dim(j));
  }
  Eigen::Block<Eigen::Map<const Eigen::MatrixXd>> g(int i) const {
    return info_.matrix().block(offsets_[i], cols(), dim(i), 1);
  }
  double f() const { return info_.matrix()(cols(), cols()); }
  // [G g; gᵀ f], (cols()+1) x (cols()+1).
  Eigen::Map<const Eigen::MatrixXd> augmentedInformation() const { return info_.matrix(); }
  // Writable [G g; gᵀ f] of the shape reset() gave: the writer keeps it symmetric (both
  // triangles filled).
  Eigen::Map<Eigen::MatrixXd> augmentedInformation() { return info_.matrix(); }

  // Keys missing from `delta` count as δ = 0.
  double error(const VectorValues& delta) const;

  // The same quadratic as the rows [A | b] of a JacobianFactor, ‖A·δ - b‖² = δᵀGδ - 2gᵀδ + f,
  // from the eigendecomposition of [G g; gᵀ f] (positive semidefinite): one row per
  // eigenvalue above 1e-12 of the largest, so at most cols() + 1 rows.
  void toJacobian(JacobianFactor* out) const;

 private:
  void setKeys(const std::vector<Key>& keys, const std::vector<int>& dims);

  std::vector<Key> keys_;
  std::vector<int> offsets_;
  GrowMatrix info_;  // [G g; gᵀ f]
};

}  // namespace canopy
