// A FixedLagSmoother fed linear factors, next to references that work it all out
// independently: which keys leave the window (timestamps and lag), which factors die with
// them, which keys are left with no factor, and the exact answer by dense Schur complements
// (DenseReference over the window) and, optionally, by the full history (never
// marginalized). After every update check() compares estimates and marginal covariances
// and looks for any trace of a marginalized key.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "core/smoother/fixed_lag_smoother.h"
#include "tests/smoother/linear_window.h"

namespace canopy::test {

class SmootherTwin {
 public:
  SmootherTwin(std::int64_t lag_ns, bool keep_full_history,
               Factorization factorization = Factorization::kCholesky,
               std::function<Status(const std::vector<Key>&)> marginalization_fault = {})
      : smoother_(options(lag_ns, factorization, std::move(marginalization_fault))),
        keep_full_(keep_full_history) {}
  // With the smoother's options given (e.g. options() with another marginal linearization).
  SmootherTwin(const FixedLagSmootherOptions& smoother_options, bool keep_full_history)
      : smoother_(smoother_options), keep_full_(keep_full_history) {}

  static FixedLagSmootherOptions options(
      std::int64_t lag_ns, Factorization factorization,
      std::function<Status(const std::vector<Key>&)> marginalization_fault = {}) {
    FixedLagSmootherOptions o;
    o.lag_ns = lag_ns;
    o.isam2.factorization = factorization;
    o.isam2.wildfire_threshold = 0.0;
    o.isam2.marginalization_fault = std::move(marginalization_fault);
    return o;
  }

  // A factor for the smoother (any factor linear in vector values) with the same residual
  // written as a LinearTestFactor, for the references.
  struct Factor {
    std::unique_ptr<NonlinearFactor> factor;
    std::unique_ptr<LinearTestFactor> reference;
  };

  struct NewKey {
    Key key;
    int dim;
    bool has_timestamp;
    std::int64_t t_ns;
  };

  // One update. Returns the smoother's result; on success the references follow.
  FixedLagResult update(std::vector<std::unique_ptr<LinearTestFactor>> factors,
                        const std::vector<NewKey>& new_keys,
                        const std::vector<FactorSlot>& remove = {},
                        const KeyTimestamps& restamp = {}) {
    std::vector<Factor> pairs;
    for (auto& f : factors) {
      auto copy = std::make_unique<LinearTestFactor>(f->keys(), f->A(), f->z());
      pairs.push_back({std::move(f), std::move(copy)});
    }
    return update(std::move(pairs), new_keys, remove, restamp);
  }

  // The same with factors of any kind; `restamp` gives existing keys new timestamps.
  FixedLagResult update(std::vector<Factor> factors, const std::vector<NewKey>& new_keys,
                        const std::vector<FactorSlot>& remove, const KeyTimestamps& restamp) {
    FactorGraph graph;
    Values values;
    KeyTimestamps stamps = restamp;
    std::vector<std::unique_ptr<LinearTestFactor>> copies;
    for (const NewKey& n : new_keys) {
      EXPECT_TRUE(values.insert(n.key, Eigen::VectorXd::Zero(n.dim).eval()).isOk());
      if (n.has_timestamp) stamps[n.key] = n.t_ns;
    }
    for (auto& f : factors) {
      copies.push_back(std::move(f.reference));
      graph.add(std::move(f.factor));
    }
    FixedLagResult r = smoother_.update(std::move(graph), values, stamps, remove);
    if (!r.status.isOk()) return r;

    // The references, by their own bookkeeping.
    for (const NewKey& n : new_keys) {
      window_.addKey(n.key, n.dim);
      if (keep_full_) full_.addKey(n.key, n.dim);
      if (n.has_timestamp) stamps_[n.key] = n.t_ns;
    }
    for (const auto& [k, t] : restamp) stamps_[k] = t;
    for (const auto& [k, t] : stamps_) latest_ = std::max(latest_, t);
    for (FactorSlot s : remove) {
      const LinearTestFactor& f = *live_.at(s);
      window_.apply(f, -1.0);
      if (keep_full_) full_.apply(f, -1.0);
      for (Key k : f.keys()) --uses_[k];
      live_.erase(s);
    }
    EXPECT_EQ(r.new_factor_slots.size(), copies.size());
    for (std::size_t i = 0; i < copies.size(); ++i) {
      window_.apply(*copies[i]);
      if (keep_full_) full_.apply(*copies[i]);
      for (Key k : copies[i]->keys()) ++uses_[k];
      live_.emplace(r.new_factor_slots[i], std::move(copies[i]));
    }
    // Keys left without factors are dropped (they carry no information). A key that a
    // marginal factor touches (a kept neighbour of a marginalized key) is never unused.
    std::vector<Key> unused;
    for (const auto& [k, n] : uses_) {
      if (n == 0 && has_marginal_.count(k) == 0) unused.push_back(k);
    }
    for (Key k : unused) {
      window_.drop(k);
      if (keep_full_) full_.drop(k);
      uses_.erase(k);
      stamps_.erase(k);
      dropped_.insert(k);
      gone_since_check_.push_back(k);
    }
    // Keys older than the newest timestamp minus the lag leave the window.
    std::vector<Key> leaving;
    for (const auto& [k, t] : stamps_) {
      if (t < latest_ - smoother_.lag()) leaving.push_back(k);
    }
    EXPECT_EQ(std::set<Key>(r.marginalized_keys.begin(), r.marginalized_keys.end()),
              std::set<Key>(leaving.begin(), leaving.end()));
    if (!leaving.empty()) {
      window_.marginalize(leaving);
      std::vector<FactorSlot> dead;
      for (const auto& [s, f] : live_) {
        for (Key k : f->keys()) {
          if (std::find(leaving.begin(), leaving.end(), k) != leaving.end()) {
            dead.push_back(s);
            break;
          }
        }
      }
      for (FactorSlot s : dead) {
        for (Key k : live_.at(s)->keys()) {
          --uses_[k];
          if (std::find(leaving.begin(), leaving.end(), k) == leaving.end())
            has_marginal_.insert(k);
        }
        live_.erase(s);
      }
      for (Key k : leaving) {
        has_marginal_.erase(k);
        uses_.erase(k);
        stamps_.erase(k);
        marginalized_.insert(k);
        gone_since_check_.push_back(k);
      }
    }
    return r;
  }

  // The estimate of every window key equals the window reference (and the full history,
  // when kept); covariances too, for `cov_keys` (all when empty).
  void check(double tol = 1e-9, bool covariances = true) {
    const FixedLagSmoother& s = smoother_;
    ASSERT_EQ(s.isam2().checkInvariants(), "");
    const std::vector<Key> keys = window_.keys();
    ASSERT_EQ(s.isam2().linearizationPoint().size(), keys.size());
    const Values est = s.calculateEstimate();
    for (Key k : keys) {
      Eigen::VectorXd v;
      ASSERT_TRUE(s.calculateEstimate(k, &v).isOk()) << k;
      EXPECT_LT(relativeError(v, window_.solution(k)), tol) << k;
      if (keep_full_) {
        EXPECT_LT(relativeError(v, full_.solution(k)), tol) << k;
      }
      if (!covariances) continue;
      Eigen::MatrixXd cov;
      ASSERT_TRUE(s.marginalCovariance(k, &cov).isOk()) << k;
      EXPECT_LT(relativeError(cov, window_.covariance(k)), tol) << k;
      if (keep_full_) {
        EXPECT_LT(relativeError(cov, full_.covariance(k)), tol) << k;
      }
    }
    // Each key that left is looked for once, at the first check after it left (a full sweep
    // over the history would make long runs quadratic).
    for (Key m : gone_since_check_) expectGone(m);
    gone_since_check_.clear();
    EXPECT_EQ(s.timestamps().size(), stamps_.size());
  }

  void expectGone(Key m) const {
    const FixedLagSmoother& s = smoother_;
    EXPECT_FALSE(s.isam2().linearizationPoint().exists(m)) << m;
    EXPECT_EQ(s.isam2().delta().count(m), 0u) << m;
    EXPECT_EQ(s.isam2().bayesTree().cliqueOf(m), nullptr) << m;
    EXPECT_TRUE(s.isam2().factorsOf(m).empty()) << m;
    EXPECT_EQ(s.timestamps().count(m), 0u) << m;
    for (FactorSlot slot = 0; slot < s.factors().numSlots(); ++slot) {
      const NonlinearFactor* f = s.factors().at(slot);
      if (f != nullptr) {
        EXPECT_EQ(std::count(f->keys().begin(), f->keys().end(), m), 0)
            << "slot " << slot << " uses " << m;
      }
    }
  }

  FixedLagSmoother& smoother() { return smoother_; }
  // The user factors alive, by slot (marginal factors are not listed).
  const std::map<FactorSlot, std::unique_ptr<LinearTestFactor>>& live() const { return live_; }
  const std::set<Key>& marginalized() const { return marginalized_; }
  const std::set<Key>& dropped() const { return dropped_; }
  bool inWindow(Key k) const { return window_.has(k); }
  std::int64_t latest() const { return latest_; }

 private:
  FixedLagSmoother smoother_;
  bool keep_full_;
  DenseReference window_;
  DenseReference full_;
  std::map<FactorSlot, std::unique_ptr<LinearTestFactor>> live_;
  std::map<Key, int> uses_;
  std::map<Key, std::int64_t> stamps_;
  std::int64_t latest_ = std::numeric_limits<std::int64_t>::min();
  std::set<Key> marginalized_;
  std::set<Key> dropped_;
  std::vector<Key> gone_since_check_;
  std::set<Key> has_marginal_;
};

}  // namespace canopy::test
