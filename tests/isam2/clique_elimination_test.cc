// eliminateClique against the quadratic it must preserve. For random Jacobian and Hessian
// factors gathered into a clique (frontals F, separator S), the conditional C = [R_FF R_FS | d]
// and the marginal on S must reproduce the joint: Cᵀ·C + marginal = Σ augmented information
// of the gathered factors, and ½‖C·[δ; -1]‖² + marginal(δ_S) = Σ factor errors(δ). Cholesky
// and QR must give the same conditional (positive diagonals), and a frontal that the factors
// do not determine must be reported as kNotPositiveDefinite, naming that key.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "core/bayes_tree/clique_elimination.h"
#include "core/linear/schur_factor.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

// eliminateClique with the conditional copied out of its grow-only storage.
Status eliminateInto(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors,
                     Factorization factorization, Eigen::MatrixXd* conditional,
                     CliqueMarginal* marginal) {
  GrowMatrix storage;
  const Status st = eliminateClique(layout, factors, factorization, &storage, marginal);
  *conditional = storage.matrix();
  return st;
}

CliqueLayout makeLayout(const std::vector<Key>& keys, const std::vector<int>& dims, int num_frontals) {
  CliqueLayout L;
  L.keys = keys;
  L.num_frontals = num_frontals;
  L.offsets.push_back(0);
  for (int d : dims) L.offsets.push_back(L.offsets.back() + d);
  return L;
}

int dimOf(const CliqueLayout& L, Key k) {
  const int i = L.find(k);
  return L.offsets[i + 1] - L.offsets[i];
}

// Factors owned by the test, gathered by pointer.
struct Gathered {
  std::vector<JacobianFactor> jacobians;
  std::vector<HessianFactor> hessians;
  std::vector<SchurFactor> schurs;
  std::vector<GatheredFactor> list() const {
    std::vector<GatheredFactor> out;
    for (const auto& j : jacobians) out.push_back(GatheredFactor{&j, nullptr, nullptr});
    for (const auto& h : hessians) out.push_back(GatheredFactor{nullptr, &h, nullptr});
    for (const auto& s : schurs) out.push_back(GatheredFactor{nullptr, nullptr, &s});
    return out;
  }
};

JacobianFactor randomJacobian(std::mt19937& rng, const CliqueLayout& L, const std::vector<Key>& keys, int rows) {
  std::vector<int> dims;
  int cols = 0;
  for (Key k : keys) {
    dims.push_back(dimOf(L, k));
    cols += dims.back();
  }
  JacobianFactor jf;
  jf.reset(keys, dims, rows);
  jf.matrix() = test::randomMatrix(rng, rows, cols + 1);
  return jf;
}

// A Hessian factor with a positive semidefinite augmented information (from random rows).
HessianFactor randomHessian(std::mt19937& rng, const CliqueLayout& L, const std::vector<Key>& keys, int rows) {
  std::vector<int> dims;
  int cols = 0;
  for (Key k : keys) {
    dims.push_back(dimOf(L, k));
    cols += dims.back();
  }
  const Eigen::MatrixXd J = test::randomMatrix(rng, rows, cols + 1);
  const Eigen::MatrixXd I = J.transpose() * J;
  return HessianFactor(keys, dims, I.topLeftCorner(cols, cols), I.col(cols).head(cols), I(cols, cols));
}

// The Schur complement of a random 3-dim point seen through random whitened blocks
// [F_i E_i | b_i] (rows_i rows each) on `keys`, in SchurFactor's factored form
// (core/linear/schur_factor.h). *dense gets the same complement computed directly:
// the explicit system's information with the point eliminated densely.
SchurFactor randomSchur(std::mt19937& rng, const CliqueLayout& L, const std::vector<Key>& keys,
                        Eigen::MatrixXd* dense = nullptr) {
  std::vector<int> dims;
  std::vector<int> offsets = {0};
  for (Key k : keys) {
    dims.push_back(dimOf(L, k));
    offsets.push_back(offsets.back() + dims.back());
  }
  const int n = offsets.back();
  std::vector<Eigen::MatrixXd> F, E;
  std::vector<Eigen::VectorXd> b;
  int total_rows = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const int rows = 3 + static_cast<int>(rng() % 2);  // ≥ 3: EᵀE is positive definite
    total_rows += rows;
    F.push_back(test::randomMatrix(rng, rows, dims[i]));
    // Well conditioned EᵀE, as a valid triangulation gives (the factored form subtracts
    // U·Uᵀ from D, which loses digits as EᵀE nears singularity, like the dense form does).
    E.push_back(test::randomMatrix(rng, rows, 3));
    E.back().topRows(3) += 2.0 * Eigen::Matrix3d::Identity();
    b.push_back(test::randomVectorX(rng, rows));
  }
  Eigen::Matrix3d EtE = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Etb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < keys.size(); ++i) {
    EtE += E[i].transpose() * E[i];
    Etb += E[i].transpose() * b[i];
  }
  const Eigen::Matrix3d L_inv = Eigen::LLT<Eigen::Matrix3d>(EtE).matrixL().solve(Eigen::Matrix3d::Identity());
  SchurFactor sf;
  sf.reset(keys, dims);
  sf.c() = 0.0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const int k = static_cast<int>(i);
    sf.D(k) = F[i].transpose() * F[i];
    sf.d(k) = F[i].transpose() * b[i];
    sf.U(k) = F[i].transpose() * E[i] * L_inv.transpose();
    sf.c() += b[i].squaredNorm();
  }
  sf.ub() = (L_inv * Etb).transpose();
  if (dense != nullptr) {
    // [F E | b] stacked, its information, and the point eliminated.
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(total_rows, n + 4);
    int row = 0;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const int r = static_cast<int>(F[i].rows());
      A.block(row, offsets[i], r, dims[i]) = F[i];
      A.block(row, n, r, 3) = E[i];
      A.block(row, n + 3, r, 1) = b[i];
      row += r;
    }
    const Eigen::MatrixXd I = A.transpose() * A;
    std::vector<int> keep;
    for (int c = 0; c < n; ++c) keep.push_back(c);
    keep.push_back(n + 3);
    Eigen::MatrixXd Ixx(n + 1, n + 1), Ixp(n + 1, 3);
    for (int a = 0; a <= n; ++a) {
      for (int c = 0; c <= n; ++c) Ixx(a, c) = I(keep[a], keep[c]);
      Ixp.row(a) = I.block(keep[a], n, 1, 3);
    }
    *dense = Ixx - Ixp * I.block(n, n, 3, 3).inverse() * Ixp.transpose();
  }
  return sf;
}

// A random non-empty subset of the layout's keys, in random order.
std::vector<Key> randomKeys(std::mt19937& rng, const CliqueLayout& L) {
  std::vector<Key> keys = L.keys;
  std::shuffle(keys.begin(), keys.end(), rng);
  keys.resize(1 + rng() % keys.size());
  return keys;
}

// Scalar columns, in the layout's order, of a factor whose keys are `keys` with offsets.
std::vector<int> layoutColumns(const CliqueLayout& L, const std::vector<Key>& keys) {
  std::vector<int> cols;
  for (Key k : keys) {
    const int i = L.find(k);
    EXPECT_GE(i, 0) << k;
    for (int s = L.offsets[i]; s < L.offsets[i + 1]; ++s) cols.push_back(s);
  }
  return cols;
}

// Adds a factor's augmented information [G g; gᵀ f] (over its own keys) into W (layout order).
void scatterAugmented(const CliqueLayout& L, const std::vector<Key>& keys, const Eigen::MatrixXd& I,
                      Eigen::MatrixXd* W) {
  std::vector<int> idx = layoutColumns(L, keys);
  idx.push_back(L.dim());
  ASSERT_EQ(static_cast<int>(idx.size()), I.rows());
  for (std::size_t a = 0; a < idx.size(); ++a)
    for (std::size_t b = 0; b < idx.size(); ++b) (*W)(idx[a], idx[b]) += I(a, b);
}

Eigen::MatrixXd jointAugmented(const CliqueLayout& L, const Gathered& g) {
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(L.dim() + 1, L.dim() + 1);
  for (const auto& j : g.jacobians) scatterAugmented(L, j.keys(), j.matrix().transpose() * j.matrix(), &W);
  for (const auto& h : g.hessians) scatterAugmented(L, h.keys(), h.augmentedInformation(), &W);
  for (const auto& sf : g.schurs) {
    // [D d; dᵀ c] - U·Uᵀ from the factor's own blocks.
    Eigen::MatrixXd I = -sf.U() * sf.U().transpose();
    for (int i = 0; i < sf.numKeys(); ++i) {
      I.block(sf.offset(i), sf.offset(i), sf.dim(i), sf.dim(i)) += sf.D(i);
      I.block(sf.offset(i), sf.cols(), sf.dim(i), 1) += sf.d(i);
      I.block(sf.cols(), sf.offset(i), 1, sf.dim(i)) += sf.d(i).transpose();
    }
    I(sf.cols(), sf.cols()) += sf.c();
    scatterAugmented(L, sf.keys(), I, &W);
  }
  return W;
}

Eigen::MatrixXd marginalAugmented(const CliqueLayout& L, const CliqueMarginal& m) {
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(L.dim() + 1, L.dim() + 1);
  if (const auto* j = std::get_if<JacobianFactor>(&m)) {
    scatterAugmented(L, j->keys(), j->matrix().transpose() * j->matrix(), &W);
  } else if (const auto* h = std::get_if<HessianFactor>(&m)) {
    scatterAugmented(L, h->keys(), h->augmentedInformation(), &W);
  }
  return W;
}

std::vector<Key> marginalKeys(const CliqueMarginal& m) {
  if (const auto* j = std::get_if<JacobianFactor>(&m)) return j->keys();
  if (const auto* h = std::get_if<HessianFactor>(&m)) return h->keys();
  return {};
}

double maxAbs(const Eigen::MatrixXd& M) { return M.size() == 0 ? 0.0 : M.cwiseAbs().maxCoeff(); }

// A random clique: 1..5 keys of dimensions 1..6, with a random number of frontals, random
// Jacobian and Hessian factors on random subsets, and enough information for a unique
// solution (a square well-conditioned factor on every key).
struct RandomClique {
  CliqueLayout layout;
  Gathered factors;
};

RandomClique randomClique(std::mt19937& rng, int trial) {
  RandomClique rc;
  const int num_keys = 1 + static_cast<int>(rng() % 5);
  std::vector<Key> keys;
  std::vector<int> dims;
  for (int k = 0; k < num_keys; ++k) {
    keys.push_back(Key(static_cast<char>('a' + k), 10 + trial));
    dims.push_back(1 + static_cast<int>(rng() % 6));
  }
  rc.layout = makeLayout(keys, dims, 1 + static_cast<int>(rng() % num_keys));
  const CliqueLayout& L = rc.layout;
  for (int k = 0; k < num_keys; ++k) {
    JacobianFactor jf;
    jf.reset({keys[k]}, {dims[k]}, dims[k]);
    jf.matrix().leftCols(dims[k]) =
        Eigen::MatrixXd::Identity(dims[k], dims[k]) + 0.3 * test::randomMatrix(rng, dims[k], dims[k]);
    jf.b() = test::randomVectorX(rng, dims[k]);
    if (rng() % 2 == 0) {
      rc.factors.jacobians.push_back(std::move(jf));
    } else {
      rc.factors.hessians.emplace_back(jf);
    }
  }
  const int extra = static_cast<int>(rng() % 6);
  for (int f = 0; f < extra; ++f) {
    const std::vector<Key> fk = randomKeys(rng, L);
    const int rows = 1 + static_cast<int>(rng() % 8);
    const int kind = static_cast<int>(rng() % 4);
    if (kind == 0) {
      rc.factors.hessians.push_back(randomHessian(rng, L, fk, rows));
    } else if (kind == 1) {
      rc.factors.schurs.push_back(randomSchur(rng, L, fk));
    } else {
      rc.factors.jacobians.push_back(randomJacobian(rng, L, fk, rows));
    }
  }
  return rc;
}

TEST(CliqueElimination, ConditionalAndMarginalReproduceTheJointQuadratic) {
  std::mt19937 rng(7);
  int with_separator = 0, without = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const RandomClique rc = randomClique(rng, trial);
    const CliqueLayout& L = rc.layout;
    const int n = L.dim(), nf = L.frontalDim(), ns = L.separatorDim();
    (ns > 0 ? with_separator : without)++;
    const Eigen::MatrixXd joint = jointAugmented(L, rc.factors);
    const double scale = std::max(1.0, maxAbs(joint));
    for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
      const std::string name = fac == Factorization::kCholesky ? "Cholesky" : "QR";
      SCOPED_TRACE(name + " trial " + std::to_string(trial));
      Eigen::MatrixXd C;
      CliqueMarginal marginal;
      const Status st = eliminateInto(L, rc.factors.list(), fac, &C, &marginal);
      ASSERT_TRUE(st.isOk()) << st.toString();
      ASSERT_EQ(C.rows(), nf);
      ASSERT_EQ(C.cols(), n + 1);
      // R_FF upper triangular with a positive diagonal.
      const Eigen::MatrixXd R = C.leftCols(nf);
      EXPECT_LT(maxAbs(R.triangularView<Eigen::StrictlyLower>().toDenseMatrix()), 1e-300);
      EXPECT_GT(R.diagonal().minCoeff(), 0.0);
      // The marginal: none without a separator; Hessian for Cholesky, Jacobian for QR.
      if (ns == 0) {
        EXPECT_TRUE(std::holds_alternative<std::monostate>(marginal));
      } else if (fac == Factorization::kCholesky) {
        EXPECT_TRUE(std::holds_alternative<HessianFactor>(marginal));
      } else {
        EXPECT_TRUE(std::holds_alternative<JacobianFactor>(marginal));
      }
      if (ns > 0) {
        std::vector<Key> mk = marginalKeys(marginal);
        std::vector<Key> sep(L.keys.begin() + L.num_frontals, L.keys.end());
        std::sort(mk.begin(), mk.end());
        std::sort(sep.begin(), sep.end());
        EXPECT_EQ(mk, sep);
      }
      // Cᵀ·C + marginal = joint augmented information (the constant is lost at a root).
      Eigen::MatrixXd rebuilt = C.transpose() * C + marginalAugmented(L, marginal);
      Eigen::MatrixXd diff = rebuilt - joint;
      if (ns == 0) diff(n, n) = 0.0;
      EXPECT_LT(maxAbs(diff), 1e-10 * scale);
      // The same as errors: Σ factor errors(δ) = ½‖R·δ - d‖² + marginal(δ_S) (+ a constant
      // without a separator), at random δ.
      double constant = 0.0;
      for (int rep = 0; rep < 3; ++rep) {
        VectorValues delta;
        Eigen::VectorXd stacked(n + 1);
        for (std::size_t k = 0; k < L.keys.size(); ++k) {
          const int d = L.offsets[k + 1] - L.offsets[k];
          const Eigen::VectorXd v = test::randomVectorX(rng, d, 2.0);
          delta.insertOrAssign(L.keys[k], v);
          stacked.segment(L.offsets[k], d) = v;
        }
        stacked[n] = -1.0;
        double sum = 0.0;
        for (const auto& j : rc.factors.jacobians) sum += j.error(delta);
        for (const auto& h : rc.factors.hessians) sum += h.error(delta);
        for (const auto& sf : rc.factors.schurs) {
          HessianFactor h;
          sf.toHessian(&h);
          sum += h.error(delta);
        }
        double model = 0.5 * (C * stacked).squaredNorm();
        if (const auto* j = std::get_if<JacobianFactor>(&marginal)) model += j->error(delta);
        if (const auto* h = std::get_if<HessianFactor>(&marginal)) model += h->error(delta);
        if (ns == 0 && rep == 0) constant = sum - model;
        EXPECT_NEAR(sum, model + constant, 1e-9 * std::max(1.0, std::abs(sum)));
      }
    }
  }
  EXPECT_GT(with_separator, 50);
  EXPECT_GT(without, 20);
}

TEST(CliqueElimination, CholeskyAndQrGiveTheSameConditional) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const RandomClique rc = randomClique(rng, trial);
    Eigen::MatrixXd C_chol, C_qr;
    CliqueMarginal m_chol, m_qr;
    ASSERT_TRUE(eliminateInto(rc.layout, rc.factors.list(), Factorization::kCholesky, &C_chol, &m_chol).isOk());
    ASSERT_TRUE(eliminateInto(rc.layout, rc.factors.list(), Factorization::kQr, &C_qr, &m_qr).isOk());
    const double scale = std::max(1.0, maxAbs(C_chol));
    EXPECT_LT(maxAbs(C_chol - C_qr), 1e-10 * scale) << "trial " << trial << "\nCholesky\n"
                                                     << C_chol << "\nQR\n" << C_qr;
    // Both marginals are the same quadratic on the separator (up to the constant).
    Eigen::MatrixXd d = marginalAugmented(rc.layout, m_chol) - marginalAugmented(rc.layout, m_qr);
    d(rc.layout.dim(), rc.layout.dim()) = 0.0;
    EXPECT_LT(maxAbs(d), 1e-10 * scale) << "trial " << trial;
  }
}

TEST(SchurFactor, FactoredFormIsTheSchurComplementOfThePoint) {
  // Pose-like (6) and other key dimensions, in the layout's order or shuffled.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Key> keys;
    std::vector<int> dims;
    const int m = 1 + static_cast<int>(rng() % 8);
    for (int k = 0; k < m; ++k) {
      keys.push_back(Key('x', k));
      dims.push_back(trial % 2 == 0 ? 6 : 1 + static_cast<int>(rng() % 6));
    }
    const CliqueLayout L = makeLayout(keys, dims, m);
    std::vector<Key> fk = keys;
    std::shuffle(fk.begin(), fk.end(), rng);
    Eigen::MatrixXd dense;
    const SchurFactor sf = randomSchur(rng, L, fk, &dense);
    HessianFactor h;
    sf.toHessian(&h);
    ASSERT_EQ(h.keys(), fk);
    EXPECT_LT(maxAbs(h.augmentedInformation() - dense), 1e-9 * std::max(1.0, maxAbs(dense)))
        << "trial " << trial;
  }
}

TEST(CliqueElimination, SchurFactorEliminatesLikeItsDenseHessian) {
  // The factored scatter (6x6 fast path, mixed dimensions, keys in any clique order) must
  // give the conditional and marginal of the same factors gathered as dense Hessians.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const int num_keys = 2 + static_cast<int>(rng() % 6);
    std::vector<Key> keys;
    std::vector<int> dims;
    for (int k = 0; k < num_keys; ++k) {
      keys.push_back(Key('p', k));
      dims.push_back(rng() % 3 == 0 ? 1 + static_cast<int>(rng() % 6) : 6);
    }
    const CliqueLayout L = makeLayout(keys, dims, 1 + static_cast<int>(rng() % num_keys));
    Gathered schur, dense;
    for (int k = 0; k < num_keys; ++k) {  // every key determined
      dense.jacobians.push_back(randomJacobian(rng, L, {keys[k]}, dims[k] + 1));
    }
    schur.jacobians = dense.jacobians;
    for (int f = 0; f < 4; ++f) {
      schur.schurs.push_back(randomSchur(rng, L, randomKeys(rng, L)));
      HessianFactor h;
      schur.schurs.back().toHessian(&h);
      dense.hessians.push_back(h);
    }
    Eigen::MatrixXd C_schur, C_dense;
    CliqueMarginal m_schur, m_dense;
    ASSERT_TRUE(eliminateInto(L, schur.list(), Factorization::kCholesky, &C_schur, &m_schur).isOk());
    ASSERT_TRUE(eliminateInto(L, dense.list(), Factorization::kCholesky, &C_dense, &m_dense).isOk());
    const double scale = std::max(1.0, maxAbs(C_dense));
    EXPECT_LT(maxAbs(C_schur - C_dense), 1e-9 * scale) << "trial " << trial;
    EXPECT_LT(maxAbs(marginalAugmented(L, m_schur) - marginalAugmented(L, m_dense)), 1e-9 * scale * scale)
        << "trial " << trial;
  }
}

TEST(CliqueElimination, EliminatingInTwoStepsEqualsOneStep) {
  // Eliminating F, then its marginal together with the factors on S alone (S as frontals),
  // gives the same conditional on S as eliminating F ∪ S at once.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    const std::vector<Key> keys = {Key('f', trial), Key('g', trial), Key('s', trial)};
    const std::vector<int> dims = {2, 3, 4};
    const CliqueLayout all = makeLayout(keys, dims, 3);
    const CliqueLayout first = makeLayout(keys, dims, 2);
    const CliqueLayout second = makeLayout({keys[2]}, {4}, 1);
    Gathered on_f, on_s;
    on_f.jacobians.push_back(randomJacobian(rng, all, {keys[1], keys[0]}, 6));
    on_f.jacobians.push_back(randomJacobian(rng, all, {keys[2], keys[1]}, 5));
    on_f.hessians.push_back(randomHessian(rng, all, {keys[0], keys[2]}, 3));
    on_s.jacobians.push_back(randomJacobian(rng, all, {keys[2]}, 5));
    for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
      Gathered everything = on_f;
      everything.jacobians.push_back(on_s.jacobians[0]);
      Eigen::MatrixXd C_all, C1, C2;
      CliqueMarginal m_all, m1, m2;
      ASSERT_TRUE(eliminateInto(all, everything.list(), fac, &C_all, &m_all).isOk());
      ASSERT_TRUE(eliminateInto(first, on_f.list(), fac, &C1, &m1).isOk());
      std::vector<GatheredFactor> g2 = on_s.list();
      g2.push_back(gathered(m1));
      ASSERT_TRUE(eliminateInto(second, g2, fac, &C2, &m2).isOk());
      EXPECT_LT(maxAbs(C1 - C_all.topRows(5)), 1e-10 * std::max(1.0, maxAbs(C_all))) << "trial " << trial;
      Eigen::MatrixXd C_all_s(4, 5);
      C_all_s << C_all.block(5, 5, 4, 4), C_all.col(9).tail(4);
      EXPECT_LT(maxAbs(C2 - C_all_s), 1e-10 * std::max(1.0, maxAbs(C_all))) << "trial " << trial;
    }
  }
}

// ---- undetermined frontals ----------------------------------------------------------------

void expectNotPositiveDefiniteAt(const CliqueLayout& L, const Gathered& g, Key culprit, const std::string& what) {
  for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
    const std::string name = fac == Factorization::kCholesky ? "Cholesky" : "QR";
    Eigen::MatrixXd C;
    CliqueMarginal marginal;
    const Status st = eliminateInto(L, g.list(), fac, &C, &marginal);
    EXPECT_EQ(st.code(), StatusCode::kNotPositiveDefinite)
        << name << ", " << what << ": " << st.toString() << "\nconditional\n" << C;
    EXPECT_NE(st.message().find(culprit.toString()), std::string::npos)
        << name << ", " << what << ": message does not name " << culprit << ": " << st.message();
  }
}

TEST(CliqueElimination, FrontalWithoutInformationIsNotPositiveDefinite) {
  std::mt19937 rng(7);
  const Key a('a', 1), b('b', 1), c('c', 1);
  // a and c are determined; b (second frontal) appears in no factor.
  {
    const CliqueLayout L = makeLayout({a, b, c}, {3, 2, 4}, 2);
    Gathered g;
    g.jacobians.push_back(randomJacobian(rng, L, {a, c}, 8));
    g.jacobians.push_back(randomJacobian(rng, L, {c}, 4));
    expectNotPositiveDefiniteAt(L, g, b, "b in no factor");
  }
  // Now b is the first frontal.
  {
    const CliqueLayout L = makeLayout({b, a, c}, {2, 3, 4}, 2);
    Gathered g;
    g.jacobians.push_back(randomJacobian(rng, L, {a, c}, 8));
    g.hessians.push_back(randomHessian(rng, L, {a}, 4));
    expectNotPositiveDefiniteAt(L, g, b, "b first, in no factor");
  }
  // b appears in a factor but with all-zero columns.
  {
    const CliqueLayout L = makeLayout({a, b}, {3, 2}, 2);
    Gathered g;
    JacobianFactor jf = randomJacobian(rng, L, {b, a}, 6);
    jf.A(0).setZero();
    g.jacobians.push_back(jf);
    expectNotPositiveDefiniteAt(L, g, b, "b with zero columns");
  }
}

TEST(CliqueElimination, FrontalDeterminedOnlyUpToAGaugeIsNotPositiveDefinite) {
  // Two frontals tied only by a relative measurement W·(x_b - x_a) = z: their sum is free,
  // so b's pivot is zero in exact arithmetic (and only rounding error in floating point).
  std::mt19937 rng(7);
  const Key a('a', 2), b('b', 2), c('c', 2);
  for (int trial = 0; trial < 20; ++trial) {
    const int d = trial % 2 == 0 ? 3 : 6;
    const CliqueLayout L = makeLayout({a, b, c}, {d, d, 2}, 2);
    const Eigen::MatrixXd W = trial < 2 ? Eigen::MatrixXd::Identity(d, d)
                                        : Eigen::MatrixXd(test::randomSpd(rng, d).llt().matrixU());
    JacobianFactor rel;
    rel.reset({a, b}, {d, d}, d);
    rel.A(0) = -W;
    rel.A(1) = W;
    rel.b() = test::randomVectorX(rng, d);
    Gathered g;
    g.jacobians.push_back(rel);
    g.jacobians.push_back(randomJacobian(rng, L, {c}, 3));
    expectNotPositiveDefiniteAt(L, g, b, "relative-only pair, trial " + std::to_string(trial));
  }
}

TEST(CliqueElimination, UnanchoredCycleIsNotPositiveDefinite) {
  // Three frontals a, b, c tied by relative measurements around a cycle, W_i·(x_j - x_i) = z,
  // with random noise: the common translation is free, so c's pivot is zero in exact
  // arithmetic. Rounding leaves a pivot of about 1e-15·‖W‖², whose square root (1e-8·‖W‖)
  // looks like a healthy diagonal unless it is compared with the information it started
  // from.
  std::mt19937 rng(7);
  const Key a('a', 3), b('b', 3), c('c', 3);
  const CliqueLayout L = makeLayout({a, b, c}, {3, 3, 3}, 3);
  int undetected[2] = {0, 0};
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<JacobianFactor> rel(3);
    const Key ends[3][2] = {{a, b}, {b, c}, {a, c}};
    for (int f = 0; f < 3; ++f) {
      const Eigen::MatrixXd W = test::randomSpd(rng, 3, 0.01, 100.0).llt().matrixU();
      rel[f].reset({ends[f][0], ends[f][1]}, {3, 3}, 3);
      rel[f].A(0) = -W;
      rel[f].A(1) = W;
      rel[f].b() = test::randomVectorX(rng, 3);
    }
    std::vector<GatheredFactor> g;
    for (const auto& f : rel) g.push_back(GatheredFactor{&f, nullptr});
    for (int fi = 0; fi < 2; ++fi) {
      const Factorization fac = fi == 0 ? Factorization::kCholesky : Factorization::kQr;
      Eigen::MatrixXd C;
      CliqueMarginal marginal;
      const Status st = eliminateInto(L, g, fac, &C, &marginal);
      if (st.code() != StatusCode::kNotPositiveDefinite) {
        if (++undetected[fi] <= 3) {
          ADD_FAILURE() << (fi == 0 ? "Cholesky" : "QR") << " trial " << trial << ": " << st.toString()
                        << ", diagonal of R: " << C.diagonal().transpose();
        }
      } else {
        EXPECT_NE(st.message().find(c.toString()), std::string::npos) << st.message();
      }
    }
  }
  EXPECT_EQ(undetected[0], 0) << "Cholesky accepted " << undetected[0] << " of 300 singular cliques";
  EXPECT_EQ(undetected[1], 0) << "QR accepted " << undetected[1] << " of 300 singular cliques";
}

}  // namespace
}  // namespace canopy
