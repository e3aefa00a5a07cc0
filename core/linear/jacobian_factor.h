// JacobianFactor: a linear Gaussian factor ½‖Σᵢ Aᵢ·δᵢ - b‖² on the tangent updates δᵢ of
// its keys, already whitened. Stored as one column-major matrix [A₁ … Aₙ | b], so that a
// nonlinear factor linearizes straight into it and re-linearizing at the same size does
// not allocate. For a nonlinear factor with whitened residual r(x ⊞ δ) ≈ r + J·δ, A = J and
// b = -r.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/common/check.h"
#include "core/graph/key.h"
#include "core/linear/vector_values.h"

namespace canopy {

class JacobianFactor {
 public:
  JacobianFactor() = default;
  // Shape the factor for keys with tangent dimensions `dims` and `rows` residual rows.
  // Contents are left unspecified; reuses storage when the shape is unchanged.
  void reset(const std::vector<Key>& keys, const std::vector<int>& dims, int rows);

  int numKeys() const { return static_cast<int>(keys_.size()); }
  const std::vector<Key>& keys() const { return keys_; }
  Key key(int i) const { return keys_[i]; }
  int dim(int i) const { return offsets_[i + 1] - offsets_[i]; }
  int offset(int i) const { return offsets_[i]; }
  int rows() const { return static_cast<int>(Ab_.rows()); }
  // Total tangent dimension Σ dim(i): the number of columns of A.
  int cols() const { return offsets_.empty() ? 0 : offsets_.back(); }

  Eigen::Block<Eigen::MatrixXd> A(int i) { return Ab_.block(0, offsets_[i], rows(), dim(i)); }
  Eigen::Block<const Eigen::MatrixXd> A(int i) const {
    return Ab_.block(0, offsets_[i], rows(), dim(i));
  }
  Eigen::Block<Eigen::MatrixXd, Eigen::Dynamic, 1, true> b() { return Ab_.col(cols()); }
  Eigen::Block<const Eigen::MatrixXd, Eigen::Dynamic, 1, true> b() const { return Ab_.col(cols()); }
  // [A | b], rows() x (cols() + 1).
  Eigen::MatrixXd& matrix() { return Ab_; }
  const Eigen::MatrixXd& matrix() const { return Ab_; }

  // ½‖A·δ - b‖²; keys missing from `delta` count as δ = 0.
  double error(const VectorValues& delta) const;

 private:
  std::vector<Key> keys_;
  std::vector<int> offsets_;  // numKeys() + 1 entries; offsets_[i] = column of A(i)
  Eigen::MatrixXd Ab_;
};

}  // namespace canopy
