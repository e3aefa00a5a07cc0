// Dense elimination of one clique of the Bayes tree (seed §C.27; Kaess et al. 2012 §3).
//
// The clique's variables are its frontals F followed by its separator S. Every factor that
// is gathered into the clique (linearized original factors, and the marginals passed up by
// its children) lies on these variables. Elimination produces
//   - the conditional p(F | S) as R_FF·δ_F + R_FS·δ_S = d, with R_FF upper triangular,
//     stored as the F x (F + S + 1) matrix [R_FF R_FS | d], and
//   - the marginal factor on S that is passed to the parent.
// Cholesky forms the augmented Hessian [H h; hᵀ c] of the gathered factors and factors its
// frontal block in place (partial Cholesky); SchurFactors are added in their factored form
// (their block diagonals, then one symmetric rank update with all their low-rank parts); the marginal is the Schur complement, a
// HessianFactor. QR stacks the whitened Jacobians [A | b] and triangularizes them with
// Householder reflections; the marginal is the remaining rows, a JacobianFactor. Both give
// the same conditional up to the signs of R's rows.
#pragma once

#include <Eigen/Core>
#include <variant>
#include <vector>

#include "core/common/status.h"
#include "core/graph/key.h"
#include "core/linear/grow_matrix.h"
#include "core/linear/hessian_factor.h"
#include "core/linear/jacobian_factor.h"
#include "core/linear/schur_factor.h"

namespace canopy {

// A factor gathered into a clique: exactly one of the three pointers is set.
struct GatheredFactor {
  const JacobianFactor* jacobian = nullptr;
  const HessianFactor* hessian = nullptr;
  const SchurFactor* schur = nullptr;
  const std::vector<Key>& keys() const {
    if (jacobian != nullptr) return jacobian->keys();
    return hessian != nullptr ? hessian->keys() : schur->keys();
  }
};

// The marginal a clique passes to its parent (none for a root).
using CliqueMarginal = std::variant<std::monostate, JacobianFactor, HessianFactor>;
// As a GatheredFactor; the marginal must not be empty.
GatheredFactor gathered(const CliqueMarginal& marginal);

enum class Factorization { kCholesky, kQr };

struct CliqueLayout {
  std::vector<Key> keys;     // frontals, then separator
  std::vector<int> offsets;  // keys.size() + 1 scalar offsets
  int num_frontals = 0;

  int frontalDim() const { return offsets[num_frontals]; }
  int dim() const { return offsets.back(); }
  int separatorDim() const { return dim() - frontalDim(); }
  // Position of `key` in keys, or -1.
  int find(Key key) const;
};

// Eliminates the frontals of `layout` from `factors` (each on a subset of layout.keys).
// On success *conditional is [R_FF R_FS | d] (in its own storage, which only grows) and
// *marginal the factor on the separator (HessianFactor for Cholesky, JacobianFactor for QR;
// std::monostate if the separator is empty); a HessianFactor already in *marginal is
// overwritten in place, keeping its storage.
// On failure both are unspecified.
// kNotPositiveDefinite names the first frontal key whose pivot is not positive: the
// gathered factors do not determine it.
Status eliminateClique(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors,
                       Factorization factorization, GrowMatrix* conditional,
                       CliqueMarginal* marginal);

}  // namespace canopy
