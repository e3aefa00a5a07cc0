// Test helpers for the fixed-lag smoother and marginalizeLeaves: linear Gaussian factors on
// VectorXd keys written out here, and two references that never touch the library's
// elimination code:
//   - DenseReference: the dense information form H·x = g of a set of keys, to which factors
//     are added and removed, and from which keys are marginalized by an explicit dense
//     Schur complement. For linear factors marginalization is exact, so after any sequence
//     of updates its solution and covariance are the whole truth.
//   - the same class without marginalization is the full-history batch solution.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/graph/factor.h"
#include "core/graph/key.h"
#include "core/graph/values.h"
#include "tests/support/random.h"

namespace canopy::test {

// r = Σᵢ Aᵢ·xᵢ - z, already whitened: error ½‖r‖². Linear, so linearization is exact.
class LinearTestFactor : public NonlinearFactor {
 public:
  LinearTestFactor(std::vector<Key> keys, std::vector<Eigen::MatrixXd> A, Eigen::VectorXd z)
      : NonlinearFactor(keys, NoiseModel::unit(static_cast<int>(z.size()))),
        A_(std::move(A)),
        z_(std::move(z)) {}

  const std::vector<Eigen::MatrixXd>& A() const { return A_; }
  const Eigen::VectorXd& z() const { return z_; }

  Status error(const Values& values, double* error) const override {
    Eigen::VectorXd r;
    CANOPY_RETURN_IF_ERROR(residual(values, &r));
    *error = 0.5 * r.squaredNorm();
    return Status::ok();
  }
  Status linearize(const Values& values, JacobianFactor* out) const override {
    Eigen::VectorXd r;
    CANOPY_RETURN_IF_ERROR(residual(values, &r));
    std::vector<int> dims;
    for (const auto& a : A_) dims.push_back(static_cast<int>(a.cols()));
    out->reset(keys(), dims, static_cast<int>(z_.size()));
    for (std::size_t i = 0; i < A_.size(); ++i) out->A(static_cast<int>(i)) = A_[i];
    out->b() = -r;
    return Status::ok();
  }

 private:
  Status residual(const Values& values, Eigen::VectorXd* r) const {
    *r = -z_;
    for (std::size_t i = 0; i < A_.size(); ++i) {
      const Eigen::VectorXd* x = values.find<Eigen::VectorXd>(keys()[i]);
      if (x == nullptr) return Status(StatusCode::kNotFound, keys()[i].toString() + " missing");
      *r += A_[i] * *x;
    }
    return Status::ok();
  }

  std::vector<Eigen::MatrixXd> A_;
  Eigen::VectorXd z_;
};

// A random well-conditioned linear factor on `keys` with `rows` residuals.
inline std::unique_ptr<LinearTestFactor> randomLinearFactor(std::mt19937& rng,
                                                            const std::vector<Key>& keys,
                                                            const std::vector<int>& dims,
                                                            int rows) {
  std::vector<Eigen::MatrixXd> A;
  for (int d : dims) A.push_back(randomMatrix(rng, rows, d));
  return std::make_unique<LinearTestFactor>(keys, std::move(A), randomVectorX(rng, rows, 3.0));
}

// A prior r = W·(x - z) with a random invertible W (full rank: it determines the key).
inline std::unique_ptr<LinearTestFactor> randomPrior(std::mt19937& rng, Key key, int dim) {
  Eigen::MatrixXd W = randomMatrix(rng, dim, dim, 0.3) + 2.0 * Eigen::MatrixXd::Identity(dim, dim);
  const Eigen::VectorXd z = randomVectorX(rng, dim, 3.0);
  return std::make_unique<LinearTestFactor>(std::vector<Key>{key}, std::vector<Eigen::MatrixXd>{W},
                                            W * z);
}

// A between r = W·(x_b - x_a - z), full rank.
inline std::unique_ptr<LinearTestFactor> randomBetween(std::mt19937& rng, Key a, Key b, int dim) {
  Eigen::MatrixXd W = randomMatrix(rng, dim, dim, 0.3) + 2.0 * Eigen::MatrixXd::Identity(dim, dim);
  const Eigen::VectorXd z = randomVectorX(rng, dim, 1.0);
  return std::make_unique<LinearTestFactor>(std::vector<Key>{a, b},
                                            std::vector<Eigen::MatrixXd>{-W, W}, W * z);
}

// Dense information form over a changing set of keys (see the file comment).
class DenseReference {
 public:
  void addKey(Key key, int dim) {
    ASSERT_EQ(index_.count(key), 0u) << key << " added twice";
    const int n = static_cast<int>(H_.rows());
    index_[key] = {n, dim};
    H_.conservativeResize(n + dim, n + dim);
    H_.rightCols(dim).setZero();
    H_.bottomRows(dim).setZero();
    g_.conservativeResize(n + dim);
    g_.tail(dim).setZero();
    solved_ = false;
  }
  bool has(Key key) const { return index_.count(key) != 0; }
  std::vector<Key> keys() const {
    std::vector<Key> k;
    for (const auto& [key, at] : index_) k.push_back(key);
    return k;
  }

  // sign +1 adds the factor's information, -1 removes it (exact for linear factors).
  void apply(const LinearTestFactor& f, double sign = 1.0) {
    solved_ = false;
    const auto& keys = f.keys();
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const auto [oi, di] = index_.at(keys[i]);
      g_.segment(oi, di) += sign * f.A()[i].transpose() * f.z();
      for (std::size_t j = 0; j < keys.size(); ++j) {
        const auto [oj, dj] = index_.at(keys[j]);
        H_.block(oi, oj, di, dj) += sign * f.A()[i].transpose() * f.A()[j];
      }
    }
  }

  // Dense Schur complement: H ← H_kk - H_km H_mm⁻¹ H_mk, g likewise.
  void marginalize(const std::vector<Key>& marg) {
    solved_ = false;
    std::vector<int> m_idx, k_idx;
    std::map<Key, std::pair<int, int>> kept;
    for (const auto& [key, at] : index_) {
      const bool out = std::find(marg.begin(), marg.end(), key) != marg.end();
      for (int i = 0; i < at.second; ++i) (out ? m_idx : k_idx).push_back(at.first + i);
    }
    const auto pick = [](const Eigen::MatrixXd& M, const std::vector<int>& r,
                         const std::vector<int>& c) {
      Eigen::MatrixXd out(r.size(), c.size());
      for (std::size_t i = 0; i < r.size(); ++i)
        for (std::size_t j = 0; j < c.size(); ++j) out(i, j) = M(r[i], c[j]);
      return out;
    };
    const Eigen::MatrixXd Hmm = pick(H_, m_idx, m_idx);
    const Eigen::MatrixXd Hkm = pick(H_, k_idx, m_idx);
    Eigen::VectorXd gm(m_idx.size()), gk(k_idx.size());
    for (std::size_t i = 0; i < m_idx.size(); ++i) gm[i] = g_[m_idx[i]];
    for (std::size_t i = 0; i < k_idx.size(); ++i) gk[i] = g_[k_idx[i]];
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(Hmm);
    const Eigen::MatrixXd newH = pick(H_, k_idx, k_idx) - Hkm * ldlt.solve(Hkm.transpose());
    const Eigen::VectorXd newg = gk - Hkm * ldlt.solve(gm);
    int n = 0;
    for (const auto& [key, at] : index_) {
      if (std::find(marg.begin(), marg.end(), key) != marg.end()) continue;
      kept[key] = {n, at.second};
      n += at.second;
    }
    index_ = std::move(kept);
    H_ = newH;
    g_ = newg;
  }

  // Removes a key that no factor touches any more (its rows of H and g must be zero).
  void drop(Key key) {
    const auto [o, d] = index_.at(key);
    EXPECT_LT(H_.middleRows(o, d).cwiseAbs().maxCoeff(), 1e-9) << key << " still has information";
    const int n = static_cast<int>(H_.rows());
    Eigen::MatrixXd H(n - d, n - d);
    H.topLeftCorner(o, o) = H_.topLeftCorner(o, o);
    H.topRightCorner(o, n - o - d) = H_.topRightCorner(o, n - o - d);
    H.bottomLeftCorner(n - o - d, o) = H_.bottomLeftCorner(n - o - d, o);
    H.bottomRightCorner(n - o - d, n - o - d) = H_.bottomRightCorner(n - o - d, n - o - d);
    Eigen::VectorXd g(n - d);
    g << g_.head(o), g_.tail(n - o - d);
    H_ = H;
    g_ = g;
    index_.erase(key);
    for (auto& [k, at] : index_) {
      if (at.first > o) at.first -= d;
    }
    solved_ = false;
  }

  // Solution and covariance (H⁻¹ blocks) of one key; H must be positive definite.
  Eigen::VectorXd solution(Key key) const {
    solve();
    const auto [o, d] = index_.at(key);
    return x_.segment(o, d);
  }
  Eigen::MatrixXd covariance(Key key) const {
    solve();
    const auto [o, d] = index_.at(key);
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(H_.rows(), d);
    E.middleRows(o, d).setIdentity();
    return llt_.solve(E).middleRows(o, d);
  }
  // The joint covariance of `keys`, blocks in that order.
  Eigen::MatrixXd jointCovariance(const std::vector<Key>& keys) const {
    solve();
    int n = 0;
    for (Key k : keys) n += index_.at(k).second;
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(H_.rows(), n);
    int c = 0;
    for (Key k : keys) {
      E.block(index_.at(k).first, c, index_.at(k).second, index_.at(k).second).setIdentity();
      c += index_.at(k).second;
    }
    return E.transpose() * llt_.solve(E);
  }
  // The information matrix over `keys` (in that order) of the current problem.
  Eigen::MatrixXd information(const std::vector<Key>& keys) const {
    int n = 0;
    for (Key k : keys) n += index_.at(k).second;
    Eigen::MatrixXd out(n, n);
    int r = 0;
    for (Key a : keys) {
      int c = 0;
      for (Key b : keys) {
        out.block(r, c, index_.at(a).second, index_.at(b).second) = H_.block(
            index_.at(a).first, index_.at(b).first, index_.at(a).second, index_.at(b).second);
        c += index_.at(b).second;
      }
      r += index_.at(a).second;
    }
    return out;
  }

 private:
  void solve() const {
    if (solved_) return;
    llt_.compute(H_);
    EXPECT_EQ(llt_.info(), Eigen::Success) << "reference problem not positive definite";
    x_ = llt_.solve(g_);
    solved_ = true;
  }

  std::map<Key, std::pair<int, int>> index_;  // key -> (offset, dim)
  Eigen::MatrixXd H_;
  Eigen::VectorXd g_;
  mutable bool solved_ = false;
  mutable Eigen::VectorXd x_;
  mutable Eigen::LLT<Eigen::MatrixXd> llt_;
};

// Largest |a - b| over the entries, scaled by max(1, |b|∞).
inline double relativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

}  // namespace canopy::test
