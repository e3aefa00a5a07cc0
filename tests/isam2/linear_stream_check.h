// The check behind isam2_linear_test.cc and isam2_linear_large_test.cc: a random stream of
// linear updates fed to several Isam2 configurations (Cholesky, QR, relinearize-everything
// without the linear cache), each compared after every update with the batch answer of
// linear_reference.h.
#pragma once

#include <gtest/gtest.h>

#include <iostream>
#include <random>
#include <string>

#include "tests/isam2/linear_reference.h"

namespace canopy::test {

struct Solver {
  std::string name;
  std::unique_ptr<Isam2> isam;
  std::map<int, FactorSlot> slots;  // stream factor id → this solver's slot
};

inline std::vector<Solver> makeSolvers() {
  std::vector<Solver> out;
  Isam2Options cholesky;
  cholesky.wildfire_threshold = 0.0;
  out.push_back({"cholesky", std::make_unique<Isam2>(cholesky), {}});
  Isam2Options qr = cholesky;
  qr.factorization = Factorization::kQr;
  out.push_back({"qr", std::make_unique<Isam2>(qr), {}});
  // Relinearizes every variable whose δ is not exactly zero at every update, without the
  // cache of linearized factors and without slot reuse: a different path to the same answer.
  Isam2Options relin_all = cholesky;
  relin_all.relinearize_threshold = 0.0;
  relin_all.relinearize_skip = 1;
  relin_all.cache_linearized_factors = false;
  relin_all.find_unused_factor_slots = false;
  out.push_back({"relin_all", std::make_unique<Isam2>(relin_all), {}});
  return out;
}

struct Checks {
  bool tree_information = true;  // (c): Σ CᵀC = [H | g - Hθ]
  int covariance_keys = -1;      // (d): -1 = every key, else this many random keys
  double tol = 1e-9;
};

inline void checkSolver(const Solver& s, const LinearStream& stream, const LinearReference& ref,
                 const Checks& checks, std::mt19937& rng, const std::string& where) {
  const Isam2& isam = *s.isam;
  SCOPED_TRACE(s.name + " " + where);
  // (b) structure.
  EXPECT_EQ(isam.bayesTree().checkInvariants(), "");
  EXPECT_EQ(isam.bayesTree().numKeys(), ref.keys().size());
  EXPECT_EQ(isam.factors().size(), stream.live().size());
  for (const auto& [id, slot] : s.slots) {
    const NonlinearFactor* f = isam.factors().at(slot);
    ASSERT_NE(f, nullptr) << "slot " << slot;
    EXPECT_EQ(f->keys(), stream.spec(id).keys) << "slot " << slot;
  }
  // (a) the estimate is the least-squares solution, with or without wildfire.
  const Values estimate = isam.calculateEstimate();
  const Values best = isam.calculateBestEstimate();
  EXPECT_EQ(estimate.size(), ref.keys().size());
  double worst = 0.0;
  Key worst_key;
  for (Key k : ref.keys()) {
    const Eigen::VectorXd expected = ref.solution(k);
    const double e = maxAbs(valueOf(estimate, k) - expected);
    if (e > worst) {
      worst = e;
      worst_key = k;
    }
    EXPECT_LT(maxAbs(valueOf(best, k) - expected), checks.tol) << k;
  }
  EXPECT_LT(worst, checks.tol) << "worst key " << worst_key;
  // (c) the tree's conditionals multiply back to the linearized graph.
  if (checks.tree_information) {
    const int n = ref.dim();
    const Eigen::MatrixXd W = treeAugmentedHessian(isam.bayesTree(), ref);
    const Eigen::MatrixXd& H = ref.denseH();
    const Eigen::VectorXd grad = ref.g() - H * ref.stack(isam.linearizationPoint());
    const double scale_H = std::max(1.0, maxAbs(H));
    const double scale_g = std::max(1.0, maxAbs(grad));
    EXPECT_LT(maxAbs(W.topLeftCorner(n, n) - H), checks.tol * scale_H);
    EXPECT_LT(maxAbs(W.col(n).head(n) - grad), checks.tol * scale_g);
  }
  // (d) marginal covariances are blocks of H⁻¹.
  std::vector<Key> cov_keys = ref.keys();
  if (checks.covariance_keys >= 0) {
    std::vector<Key> pick;
    for (int i = 0; i < checks.covariance_keys && !cov_keys.empty(); ++i) {
      pick.push_back(cov_keys[rng() % cov_keys.size()]);
    }
    cov_keys = pick;
  }
  for (Key k : cov_keys) {
    Eigen::MatrixXd cov;
    ASSERT_TRUE(isam.marginalCovariance(k, &cov).isOk()) << k;
    const Eigen::MatrixXd expected = ref.covariance(k);
    ASSERT_EQ(cov.rows(), expected.rows()) << k;
    ASSERT_EQ(cov.cols(), expected.cols()) << k;
    EXPECT_LT(maxAbs(cov - expected), checks.tol * std::max(1.0, maxAbs(expected))) << k;
  }
}

// Runs `updates` random updates through every solver and checks them after each one.
inline void runStream(int updates, const LinearStreamOptions& stream_options, const Checks& every_update,
               int full_check_every) {
  std::mt19937 rng(7);
  std::mt19937 check_rng(7);
  LinearStream stream(&rng, stream_options);
  std::vector<Solver> solvers = makeSolvers();
  int removals = 0, loops = 0, constrained = 0;
  for (int step = 0; step < updates; ++step) {
    const LinearUpdate u = stream.next();
    removals += static_cast<int>(u.removed_ids.size());
    constrained += u.constrained.empty() ? 0 : 1;
    for (int id : u.new_ids) {
      const LinearSpec& s = stream.spec(id);
      if (!s.isPrior() && !u.new_values.exists(s.keys[0]) && !u.new_values.exists(s.keys[1])) ++loops;
    }
    for (Solver& s : solvers) {
      const Isam2Result r = applyUpdate(stream, u, s.isam.get(), &s.slots);
      ASSERT_TRUE(r.status.isOk()) << s.name << " update " << step << ": " << r.status.toString();
      EXPECT_EQ(r.cliques, s.isam->bayesTree().numCliques()) << s.name << " update " << step;
      EXPECT_GE(r.variables_reeliminated, static_cast<int>(u.new_values.size()));
      EXPECT_LE(r.cliques_reeliminated, r.cliques);
    }
    stream.commit(u);
    const LinearReference ref(stream.liveSpecs(), stream.dims());
    const bool full = full_check_every > 0 && (step % full_check_every == 0 || step + 1 == updates);
    const Checks checks = full ? Checks{true, -1, every_update.tol} : every_update;
    for (const Solver& s : solvers) {
      checkSolver(s, stream, ref, checks, check_rng, "after update " + std::to_string(step));
    }
    // Cholesky and QR (and the relinearize-everything solver) agree with each other.
    const Values a = solvers[0].isam->calculateEstimate();
    for (std::size_t i = 1; i < solvers.size(); ++i) {
      const Values b = solvers[i].isam->calculateEstimate();
      for (Key k : ref.keys()) {
        EXPECT_LT(maxAbs(valueOf(a, k) - valueOf(b, k)), every_update.tol)
            << solvers[i].name << " vs cholesky, key " << k << " update " << step;
      }
    }
    if (::testing::Test::HasFatalFailure()) return;
  }
  // The stream exercised what it was meant to.
  EXPECT_GT(removals, 0);
  EXPECT_GT(loops, 0);
  EXPECT_GT(constrained, 0);
  std::cout << "  " << stream.variables().size() << " variables, " << stream.live().size()
            << " live factors, " << removals << " removals, " << loops << " loop closures, "
            << solvers[0].isam->bayesTree().numCliques() << " cliques\n";
}

}  // namespace canopy::test
