// A randomized stream of FixedLagSmoother updates against SmootherTwin (the exact answer of
// the same linear-Gaussian problem by dense Schur complements), shared by the fuzz test and
// canopy_bench_fuzz_smoother. Each update draws:
// - a new key (dimension 1 to 3, each with a prior of its own so that the system stays
//   determined), linked to a random key of the window, sometimes a side key with an old
//   timestamp (new and leaving at once);
// - factors of random kind and arity on window keys: LinearTestFactor (1 to 3 keys),
//   VectorPriorFactor, VectorBetweenFactor, and a LinearizedFactor in Hessian form;
// - removals of random live factor slots; every user factor of a key that leaves in this
//   very update (GTSAM #1679); re-stamps of window keys, alone or with a lag change (GTSAM
//   #1680); lag changes; a key without timestamp that is never marginalized;
// - failing updates: invalid input of several kinds, and an injected failure inside the
//   marginalization, after which the same update is run again and must succeed.
// After every update: Isam2::checkInvariants(), the smoother's own consistency (every
// timestamped key is in the solver and inside the window), and for every failed update the
// whole state bit for bit unchanged (FixedLagSmoother::writeState). Every check_every-th
// update: the estimate against the twin (covariances every 5th of those).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/graph/linearized_factor.h"
#include "core/graph/vector_factors.h"
#include "tests/smoother/smoother_twin.h"

namespace canopy::test {

struct SmootherFuzzOptions {
  int updates = 1000;
  std::uint32_t seed = 1;
  int check_every = 10;
  Factorization factorization = Factorization::kCholesky;
};

struct SmootherFuzzCounts {
  int updates = 0;  // successful
  int failed_invalid = 0;
  int failed_injected = 0;
  int marginalized = 0;
  int dropped_leaving = 0;  // keys whose factors were all removed as they left (#1679)
  int restamps = 0;
  int restamps_with_lag_change = 0;  // (#1680)
  int lag_changes = 0;
  int forced_leaves = 0;
  int removals = 0;
  int twin_checks = 0;
  std::map<std::string, int> kinds;  // factors added, by kind
};

namespace fuzz_detail {

inline std::string stateOf(const FixedLagSmoother& s) {
  std::ostringstream out;
  s.writeState(&out);
  return out.str();
}

// The smoother's bookkeeping against its solver: every timestamped key is in θ and, after
// an update, not older than the window.
inline std::string consistency(const FixedLagSmoother& s) {
  std::ostringstream err;
  const std::int64_t cutoff = s.latestTimestamp() - s.lag();
  for (const auto& [key, t] : s.timestamps()) {
    if (!s.isam2().linearizationPoint().exists(key)) err << key << " has a timestamp, no value; ";
    if (t < cutoff) err << key << " at " << t << " is older than the window (" << cutoff << "); ";
  }
  for (const auto& [key, value] : s.isam2().linearizationPoint()) {
    if (s.isam2().factorsOf(key).empty()) err << key << " has no factor; ";
  }
  return err.str();
}

}  // namespace fuzz_detail

// Runs the stream; gtest failures name the seed and the update. Counts go to *counts.
inline void runSmootherFuzz(const SmootherFuzzOptions& o, SmootherFuzzCounts* counts) {
  using fuzz_detail::consistency;
  using fuzz_detail::stateOf;
  constexpr std::int64_t kMs = 1'000'000;
  std::mt19937 rng(o.seed);
  auto uniform = [&](int lo, int hi) { return lo + static_cast<int>(rng() % (hi - lo + 1)); };
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  bool inject = false;
  SmootherTwin twin(uniform(3, 12) * 100 * kMs, false, o.factorization,
                    [&inject](const std::vector<Key>& keys) {
                      return inject ? Status(StatusCode::kNonFinite,
                                             "injected: marginal of " + keys.front().toString())
                                    : Status::ok();
                    });
  FixedLagSmoother& s = twin.smoother();
  std::map<Key, int> dim;             // every key ever made
  std::map<Key, FactorSlot> anchor;   // each live key's own prior (never removed at random)
  const Key calib('c', 0);
  std::int64_t t = 0;

  // Window keys, sorted (θ's order is a hash order).
  auto windowKeys = [&]() {
    std::vector<Key> keys;
    for (const auto& [key, value] : s.isam2().linearizationPoint()) keys.push_back(key);
    std::sort(keys.begin(), keys.end());
    return keys;
  };
  // A random factor on `keys`, of a random kind that fits them.
  auto randomFactor = [&](const std::vector<Key>& keys) {
    std::vector<int> dims;
    for (Key k : keys) dims.push_back(dim.at(k));
    const bool same = std::all_of(dims.begin(), dims.end(), [&](int d) { return d == dims[0]; });
    const int kind = uniform(0, 3);
    SmootherTwin::Factor f;
    if (kind == 1 && keys.size() <= 2 && same) {
      // VectorPriorFactor / VectorBetweenFactor with diagonal noise: r = (x - z) / σ or
      // ((b - a) - m) / σ, i.e. the linear factor A = diag(1/σ) (· [-I I]), z = m / σ.
      const int d = dims[0];
      Eigen::VectorXd sigma(d), m = randomVectorX(rng, d, 2.0);
      for (int i = 0; i < d; ++i) sigma[i] = 0.5 + 0.1 * uniform(0, 10);
      const Eigen::MatrixXd W = sigma.cwiseInverse().asDiagonal();
      const Eigen::VectorXd z = W * m;
      if (keys.size() == 1) {
        f.factor = std::make_unique<VectorPriorFactor>(keys[0], m,
                                                       NoiseModel::diagonal(sigma).value());
        f.reference = std::make_unique<LinearTestFactor>(keys, std::vector<Eigen::MatrixXd>{W}, z);
        ++counts->kinds["vector prior"];
      } else {
        f.factor = std::make_unique<VectorBetweenFactor>(keys[0], keys[1], m,
                                                         NoiseModel::diagonal(sigma).value());
        f.reference = std::make_unique<LinearTestFactor>(
            keys, std::vector<Eigen::MatrixXd>{-W, W}, z);
        ++counts->kinds["vector between"];
      }
      return f;
    }
    std::unique_ptr<LinearTestFactor> lin = randomLinearFactor(rng, keys, dims, uniform(1, 4));
    if (kind == 2) {
      // The same residual in information form about θ (x0): δ = x - x0, A x - z = A δ - z0
      // with z0 = z - A x0, so G = AᵀA, g = Aᵀz0, f = ‖z0‖².
      int cols = 0;
      for (int d : dims) cols += d;
      Eigen::MatrixXd A(lin->z().size(), cols);
      Eigen::VectorXd x0(cols);
      Values at;
      for (std::size_t i = 0, off = 0; i < keys.size(); off += dims[i], ++i) {
        Eigen::VectorXd xi = Eigen::VectorXd::Zero(dims[i]);
        if (const auto* v = s.isam2().linearizationPoint().find<Eigen::VectorXd>(keys[i])) xi = *v;
        A.middleCols(off, dims[i]) = lin->A()[i];
        x0.segment(off, dims[i]) = xi;
        at.insertOrAssign(keys[i], Value(xi));
      }
      const Eigen::VectorXd z0 = lin->z() - A * x0;
      HessianFactor h(keys, dims, A.transpose() * A, A.transpose() * z0, z0.squaredNorm());
      auto lf = LinearizedFactor::fromHessian(std::move(h), at);
      EXPECT_TRUE(lf.isOk()) << lf.status().toString();
      f.factor = std::move(lf).value();
      f.reference = std::move(lin);
      ++counts->kinds["hessian"];
      return f;
    }
    f.reference = std::make_unique<LinearTestFactor>(lin->keys(), lin->A(), lin->z());
    f.factor = std::move(lin);
    ++counts->kinds["linear " + std::to_string(keys.size())];
    return f;
  };

  for (int k = 0; k < o.updates; ++k) {
    SCOPED_TRACE("seed " + std::to_string(o.seed) + ", update " + std::to_string(k));
    t += uniform(50, 150) * kMs;
    const std::vector<Key> window = windowKeys();
    std::vector<Key> stamped;  // window keys with a timestamp
    for (Key key : window) {
      if (s.timestamps().count(key) != 0) stamped.push_back(key);
    }

    // Lag changes and re-stamps (before the update, as a caller does).
    KeyTimestamps restamp;
    const bool lag_change = chance(0.05);
    if (lag_change) {
      s.setLag(uniform(1, 12) * 100 * kMs);
      ++counts->lag_changes;
    }
    if (!stamped.empty() && chance(lag_change ? 0.7 : 0.08)) {
      const Key key = stamped[rng() % stamped.size()];
      restamp[key] = t - uniform(0, 15) * 100 * kMs;
      ++counts->restamps;
      if (lag_change) ++counts->restamps_with_lag_change;
    }

    // The update's factors, built by a function so that it can be made twice (a retry
    // after an injected failure must see the same update).
    const Key x('x', k), y('y', k);
    dim[x] = uniform(1, 3);
    const bool side = chance(0.1);
    if (side) dim[y] = uniform(1, 3);
    std::vector<std::vector<Key>> extra;  // keys of the random factors among window keys
    const int n_extra = window.size() >= 2 ? uniform(0, 2) : 0;
    for (int e = 0; e < n_extra; ++e) {
      std::vector<Key> keys;
      const int arity = uniform(1, 3);
      for (int a = 0; a < arity; ++a) {
        const Key key = window[rng() % window.size()];
        if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
      }
      extra.push_back(keys);
    }
    const Key link = window.empty() ? x : window[rng() % window.size()];
    const std::uint32_t factor_seed = rng();
    auto build = [&](std::vector<SmootherTwin::Factor>* fs) {
      std::mt19937 saved = rng;
      rng.seed(factor_seed);
      fs->clear();
      auto own = randomPrior(rng, x, dim[x]);
      fs->push_back({std::make_unique<LinearTestFactor>(own->keys(), own->A(), own->z()),
                     std::move(own)});
      if (link != x) fs->push_back(randomFactor({link, x}));
      if (side) {
        auto p = randomPrior(rng, y, dim[y]);
        fs->push_back({std::make_unique<LinearTestFactor>(p->keys(), p->A(), p->z()), std::move(p)});
        fs->push_back(randomFactor({x, y}));
      }
      if (k == 0) {
        dim[calib] = 2;
        auto p = randomPrior(rng, calib, 2);
        fs->push_back({std::make_unique<LinearTestFactor>(p->keys(), p->A(), p->z()), std::move(p)});
        fs->push_back(randomFactor({calib, x}));
      }
      for (const auto& keys : extra) fs->push_back(randomFactor(keys));
      rng = saved;
    };
    std::vector<SmootherTwin::NewKey> new_keys = {{x, dim[x], true, t}};
    if (side) new_keys.push_back({y, dim[y], true, t - uniform(0, 20) * 100 * kMs});
    if (k == 0) new_keys.push_back({calib, 2, false, 0});

    // Removals: random live user factors that are not a key's own prior, and with some
    // chance every user factor of a key that leaves in this update (when no marginal factor
    // is on it, so that it is dropped rather than left undetermined).
    std::vector<FactorSlot> remove;
    std::vector<FactorSlot> live;
    for (const auto& [slot, f] : twin.live()) live.push_back(slot);
    auto isAnchor = [&](FactorSlot slot) {
      for (const auto& [key, a] : anchor) {
        if (a == slot) return true;
      }
      return false;
    };
    if (!live.empty() && chance(0.3)) {
      for (int r = uniform(1, 2); r > 0; --r) {
        const FactorSlot slot = live[rng() % live.size()];
        if (!isAnchor(slot) && std::find(remove.begin(), remove.end(), slot) == remove.end())
          remove.push_back(slot);
      }
    }
    KeyTimestamps new_stamps = restamp;
    for (const auto& n : new_keys) {
      if (n.has_timestamp) new_stamps[n.key] = n.t_ns;
    }
    if (chance(0.15)) {
      for (Key key : s.keysLeaving(new_stamps)) {
        if (!s.isam2().linearizationPoint().exists(key) || key == link) continue;
        if (std::any_of(extra.begin(), extra.end(), [&](const std::vector<Key>& keys) {
              return std::find(keys.begin(), keys.end(), key) != keys.end();
            }))
          continue;
        std::vector<FactorSlot> user;
        for (FactorSlot slot : s.isam2().factorsOf(key)) {
          if (twin.live().count(slot) != 0) user.push_back(slot);
        }
        if (user.size() != s.isam2().factorsOf(key).size()) continue;  // a marginal is on it
        for (FactorSlot slot : user) {
          if (std::find(remove.begin(), remove.end(), slot) == remove.end()) remove.push_back(slot);
        }
        ++counts->dropped_leaving;
        break;
      }
    }
    counts->removals += static_cast<int>(remove.size());

    // A failing update first, now and then; the state must not change.
    if (chance(0.08)) {
      const std::string before = stateOf(s);
      const int kind = live.empty() && uniform(0, 5) == 4 ? 1 : uniform(0, 5);
      FactorGraph g;
      Values v;
      KeyTimestamps ts;
      std::vector<FactorSlot> rm;
      const std::int64_t lag = s.lag();
      StatusCode expected = StatusCode::kNotFound;
      switch (kind) {
        case 0:  // a factor on a key without a value, with a timestamp moving the window
          g.add(randomPrior(rng, Key('z', k), 2));
          if (!window.empty()) ts[window.front()] = t + 100'000 * kMs;
          break;
        case 1:  // removing an empty slot
          rm = {static_cast<FactorSlot>(s.factors().numSlots() + 5)};
          break;
        case 2:  // a timestamp for an unknown key
          ts[Key('z', k)] = t;
          break;
        case 3:  // a new value no factor uses
          EXPECT_TRUE(v.insert(Key('z', k), Eigen::VectorXd::Zero(1).eval()).isOk());
          expected = StatusCode::kInvalidArgument;
          break;
        case 4:  // the same slot removed twice
          rm = {live.front(), live.front()};
          expected = StatusCode::kInvalidArgument;
          break;
        default:  // a negative lag
          s.setLag(-1);
          expected = StatusCode::kInvalidArgument;
          break;
      }
      const FixedLagResult bad = s.update(std::move(g), v, ts, rm);
      s.setLag(lag);
      EXPECT_EQ(bad.status.code(), expected) << "invalid kind " << kind << ": " << bad.status.toString();
      EXPECT_EQ(stateOf(s), before) << "invalid update of kind " << kind << " changed the state";
      ++counts->failed_invalid;
    }
    // The real update, now and then first with a failure injected into its
    // marginalization: that must change nothing, and the same update must then succeed.
    std::vector<SmootherTwin::Factor> fs;
    build(&fs);
    FixedLagResult r;
    if (chance(0.1)) {
      const std::string before = stateOf(s);
      inject = true;
      r = twin.update(std::move(fs), new_keys, remove, restamp);
      inject = false;
      if (!r.status.isOk()) {
        EXPECT_EQ(r.status.code(), StatusCode::kNonFinite) << r.status.toString();
        EXPECT_EQ(stateOf(s), before) << "a failed marginalization changed the state";
        EXPECT_EQ(s.isam2().checkInvariants(), "");
        ++counts->failed_injected;
        build(&fs);
        r = twin.update(std::move(fs), new_keys, remove, restamp);
      } else {
        EXPECT_TRUE(r.marginalized_keys.empty());  // nothing marginalized: nothing to fail
      }
    } else {
      r = twin.update(std::move(fs), new_keys, remove, restamp);
    }
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
    ++counts->updates;
    counts->marginalized += static_cast<int>(r.marginalized_keys.size());
    if (r.forced_leaves) ++counts->forced_leaves;
    // The own priors: x's first, then (after x's link) y's, then the calibration's.
    const std::size_t side_prior = link != x ? 2 : 1;
    anchor[x] = r.new_factor_slots[0];
    if (side) anchor[y] = r.new_factor_slots[side_prior];
    if (k == 0) anchor[calib] = r.new_factor_slots[side ? side_prior + 2 : side_prior];
    for (auto it = anchor.begin(); it != anchor.end();) {
      it = twin.live().count(it->second) == 0 ? anchor.erase(it) : std::next(it);
    }
    ASSERT_EQ(s.isam2().checkInvariants(), "");
    ASSERT_EQ(consistency(s), "");
    if (k % o.check_every == 0) {
      twin.check(1e-7, /*covariances=*/k % (5 * o.check_every) == 0);
      ++counts->twin_checks;
    }
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace canopy::test
