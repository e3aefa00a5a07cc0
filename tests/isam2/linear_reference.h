// Test helpers for the iSAM2 suite: linear Gaussian factors on VectorXd variables written
// out independently of the library, their normal equations assembled here (dense or with
// Eigen's sparse Cholesky), and a random stream of updates (new variables and factors, loop
// closures, removals, constraint groups) that keeps the problem well posed.
//
// Every factor is r = W·(M·x - z) with WᵀW = Λ: a prior (M·x = x_k) or a between
// (M·x = x_b - x_a). The least-squares solution is H·x = g with H = Σ MᵀΛM, g = Σ MᵀΛz, and
// the Gauss-Newton system in the tangent at θ is H·δ = g - H·θ.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <set>
#include <unordered_map>
#include <vector>

#include "core/bayes_tree/bayes_tree.h"
#include "core/graph/factor_graph.h"
#include "core/graph/key.h"
#include "core/graph/noise_model.h"
#include "core/graph/values.h"
#include "core/graph/vector_factors.h"
#include "core/isam2/isam2.h"
#include "tests/support/random.h"

namespace canopy::test {

struct LinearSpec {
  std::vector<Key> keys;  // {k} for a prior, {a, b} for a between
  Eigen::VectorXd z;
  Eigen::MatrixXd info;   // Λ, symmetric positive definite

  bool isPrior() const { return keys.size() == 1; }
  std::unique_ptr<NonlinearFactor> make() const {
    NoiseModel noise = NoiseModel::fromInformation(info).value();
    if (isPrior()) return std::make_unique<VectorPriorFactor>(keys[0], z, std::move(noise));
    return std::make_unique<VectorBetweenFactor>(keys[0], keys[1], z, std::move(noise));
  }
};

inline Eigen::VectorXd valueOf(const Values& values, Key key) {
  const Eigen::VectorXd* v = values.find<Eigen::VectorXd>(key);
  EXPECT_NE(v, nullptr) << key << " missing from the values";
  return v != nullptr ? *v : Eigen::VectorXd();
}

// The normal equations of a set of LinearSpecs over the keys they touch (sorted).
class LinearReference {
 public:
  LinearReference(const std::vector<const LinearSpec*>& specs, const std::map<Key, int>& dims) {
    for (const LinearSpec* s : specs) {
      for (Key k : s->keys) offset_.emplace(k, 0);
    }
    int n = 0;
    for (auto& [key, off] : offset_) {
      off = n;
      keys_.push_back(key);
      n += dims.at(key);
      dim_[key] = dims.at(key);
    }
    n_ = n;
    g_ = Eigen::VectorXd::Zero(n);
    std::vector<Eigen::Triplet<double>> trip;
    auto addBlock = [&](Key r, Key c, const Eigen::MatrixXd& M) {
      for (int j = 0; j < M.cols(); ++j)
        for (int i = 0; i < M.rows(); ++i) trip.emplace_back(offset_[r] + i, offset_[c] + j, M(i, j));
    };
    for (const LinearSpec* s : specs) {
      const Eigen::VectorXd Lz = s->info * s->z;
      if (s->isPrior()) {
        addBlock(s->keys[0], s->keys[0], s->info);
        g_.segment(offset_[s->keys[0]], Lz.size()) += Lz;
      } else {
        const Key a = s->keys[0], b = s->keys[1];
        addBlock(a, a, s->info);
        addBlock(b, b, s->info);
        addBlock(a, b, -s->info);
        addBlock(b, a, -s->info);
        g_.segment(offset_[a], Lz.size()) -= Lz;
        g_.segment(offset_[b], Lz.size()) += Lz;
      }
    }
    H_.resize(n, n);
    H_.setFromTriplets(trip.begin(), trip.end());
    llt_.compute(H_);
    EXPECT_EQ(llt_.info(), Eigen::Success) << "the reference problem is not well posed";
    x_ = llt_.solve(g_);
  }

  const std::vector<Key>& keys() const { return keys_; }
  int dim() const { return n_; }
  int offset(Key k) const { return offset_.at(k); }
  int dim(Key k) const { return dim_.at(k); }
  bool has(Key k) const { return offset_.count(k) != 0; }
  const Eigen::MatrixXd& denseH() const {
    if (dense_H_.rows() != n_) dense_H_ = Eigen::MatrixXd(H_);
    return dense_H_;
  }
  const Eigen::VectorXd& g() const { return g_; }
  // The least-squares solution of `key`.
  Eigen::VectorXd solution(Key k) const { return x_.segment(offset(k), dim(k)); }
  // Block (k, k) of H⁻¹ (small problems invert H once, large ones solve per key).
  Eigen::MatrixXd covariance(Key k) const {
    if (n_ <= kDenseInverseMax) {
      if (inverse_.rows() != n_) {
        inverse_ = llt_.solve(Eigen::MatrixXd::Identity(n_, n_));
      }
      return inverse_.block(offset(k), offset(k), dim(k), dim(k));
    }
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n_, dim(k));
    E.middleRows(offset(k), dim(k)).setIdentity();
    const Eigen::MatrixXd X = llt_.solve(E);
    return X.middleRows(offset(k), dim(k));
  }
  // θ stacked in this reference's order.
  Eigen::VectorXd stack(const Values& theta) const {
    Eigen::VectorXd v(n_);
    for (Key k : keys_) v.segment(offset(k), dim(k)) = valueOf(theta, k);
    return v;
  }

 private:
  std::map<Key, int> offset_;
  std::map<Key, int> dim_;
  std::vector<Key> keys_;
  int n_ = 0;
  Eigen::SparseMatrix<double> H_;
  Eigen::VectorXd g_;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt_;
  Eigen::VectorXd x_;
  static constexpr int kDenseInverseMax = 600;
  mutable Eigen::MatrixXd inverse_;
  mutable Eigen::MatrixXd dense_H_;
};

// Σ over the cliques of Cᵀ·C, C = [R_FF R_FS | d], scattered into a variable order given by
// `offsets` (key → first scalar index) over `n` scalars: an (n+1)x(n+1) matrix whose top-left
// n x n block must be the Hessian H of the linearization at θ and whose last column must
// hold its gradient Aᵀb.
inline Eigen::MatrixXd treeAugmentedHessian(const BayesTree& tree, const std::map<Key, int>& offsets, int n) {
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n + 1, n + 1);
  for (const Clique* c : tree.cliquesTopDown()) {
    const CliqueLayout& L = c->layout;
    // Scalar index of every column of C.
    std::vector<int> idx;
    for (std::size_t k = 0; k < L.keys.size(); ++k) {
      for (int d = 0; d < L.offsets[k + 1] - L.offsets[k]; ++d) idx.push_back(offsets.at(L.keys[k]) + d);
    }
    idx.push_back(n);
    const Eigen::MatrixXd CtC = c->conditional.matrix().transpose() * c->conditional.matrix();
    for (std::size_t i = 0; i < idx.size(); ++i)
      for (std::size_t j = 0; j < idx.size(); ++j) W(idx[i], idx[j]) += CtC(i, j);
  }
  return W;
}

// The same in a LinearReference's order: the gradient column must be g - H·θ.
inline Eigen::MatrixXd treeAugmentedHessian(const BayesTree& tree, const LinearReference& ref) {
  std::map<Key, int> offsets;
  for (Key k : ref.keys()) offsets[k] = ref.offset(k);
  return treeAugmentedHessian(tree, offsets, ref.dim());
}

inline double maxAbs(const Eigen::MatrixXd& M) { return M.size() == 0 ? 0.0 : M.cwiseAbs().maxCoeff(); }

// A random stream of linear updates on variables Key('v', i) of dimension 3 or 6.
struct LinearStreamOptions {
  int max_new_variables = 3;     // per update, 0..max
  double p_no_new = 0.15;        // an update with no new variable
  double p_prior = 0.3;          // a new variable gets a prior
  double p_second_link = 0.3;    // a new variable gets a second between (a loop)
  double p_loop = 0.3;           // between factors among old variables
  double p_remove = 0.3;         // removals of live factors
  double p_constrain = 0.3;      // constraint groups on random keys
  int odometry_window = 5;       // a new variable links to one of the last few of its dim
  double initial_scale = 10.0;   // initial values, uniform in ±scale
};

struct LinearUpdate {
  std::vector<int> new_ids;      // ids of the new factors, in the order they are added
  std::vector<int> removed_ids;  // ids of live factors to remove
  Values new_values;
  std::unordered_map<Key, int> constrained;
};

class LinearStream {
 public:
  LinearStream(std::mt19937* rng, LinearStreamOptions options) : rng_(rng), o_(options) {}

  // Draws the next update; the caller applies it with apply() once per solver and then
  // calls commit(). Keeps every connected component anchored by a prior and every variable
  // with at least one factor.
  LinearUpdate next() {
    LinearUpdate u;
    std::vector<Key> fresh;
    const int num_new =
        uniform01(*rng_) < o_.p_no_new ? 0 : 1 + static_cast<int>((*rng_)() % o_.max_new_variables);
    for (int i = 0; i < num_new; ++i) {
      const Key k('v', next_index_++);
      const int d = (*rng_)() % 2 == 0 ? 3 : 6;
      dims_[k] = d;
      EXPECT_TRUE(u.new_values.insert(k, randomVectorX(*rng_, d, o_.initial_scale)).isOk());
      std::vector<Key>& same = by_dim_[d];
      bool anchored = false;
      if (!same.empty()) {
        const int w = std::min<int>(o_.odometry_window, static_cast<int>(same.size()));
        const Key other = same[same.size() - 1 - (*rng_)() % w];
        u.new_ids.push_back(addSpec(randomBetween(other, k)));
      } else {
        anchored = true;
        u.new_ids.push_back(addSpec(randomPrior(k)));
      }
      if (!anchored && uniform01(*rng_) < o_.p_prior) u.new_ids.push_back(addSpec(randomPrior(k)));
      if (same.size() >= 2 && uniform01(*rng_) < o_.p_second_link) {
        const Key other = same[(*rng_)() % same.size()];
        u.new_ids.push_back(addSpec(randomBetween(k, other)));
      }
      same.push_back(k);
      variables_.push_back(k);
      fresh.push_back(k);
    }
    if (uniform01(*rng_) < o_.p_loop) {
      const int loops = 1 + (*rng_)() % 2;
      for (int l = 0; l < loops; ++l) {
        const int d = (*rng_)() % 2 == 0 ? 3 : 6;
        const std::vector<Key>& same = by_dim_[d];
        if (same.size() < 2) continue;
        const Key a = same[(*rng_)() % same.size()];
        const Key b = same[(*rng_)() % same.size()];
        if (a == b) continue;
        u.new_ids.push_back(addSpec(randomBetween(a, b)));
      }
    }
    if (uniform01(*rng_) < o_.p_remove && !live_.empty()) {
      const int removals = 1 + (*rng_)() % 2;
      std::vector<int> ids(live_.begin(), live_.end());
      for (int r = 0; r < removals; ++r) {
        const int id = ids[(*rng_)() % ids.size()];
        if (std::find(u.removed_ids.begin(), u.removed_ids.end(), id) != u.removed_ids.end()) continue;
        std::vector<int> removed = u.removed_ids;
        removed.push_back(id);
        if (wellPosedWithout(removed, u.new_ids)) u.removed_ids.push_back(id);
      }
    }
    if (uniform01(*rng_) < o_.p_constrain && !variables_.empty()) {
      const int count = 1 + (*rng_)() % 4;
      for (int c = 0; c < count; ++c) {
        const Key k = variables_[(*rng_)() % variables_.size()];
        u.constrained[k] = static_cast<int>((*rng_)() % 3);
      }
      if (!fresh.empty()) u.constrained[fresh.front()] = 0;
    }
    return u;
  }

  // A fresh factor graph holding the update's new factors (one per solver it is fed to).
  FactorGraph graphOf(const LinearUpdate& u) const {
    FactorGraph g;
    for (int id : u.new_ids) g.add(specs_.at(id).make());
    return g;
  }

  void commit(const LinearUpdate& u) {
    for (int id : u.removed_ids) live_.erase(id);
    for (int id : u.new_ids) live_.insert(id);
  }

  const LinearSpec& spec(int id) const { return specs_.at(id); }
  const std::set<int>& live() const { return live_; }
  const std::map<Key, int>& dims() const { return dims_; }
  const std::vector<Key>& variables() const { return variables_; }

  std::vector<const LinearSpec*> liveSpecs() const {
    std::vector<const LinearSpec*> out;
    for (int id : live_) out.push_back(&specs_.at(id));
    return out;
  }

  // For hand-written updates: a factor (live after commit()) and variables.
  int registerSpec(LinearSpec s) { return addSpec(std::move(s)); }
  void registerVariable(Key k, int dim) {
    dims_[k] = dim;
    by_dim_[dim].push_back(k);
    variables_.push_back(k);
  }
  // A variable left without factors (an unused key of the solver).
  void forgetVariable(Key k) {
    auto& same = by_dim_[dims_.at(k)];
    same.erase(std::remove(same.begin(), same.end(), k), same.end());
    variables_.erase(std::remove(variables_.begin(), variables_.end(), k), variables_.end());
  }
  LinearSpec randomPrior(Key k) {
    const int d = dims_.at(k);
    return LinearSpec{{k}, randomVectorX(*rng_, d, 3.0), randomSpd(*rng_, d)};
  }
  LinearSpec randomBetween(Key a, Key b) {
    const int d = dims_.at(a);
    return LinearSpec{{a, b}, randomVectorX(*rng_, d, 2.0), randomSpd(*rng_, d)};
  }

  // Union-find over the live factors minus `removed`, plus `added`: every variable keeps a
  // factor and every component keeps a prior.
  bool wellPosedWithout(const std::vector<int>& removed, const std::vector<int>& added) const {
    std::map<Key, Key> parent;
    std::function<Key(Key)> find = [&](Key k) {
      while (parent[k] != k) k = parent[k] = parent[parent[k]];
      return k;
    };
    std::vector<int> ids;
    for (int id : live_) {
      if (std::find(removed.begin(), removed.end(), id) == removed.end()) ids.push_back(id);
    }
    ids.insert(ids.end(), added.begin(), added.end());
    for (int id : ids) {
      for (Key k : specs_.at(id).keys) parent.emplace(k, k);
    }
    for (int id : ids) {
      const LinearSpec& s = specs_.at(id);
      if (!s.isPrior()) parent[find(s.keys[0])] = find(s.keys[1]);
    }
    std::set<Key> anchored;
    for (int id : ids) {
      if (specs_.at(id).isPrior()) anchored.insert(find(specs_.at(id).keys[0]));
    }
    for (Key k : variables_) {
      if (parent.count(k) == 0) return false;  // would lose its last factor
      if (anchored.count(find(k)) == 0) return false;
    }
    return true;
  }

 private:
  int addSpec(LinearSpec s) {
    const int id = static_cast<int>(specs_.size());
    specs_.emplace(id, std::move(s));
    return id;
  }

  std::mt19937* rng_;
  LinearStreamOptions o_;
  std::map<int, LinearSpec> specs_;
  std::set<int> live_;
  std::map<Key, int> dims_;
  std::map<int, std::vector<Key>> by_dim_;
  std::vector<Key> variables_;
  std::uint64_t next_index_ = 0;
};

// Applies an update to one solver whose live factors sit in `slots` (id → slot); records
// the new slots. Returns the solver's result.
inline Isam2Result applyUpdate(const LinearStream& stream, const LinearUpdate& u, Isam2* isam,
                               std::map<int, FactorSlot>* slots) {
  Isam2UpdateParams params;
  for (int id : u.removed_ids) params.remove_factor_slots.push_back(slots->at(id));
  params.constrained_keys = u.constrained;
  Isam2Result r = isam->update(stream.graphOf(u), u.new_values, params);
  if (r.status.isOk()) {
    for (int id : u.removed_ids) slots->erase(id);
    EXPECT_EQ(r.new_factor_slots.size(), u.new_ids.size());
    for (std::size_t i = 0; i < u.new_ids.size() && i < r.new_factor_slots.size(); ++i) {
      (*slots)[u.new_ids[i]] = r.new_factor_slots[i];
    }
  }
  return r;
}

}  // namespace canopy::test
