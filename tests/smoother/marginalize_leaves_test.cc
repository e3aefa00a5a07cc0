// Isam2::marginalizeLeaves on linear problems, against a dense Schur complement
// (DenseReference): estimates, covariances and the information held by the remaining tree,
// for leaves, for keys behind kept keys in a clique, for the root clique, and repeatedly
// out of one clique (the GTSAM #1101 / #1638 classes).
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "core/batch/batch_solver.h"
#include "core/graph/linearized_factor.h"
#include "core/isam2/isam2.h"
#include "tests/smoother/linear_window.h"

namespace canopy::test {
namespace {

Key x(int i) { return Key('x', i); }

// An Isam2 and its dense twin, fed the same linear factors.
class Twin {
 public:
  explicit Twin(Factorization factorization = Factorization::kCholesky)
      : isam_(options(factorization)) {}

  static Isam2Options options(Factorization factorization) {
    Isam2Options o;
    o.factorization = factorization;
    o.wildfire_threshold = 0.0;
    return o;
  }

  // Adds `factors` (new keys get value 0 of dimension `dim`) under `params`.
  void add(std::vector<std::unique_ptr<LinearTestFactor>> factors, int dim,
           Isam2UpdateParams params = Isam2UpdateParams()) {
    FactorGraph graph;
    Values values;
    for (auto& f : factors) {
      for (Key k : f->keys()) {
        if (!ref_.has(k)) {
          ref_.addKey(k, dim);
          dims_[k] = dim;
        }
        if (!isam_.linearizationPoint().exists(k) && !values.exists(k)) {
          ASSERT_TRUE(values.insert(k, Eigen::VectorXd::Zero(dim).eval()).isOk());
        }
      }
      ref_.apply(*f);
      graph.add(std::move(f));
    }
    const Isam2Result r = isam_.update(std::move(graph), values, params);
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  }

  Status marginalize(const std::vector<Key>& keys, std::vector<FactorSlot>* marginals = nullptr,
                     std::vector<FactorSlot>* deleted = nullptr) {
    const Status s = isam_.marginalizeLeaves(keys, marginals, deleted);
    if (s.isOk()) ref_.marginalize(keys);
    return s;
  }

  // Estimates and covariances of every remaining key equal the reference; no trace of a
  // marginalized key is left.
  void check(const std::set<Key>& marginalized, double tol = 1e-9) {
    EXPECT_EQ(isam_.checkInvariants(), "");
    const Values best = isam_.calculateBestEstimate();
    for (Key k : ref_.keys()) {
      const Eigen::VectorXd* v = best.find<Eigen::VectorXd>(k);
      ASSERT_NE(v, nullptr) << k;
      EXPECT_LT(relativeError(*v, ref_.solution(k)), tol) << k;
      Eigen::MatrixXd cov;
      ASSERT_TRUE(isam_.marginalCovariance(k, &cov).isOk()) << k;
      EXPECT_LT(relativeError(cov, ref_.covariance(k)), tol) << k;
    }
    EXPECT_EQ(isam_.linearizationPoint().size(), ref_.keys().size());
    // The factors alone (user factors and marginal factors), solved by the batch solver,
    // carry the same information: the tree is not the only place it survives.
    if (!ref_.keys().empty()) {
      Values batch = isam_.calculateEstimate();
      BatchOptions bo;
      bo.method = BatchOptions::Method::kGaussNewton;
      const BatchSummary summary = optimizeBatch(isam_.factors(), bo, &batch);
      ASSERT_TRUE(summary.status.isOk()) << summary.status.toString();
      for (Key k : ref_.keys()) {
        EXPECT_LT(relativeError(batch.at<Eigen::VectorXd>(k), ref_.solution(k)), tol) << k;
      }
    }
    for (Key m : marginalized) {
      EXPECT_FALSE(isam_.linearizationPoint().exists(m)) << m;
      EXPECT_EQ(isam_.delta().count(m), 0u) << m;
      EXPECT_EQ(isam_.bayesTree().cliqueOf(m), nullptr) << m;
      EXPECT_TRUE(isam_.factorsOf(m).empty()) << m;
      for (FactorSlot s = 0; s < isam_.factors().numSlots(); ++s) {
        const NonlinearFactor* f = isam_.factors().at(s);
        if (f == nullptr) continue;
        EXPECT_EQ(std::count(f->keys().begin(), f->keys().end(), m), 0)
            << "slot " << s << " uses " << m;
      }
      for (const Clique* c : isam_.bayesTree().cliquesTopDown()) {
        EXPECT_LT(c->layout.find(m), 0) << m << " in a clique";
      }
    }
    // The information the remaining tree holds, Σ_cliques [R_FF R_FS]ᵀ[R_FF R_FS], equals
    // the dense Schur complement (this checks every clique's column offsets).
    const std::vector<Key> keys = ref_.keys();
    std::map<Key, int> offset;
    int n = 0;
    for (Key k : keys) {
      offset[k] = n;
      n += dims_.at(k);
    }
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    for (const Clique* c : isam_.bayesTree().cliquesTopDown()) {
      const CliqueLayout& L = c->layout;
      Eigen::MatrixXd R = Eigen::MatrixXd::Zero(L.frontalDim(), n);
      for (std::size_t i = 0; i < L.keys.size(); ++i) {
        const int d = L.offsets[i + 1] - L.offsets[i];
        R.middleCols(offset.at(L.keys[i]), d) = c->conditional.matrix().middleCols(L.offsets[i], d);
      }
      H += R.transpose() * R;
    }
    EXPECT_LT(relativeError(H, ref_.information(keys)), tol);
  }

  Isam2& isam() { return isam_; }
  const DenseReference& reference() const { return ref_; }
  std::mt19937& rng() { return rng_; }

 private:
  Isam2 isam_;
  DenseReference ref_;
  std::map<Key, int> dims_;
  std::mt19937 rng_{7};
};

std::vector<std::unique_ptr<LinearTestFactor>> chain(std::mt19937& rng, int first, int last,
                                                     int dim, bool prior) {
  std::vector<std::unique_ptr<LinearTestFactor>> f;
  if (prior) f.push_back(randomPrior(rng, x(first), dim));
  for (int i = first; i < last; ++i) f.push_back(randomBetween(rng, x(i), x(i + 1), dim));
  return f;
}

TEST(MarginalizeLeaves, OldestOfAChainWithCrossLinks) {
  for (Factorization fz : {Factorization::kCholesky, Factorization::kQr}) {
    Twin t(fz);
    auto f = chain(t.rng(), 0, 9, 3, true);
    f.push_back(randomLinearFactor(t.rng(), {x(0), x(3), x(6)}, {3, 3, 3}, 4));
    f.push_back(randomLinearFactor(t.rng(), {x(1), x(8)}, {3, 3}, 2));
    t.add(std::move(f), 3);
    std::vector<FactorSlot> marginals, deleted;
    ASSERT_TRUE(t.marginalize({x(0), x(1)}, &marginals, &deleted).isOk());
    EXPECT_FALSE(marginals.empty());
    EXPECT_EQ(deleted.size(), 5u);  // prior, two betweens touching x0/x1, both cross factors
    for (FactorSlot s : marginals) {
      EXPECT_NE(dynamic_cast<const LinearizedFactor*>(t.isam().factors().at(s)), nullptr);
    }
    t.check({x(0), x(1)});
    // The solver goes on: new factors, then more marginalization.
    t.add(chain(t.rng(), 9, 12, 3, false), 3);
    t.check({x(0), x(1)});
    ASSERT_TRUE(t.marginalize({x(2)}).isOk());
    t.check({x(0), x(1), x(2)});
  }
}

TEST(MarginalizeLeaves, KeyInTheMiddleIsReEliminatedIntoALeaf) {
  Twin t;
  t.add(chain(t.rng(), 0, 7, 2, true), 2);
  // x3 sits in the middle of the chain: whatever the ordering, it is no leaf with x2..x4 kept.
  ASSERT_TRUE(t.marginalize({x(3)}).isOk());
  t.check({x(3)});
  ASSERT_TRUE(t.marginalize({x(5), x(0)}).isOk());
  t.check({x(3), x(5), x(0)});
}

// GTSAM #1638: the key to marginalize is behind kept keys in one clique (here the old
// states are eliminated last, so they sit in the root clique after the newer ones).
TEST(MarginalizeLeaves, KeysBehindKeptFrontalsInOneClique) {
  Twin t;
  Isam2UpdateParams params;
  for (int i = 0; i < 4; ++i) params.constrained_keys[x(i)] = 2;  // old states last
  params.unconstrained_group = 0;
  auto f = chain(t.rng(), 0, 7, 3, true);
  f.push_back(randomLinearFactor(t.rng(), {x(0), x(2), x(5), x(7)}, {3, 3, 3, 3}, 6));
  t.add(std::move(f), 3, params);
  const Clique* root = t.isam().bayesTree().cliqueOf(x(0));
  ASSERT_NE(root, nullptr);
  EXPECT_EQ(root->parent, nullptr) << "setup: x0 should be in the root clique";
  std::vector<Key> dummy;
  EXPECT_FALSE(t.isam().leafSubtreeKeys({x(0), x(1)}, &dummy));
  ASSERT_TRUE(t.marginalize({x(0), x(1)}).isOk());
  t.check({x(0), x(1)});
}

// GTSAM #1101: marginalize the only clique (the root); repeatedly out of one clique.
TEST(MarginalizeLeaves, TheOnlyCliqueAndRepeatedlyFromOneClique) {
  {
    Twin t;
    std::vector<std::unique_ptr<LinearTestFactor>> f;
    f.push_back(randomLinearFactor(t.rng(), {x(0), x(1), x(2), x(3)}, {2, 2, 2, 2}, 10));
    t.add(std::move(f), 2);
    ASSERT_EQ(t.isam().bayesTree().numCliques(), 1);
    for (int i = 0; i < 3; ++i) {
      // One frontal at a time out of the single clique, kept ones split off correctly.
      ASSERT_TRUE(t.marginalize({x(i)}).isOk()) << i;
      std::set<Key> gone;
      for (int j = 0; j <= i; ++j) gone.insert(x(j));
      t.check(gone);
    }
    // And the last key: the solver is empty and still usable.
    std::vector<FactorSlot> marginals;
    ASSERT_TRUE(t.isam().marginalizeLeaves({x(3)}, &marginals).isOk());
    EXPECT_TRUE(marginals.empty());
    EXPECT_TRUE(t.isam().bayesTree().empty());
    EXPECT_EQ(t.isam().linearizationPoint().size(), 0u);
    EXPECT_EQ(t.isam().factors().size(), 0u);
    EXPECT_EQ(t.isam().checkInvariants(), "");
  }
  {
    // The whole root clique at once.
    Twin t;
    t.add(chain(t.rng(), 0, 2, 3, true), 3);
    ASSERT_TRUE(t.isam().marginalizeLeaves({x(0), x(1), x(2)}).isOk());
    EXPECT_TRUE(t.isam().bayesTree().empty());
    EXPECT_EQ(t.isam().checkInvariants(), "");
  }
}

// GTSAM #1795: a key whose only factor is a prior.
TEST(MarginalizeLeaves, KeyWithOnlyAPrior) {
  Twin t;
  std::vector<std::unique_ptr<LinearTestFactor>> f = chain(t.rng(), 0, 3, 2, true);
  f.push_back(randomPrior(t.rng(), x(9), 2));
  t.add(std::move(f), 2);
  std::vector<FactorSlot> marginals, deleted;
  ASSERT_TRUE(t.marginalize({x(9)}, &marginals, &deleted).isOk());
  EXPECT_TRUE(marginals.empty());  // it carried no information about anything else
  EXPECT_EQ(deleted.size(), 1u);
  t.check({x(9)});
}

TEST(MarginalizeLeaves, BadRequestsLeaveTheSolverUnchanged) {
  Twin t;
  t.add(chain(t.rng(), 0, 4, 2, true), 2);
  const Values before = t.isam().calculateBestEstimate();
  const std::size_t factors = t.isam().factors().size();
  const int cliques = t.isam().bayesTree().numCliques();
  const Status unknown = t.isam().marginalizeLeaves({x(0), x(42)});
  EXPECT_EQ(unknown.code(), StatusCode::kNotFound);
  EXPECT_NE(unknown.message().find("x42"), std::string::npos) << unknown.message();
  const Status twice = t.isam().marginalizeLeaves({x(0), x(0)});
  EXPECT_EQ(twice.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(t.isam().factors().size(), factors);
  EXPECT_EQ(t.isam().bayesTree().numCliques(), cliques);
  EXPECT_TRUE(t.isam().marginalizeLeaves({}).isOk());
  const Values after = t.isam().calculateBestEstimate();
  for (int i = 0; i <= 4; ++i) {
    EXPECT_EQ(after.at<Eigen::VectorXd>(x(i)), before.at<Eigen::VectorXd>(x(i)));
  }
  t.check({});
}

// The joint marginal covariance of keys on one root path equals the dense inverse; keys in
// sibling subtrees are refused with a status.
TEST(MarginalizeLeaves, JointMarginalCovarianceOnARootPath) {
  Twin t;
  auto f = chain(t.rng(), 0, 6, 3, true);
  f.push_back(randomBetween(t.rng(), x(0), Key('y', 1), 3));
  f.push_back(randomBetween(t.rng(), x(0), Key('y', 2), 3));
  t.add(std::move(f), 3);
  ASSERT_TRUE(t.marginalize({x(1)}).isOk());
  const std::vector<Key> newest = {x(6), x(5), x(4)};
  Eigen::MatrixXd joint;
  ASSERT_TRUE(t.isam().jointMarginalCovariance(newest, &joint).isOk());
  EXPECT_LT(relativeError(joint, t.reference().jointCovariance(newest)), 1e-9);
  EXPECT_GT(joint.block(0, 3, 3, 3).cwiseAbs().maxCoeff(), 1e-6) << "cross terms are missing";
  const Status siblings = t.isam().jointMarginalCovariance({Key('y', 1), Key('y', 2)}, &joint);
  if (!siblings.isOk()) {
    EXPECT_EQ(siblings.code(), StatusCode::kInvalidArgument);
  } else {  // the ordering put them on one path after all: then the values must be right
    EXPECT_LT(relativeError(joint, t.reference().jointCovariance({Key('y', 1), Key('y', 2)})),
              1e-9);
  }
  EXPECT_EQ(t.isam().jointMarginalCovariance({x(1)}, &joint).code(), StatusCode::kNotFound);
  // A key of another tree (its own prior only): independent, zero cross blocks.
  std::vector<std::unique_ptr<LinearTestFactor>> lone;
  lone.push_back(randomPrior(t.rng(), Key('z', 0), 3));
  t.add(std::move(lone), 3);
  const std::vector<Key> two_trees = {x(6), Key('z', 0), x(5)};
  ASSERT_TRUE(t.isam().jointMarginalCovariance(two_trees, &joint).isOk());
  EXPECT_LT(relativeError(joint, t.reference().jointCovariance(two_trees)), 1e-9);
  EXPECT_EQ(joint.block(0, 3, 3, 3).cwiseAbs().maxCoeff(), 0.0);
}

// Random trees, random subsets: whatever the structure, the result equals the dense Schur
// complement.
TEST(MarginalizeLeaves, RandomProblemsRandomSubsets) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    Twin t(trial % 2 == 0 ? Factorization::kCholesky : Factorization::kQr);
    const int n = 6 + trial % 7;
    auto f = chain(t.rng(), 0, n - 1, 2, true);
    for (int e = 0; e < n / 2; ++e) {
      const int a = static_cast<int>(rng() % n), b = static_cast<int>(rng() % n);
      if (a != b) f.push_back(randomLinearFactor(t.rng(), {x(a), x(b)}, {2, 2}, 2));
    }
    t.add(std::move(f), 2);
    std::set<Key> gone;
    for (int round = 0; round < 3; ++round) {
      std::vector<Key> marg;
      for (int i = 0; i < n; ++i) {
        if (gone.count(x(i)) == 0 && rng() % 4 == 0) marg.push_back(x(i));
      }
      if (gone.size() + marg.size() >= static_cast<std::size_t>(n)) break;
      ASSERT_TRUE(t.marginalize(marg).isOk()) << "trial " << trial;
      gone.insert(marg.begin(), marg.end());
      t.check(gone);
    }
  }
}

}  // namespace
}  // namespace canopy::test
