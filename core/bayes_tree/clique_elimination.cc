#include "core/bayes_tree/clique_elimination.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/common/check.h"

namespace canopy {

GatheredFactor gathered(const CliqueMarginal& marginal) {
  GatheredFactor g;
  if (const auto* j = std::get_if<JacobianFactor>(&marginal)) g.jacobian = j;
  if (const auto* h = std::get_if<HessianFactor>(&marginal)) g.hessian = h;
  // Internal invariant: only cliques with a parent are gathered, and those always hold one.
  CANOPY_CHECK(g.jacobian != nullptr || g.hessian != nullptr) << "an empty clique marginal";
  return g;
}

int CliqueLayout::find(Key key) const {
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] == key) return static_cast<int>(i);
  }
  return -1;
}

namespace {

// The position of `key` in the clique, searched from `start` on and then from the front
// (-1 when absent).
int findFrom(const CliqueLayout& layout, Key key, int start) {
  const int n = static_cast<int>(layout.keys.size());
  for (int i = start; i < n; ++i) {
    if (layout.keys[i] == key) return i;
  }
  for (int i = 0; i < std::min(start, n); ++i) {
    if (layout.keys[i] == key) return i;
  }
  return -1;
}

// The positions in the clique of a factor's keys. Each search starts after the previous
// key's position: a smart factor's poses are in time order, as the window's elimination
// order mostly is, so most keys are found at the first comparison instead of after a scan
// of the clique (a clique of a long-track window gathers ~150 factors of ~20 keys).
void positionsOf(const CliqueLayout& layout, const std::vector<Key>& keys, std::vector<int>* pos) {
  pos->resize(keys.size());
  int start = 0;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    (*pos)[k] = findFrom(layout, keys[k], start);
    start = (*pos)[k] + 1;
    // Internal invariant: symbolic elimination put every key of the clique's factors in it.
    CANOPY_CHECK((*pos)[k] >= 0) << "factor key " << keys[k] << " is not in the clique";
  }
}

// A maximal run of a factor's keys that are consecutive in the clique too: one block of
// the factor's information maps onto one block of the clique's (both key orders follow the
// elimination order, so a child's marginal is usually a few runs, not one block per key).
struct Run {
  int factor_offset;
  int clique_offset;
  int dim;
};

template <class F>
void runsOf(const CliqueLayout& layout, const F& factor, const std::vector<int>& pos,
            std::vector<Run>* runs) {
  runs->clear();
  for (int a = 0; a < factor.numKeys(); ++a) {
    if (a > 0 && pos[a] == pos[a - 1] + 1) {
      runs->back().dim += factor.dim(a);
    } else {
      runs->push_back({factor.offset(a), layout.offsets[pos[a]], factor.dim(a)});
    }
  }
}

// Adds the symmetric augmented information I = [G g; gᵀ f] of a factor (rows and columns
// of its keys in `runs`) to the lower triangle of W, in clique order (W's strict upper
// triangle is never read).
template <class M>
void scatterAugmented(const std::vector<Run>& runs, int factor_cols,
                      const Eigen::Ref<const Eigen::MatrixXd>& I, M* W) {
  const int n = static_cast<int>(W->rows()) - 1;
  for (const Run& a : runs) {
    for (const Run& b : runs) {
      if (a.clique_offset < b.clique_offset) continue;  // lower triangle only
      if (&a != &b) {
        W->block(a.clique_offset, b.clique_offset, a.dim, b.dim) +=
            I.block(a.factor_offset, b.factor_offset, a.dim, b.dim);
        continue;
      }
      // A diagonal block: its lower triangle, column by column.
      for (int c = 0; c < a.dim; ++c) {
        W->col(a.clique_offset + c).segment(a.clique_offset + c, a.dim - c) +=
            I.col(a.factor_offset + c).segment(a.factor_offset + c, a.dim - c);
      }
    }
    W->block(n, a.clique_offset, 1, a.dim) += I.block(factor_cols, a.factor_offset, 1, a.dim);
  }
  (*W)(n, n) += I(factor_cols, factor_cols);
}

// dst = the symmetric matrix whose lower triangle is src's, in one pass over src: the lower
// triangle column by column (contiguous), then each tile above the diagonal from its mirror
// tile already in dst (both in cache), instead of a strided transposed copy of the whole
// triangle. The marginal of a large clique is most of its memory traffic.
template <class Src, class Dst>
void copySymmetricFromLower(const Src& src, Dst* dst) {
  const int n = static_cast<int>(src.rows());
  for (int j = 0; j < n; ++j) dst->col(j).tail(n - j) = src.col(j).tail(n - j);
  constexpr int kTile = 8;
  for (int j0 = 0; j0 < n; j0 += kTile) {
    const int bj = std::min(kTile, n - j0);
    // The diagonal tile's strict upper part.
    for (int j = j0 + 1; j < j0 + bj; ++j) {
      dst->col(j).segment(j0, j - j0) = dst->row(j).segment(j0, j - j0).transpose();
    }
    for (int i0 = j0 + kTile; i0 < n; i0 += kTile) {
      const int bi = std::min(kTile, n - i0);
      if (bi == kTile && bj == kTile) {
        dst->template block<kTile, kTile>(j0, i0) =
            dst->template block<kTile, kTile>(i0, j0).transpose();
      } else {
        dst->block(j0, i0, bj, bi) = dst->block(i0, j0, bi, bj).transpose();
      }
    }
  }
}

// The compact rows [r0, r1) of U_all that one SchurFactor's keys lie in (its keys follow the
// clique's order, so they are one interval, with the rows of keys it does not touch between),
// and where its positions start in ScatterWorkspace::schur_pos.
struct SchurSpan {
  int r0;
  int r1;
  int factor;
  int pos_begin;
};

// Reused between calls (per thread): key positions, runs, a Jacobian factor's
// information, and the stacked low-rank parts of the SchurFactors. The matrices only grow
// (GrowMatrix): cliques of every size pass through one thread's workspace, and a resized
// Eigen::MatrixXd would allocate for each of them.
struct ScatterWorkspace {
  std::vector<int> pos;
  std::vector<Run> runs;
  GrowMatrix work;
  std::vector<const SchurFactor*> schurs;
  std::vector<int> compact;      // by clique key: its row offset in U_all, or -1
  std::vector<int> schur_pos;    // the clique positions of every SchurFactor's keys, in turn
  std::vector<SchurSpan> spans;  // one per SchurFactor, ordered by first row
  GrowMatrix U_all;              // the U of every SchurFactor, side by side, compact rows
  GrowMatrix UUt;                // -U_all·U_allᵀ (lower triangle)
  GrowMatrix W;                  // eliminateCholesky's augmented Hessian
  GrowMatrix H_diag;             // its frontal diagonal before the factorization
};

// The block-diagonal part [D d; dᵀ c] of a SchurFactor, into the lower triangle of W.
template <class M>
void addSchurDiagonal(const CliqueLayout& layout, const SchurFactor& sf,
                      const std::vector<int>& pos, M* W) {
  const int n = static_cast<int>(W->rows()) - 1;
  for (int i = 0; i < sf.numKeys(); ++i) {
    const int ci = layout.offsets[pos[i]];
    const int di = sf.dim(i);
    // Whole block: its strict upper half is never read (as for the rest of W).
    W->block(ci, ci, di, di) += sf.D(i);
    W->block(n, ci, 1, di) += sf.d(i).transpose();
  }
  (*W)(n, n) += sf.c();
}

// The low-rank parts of all the clique's SchurFactors: -Σ_f U_f·U_fᵀ, on the compact rows of
// the clique keys that some SchurFactor touches (plus the gradient row). A factor's U_f is
// non-zero only on the rows of its own keys, an interval of the compact rows: a track's
// poses are consecutive keyframes, and with tracks that live through the window they start
// at different keyframes. So the factors are grouped by first row, and each group is one
// symmetric rank-3m update (Eigen's blocked kernel) on its rows only, [r0, r1) and the gradient
// row, instead of one update of all rows by all factors, whose flops on the zero rows of the
// younger tracks were most of it. Then the blocks of -U·Uᵀ are added to W by runs of keys
// consecutive both in U and in the clique.
template <class M>
void addSchurLowRank(const CliqueLayout& layout, ScatterWorkspace* ws, M* W) {
  const int n = static_cast<int>(W->rows()) - 1;
  const int num_keys = static_cast<int>(layout.keys.size());
  std::vector<int>& compact = ws->compact;
  compact.assign(num_keys, -1);
  ws->schur_pos.clear();
  ws->spans.clear();
  for (std::size_t f = 0; f < ws->schurs.size(); ++f) {
    positionsOf(layout, ws->schurs[f]->keys(), &ws->pos);
    // r0, r1 hold the first and last clique positions until the compact rows are known.
    SchurSpan span{num_keys, -1, static_cast<int>(f), static_cast<int>(ws->schur_pos.size())};
    for (int p : ws->pos) {
      compact[p] = 0;
      span.r0 = std::min(span.r0, p);
      span.r1 = std::max(span.r1, p);
      ws->schur_pos.push_back(p);
    }
    ws->spans.push_back(span);
  }
  int rows = 0;
  for (int k = 0; k < num_keys; ++k) {
    if (compact[k] < 0) continue;
    compact[k] = rows;
    rows += layout.offsets[k + 1] - layout.offsets[k];
  }
  for (SchurSpan& span : ws->spans) {
    if (span.r1 < 0) {  // a factor without keys (a degenerate one): only its constant term
      span.r0 = span.r1 = 0;
      continue;
    }
    const int last = span.r1;
    span.r0 = compact[span.r0];
    span.r1 = compact[last] + layout.offsets[last + 1] - layout.offsets[last];
  }
  // By end row, ties by factor: a fixed order, so the sums are the same on every run.
  std::sort(ws->spans.begin(), ws->spans.end(), [](const SchurSpan& a, const SchurSpan& b) {
    return a.r1 != b.r1 ? a.r1 < b.r1 : a.factor < b.factor;
  });
  constexpr int kRank = SchurFactor::kRank;
  // Columns in span order. Only the rows of a factor's group are written (zeros where it has
  // no key) and read; the rest of U_all keeps whatever it held.
  ws->U_all.reshape(rows + 1, kRank * static_cast<int>(ws->spans.size()));
  ws->UUt.reshape(rows + 1, rows + 1);
  Eigen::Map<Eigen::MatrixXd> U_all = ws->U_all.matrix();
  Eigen::Map<Eigen::MatrixXd> UUt = ws->UUt.matrix();
  UUt.setZero();
  const int num_spans = static_cast<int>(ws->spans.size());
  for (int g = 0; g < num_spans;) {
    const int r1 = ws->spans[g].r1;
    int r0 = ws->spans[g].r0;
    int e = g;
    for (; e < num_spans && ws->spans[e].r1 == r1; ++e) r0 = std::min(r0, ws->spans[e].r0);
    const int m = r1 - r0;
    for (int s = g; s < e; ++s) {
      const SchurSpan& span = ws->spans[s];
      const SchurFactor& sf = *ws->schurs[span.factor];
      const int c = kRank * s;
      U_all.block(r0, c, m, kRank).setZero();
      for (int i = 0; i < sf.numKeys(); ++i) {
        U_all.block(compact[ws->schur_pos[span.pos_begin + i]], c, sf.dim(i), kRank) = sf.U(i);
      }
      U_all.block(rows, c, 1, kRank) = sf.ub();
    }
    const auto top = U_all.block(r0, kRank * g, m, kRank * (e - g));
    const auto ub = U_all.block(rows, kRank * g, 1, kRank * (e - g));
    UUt.block(r0, r0, m, m).template selfadjointView<Eigen::Lower>().rankUpdate(top, -1.0);
    UUt.block(rows, r0, 1, m).noalias() -= ub * top.transpose();
    UUt(rows, rows) -= ub.squaredNorm();
    g = e;
  }
  // Runs of touched keys that are consecutive in the clique: compact and clique offsets
  // then advance together.
  ws->runs.clear();
  for (int k = 0; k < num_keys; ++k) {
    if (compact[k] < 0) continue;
    const int dim = layout.offsets[k + 1] - layout.offsets[k];
    if (k > 0 && compact[k - 1] >= 0) {
      ws->runs.back().dim += dim;
    } else {
      ws->runs.push_back({compact[k], layout.offsets[k], dim});
    }
  }
  for (const Run& a : ws->runs) {
    for (const Run& b : ws->runs) {
      if (b.clique_offset > a.clique_offset) break;
      if (&a != &b) {
        W->block(a.clique_offset, b.clique_offset, a.dim, b.dim) +=
            UUt.block(a.factor_offset, b.factor_offset, a.dim, b.dim);
        continue;
      }
      for (int c = 0; c < a.dim; ++c) {
        W->col(a.clique_offset + c).segment(a.clique_offset + c, a.dim - c) +=
            UUt.col(a.factor_offset + c).segment(a.factor_offset + c, a.dim - c);
      }
    }
    W->block(n, a.clique_offset, 1, a.dim) += UUt.block(rows, a.factor_offset, 1, a.dim);
  }
  (*W)(n, n) += UUt(rows, rows);
}

// Adds a gathered factor's augmented information to the lower triangle of W. A Jacobian
// factor's [A b]ᵀ[A b] is formed at the factor's own size and then scattered (never at
// the clique's size).
template <class M>
void addToAugmented(const CliqueLayout& layout, const GatheredFactor& factor, M* W,
                    ScatterWorkspace* ws) {
  positionsOf(layout, factor.keys(), &ws->pos);
  if (const SchurFactor* sf = factor.schur) {
    addSchurDiagonal(layout, *sf, ws->pos, W);
    ws->schurs.push_back(sf);
    return;
  }
  if (const JacobianFactor* jf = factor.jacobian) {
    if (jf->rows() == 0) return;
    const int m = jf->cols() + 1;
    ws->work.reshape(m, m);
    Eigen::Map<Eigen::MatrixXd> work = ws->work.matrix();
    work.setZero();
    work.selfadjointView<Eigen::Lower>().rankUpdate(jf->matrix().transpose());
    work.triangularView<Eigen::StrictlyUpper>() = work.transpose();
    runsOf(layout, *jf, ws->pos, &ws->runs);
    scatterAugmented(ws->runs, jf->cols(), work, W);
    return;
  }
  runsOf(layout, *factor.hessian, ws->pos, &ws->runs);
  scatterAugmented(ws->runs, factor.hessian->cols(), factor.hessian->augmentedInformation(), W);
}

// All the gathered factors' augmented information, into the lower triangle of W.
template <class M>
void addAllToAugmented(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors, M* W,
                       ScatterWorkspace* ws) {
  ws->schurs.clear();
  for (const GatheredFactor& f : factors) addToAugmented(layout, f, W, ws);
  if (!ws->schurs.empty()) addSchurLowRank(layout, ws, W);
}

// First pivot index at which an unblocked Cholesky of the lower-triangular symmetric M
// breaks down (only called after Eigen's LLT failed, to name the variable).
int failingPivot(const Eigen::MatrixXd& M_lower, int n) {
  Eigen::MatrixXd L = M_lower.topLeftCorner(n, n).triangularView<Eigen::Lower>();
  for (int j = 0; j < n; ++j) {
    const double d = L(j, j) - L.row(j).head(j).squaredNorm();
    if (!(d > 0.0)) return j;
    L(j, j) = std::sqrt(d);
    for (int i = j + 1; i < n; ++i)
      L(i, j) = (L(i, j) - L.row(i).head(j).dot(L.row(j).head(j))) / L(j, j);
  }
  return n - 1;
}

// A pivot is accepted when it keeps at least this fraction of the information its variable
// had before elimination (R_jj² ≥ kPivotTolerance·H_jj). A variable the other factors do
// not determine keeps only rounding noise, ~1e-16 of it; genuinely ill-conditioned but
// determined variables keep far more.
constexpr double kPivotTolerance = 1e-12;

void separatorOf(const CliqueLayout& layout, std::vector<Key>* keys, std::vector<int>* dims) {
  keys->clear();
  dims->clear();
  for (std::size_t k = layout.num_frontals; k < layout.keys.size(); ++k) {
    keys->push_back(layout.keys[k]);
    dims->push_back(layout.offsets[k + 1] - layout.offsets[k]);
  }
}

Status nonFinite(const CliqueLayout& layout) {
  return Status(StatusCode::kNonFinite,
                "non-finite information gathered on key " + layout.keys.front().toString());
}

Status notPositiveDefinite(const CliqueLayout& layout, int scalar) {
  int k = 0;
  while (k + 1 < static_cast<int>(layout.keys.size()) && layout.offsets[k + 1] <= scalar) ++k;
  return Status(StatusCode::kNotPositiveDefinite, "the system is singular or indefinite at key " +
                                                      layout.keys[k].toString() +
                                                      " (not enough factors constrain it)");
}

Status eliminateCholesky(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors,
                         GrowMatrix* conditional, CliqueMarginal* marginal) {
  const int n = layout.dim();
  const int nf = layout.frontalDim();
  const int ns = n - nf;
  // The augmented Hessian lives in a per-thread buffer that only grows: a large clique is
  // re-eliminated at most updates, and a fresh allocation of its matrix each time costs an
  // mmap, page faults and an munmap.
  thread_local ScatterWorkspace ws;
  ws.W.reshape(n + 1, n + 1);
  Eigen::Map<Eigen::MatrixXd> W = ws.W.matrix();
  // Only W's lower triangle is ever read (its strict upper part keeps whatever the buffer
  // held, and the scatter may add to it harmlessly).
  for (int j = 0; j <= n; ++j) W.col(j).tail(n + 1 - j).setZero();
  addAllToAugmented(layout, factors, &W, &ws);
  if (!W.diagonal().allFinite()) return nonFinite(layout);
  // Partial Cholesky: W_FF = L·Lᵀ, then [R_FS d] = L⁻¹·[W_SF; W_bF]ᵀ and the Schur
  // complement on (S, b) is W_(S,b)(S,b) - [R_FS d]ᵀ[R_FS d].
  ws.H_diag.reshape(nf, 1);
  Eigen::Map<Eigen::MatrixXd> H_diag = ws.H_diag.matrix();
  H_diag = W.diagonal().head(nf);
  Eigen::Ref<Eigen::MatrixXd> W_FF = W.topLeftCorner(nf, nf);
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(W_FF);
  if (llt.info() != Eigen::Success) {
    Eigen::MatrixXd fresh = Eigen::MatrixXd::Zero(n + 1, n + 1);
    addAllToAugmented(layout, factors, &fresh, &ws);
    return notPositiveDefinite(layout, failingPivot(fresh, nf));
  }
  for (int j = 0; j < nf; ++j) {
    if (!std::isfinite(W(j, j))) return nonFinite(layout);
    if (!(W(j, j) * W(j, j) >= kPivotTolerance * H_diag(j))) return notPositiveDefinite(layout, j);
  }
  const auto L = W.topLeftCorner(nf, nf).triangularView<Eigen::Lower>();
  // B = W_(S,b),F (ns+1 x nf); solve B·L⁻ᵀ, i.e. (L⁻¹·Bᵀ)ᵀ.
  auto B = W.bottomLeftCorner(ns + 1, nf);
  L.transpose().solveInPlace<Eigen::OnTheRight>(B);  // B ← B·L⁻ᵀ
  // A non-finite entry gathered on a frontal shows in the conditional, the lower part of
  // W's first nf columns; one only on the separator reaches the parent's conditional
  // through the marginal. O(nf·n), where a check of all of W cost O(n²) every clique.
  for (int j = 0; j < nf; ++j) {
    if (!W.col(j).tail(n + 1 - j).allFinite()) return nonFinite(layout);
  }
  conditional->reshape(nf, n + 1);
  Eigen::Map<Eigen::MatrixXd> C = conditional->matrix();
  C.leftCols(nf) = W.topLeftCorner(nf, nf).transpose().triangularView<Eigen::Upper>();
  C.rightCols(ns + 1) = B.transpose();
  if (ns == 0) {
    *marginal = std::monostate();
    return Status::ok();
  }
  // The Schur complement, in place in W's (S, b) block (its lower triangle).
  auto schur = W.bottomRightCorner(ns + 1, ns + 1);
  schur.selfadjointView<Eigen::Lower>().rankUpdate(B, -1.0);
  thread_local std::vector<Key> sep_keys;
  thread_local std::vector<int> sep_dims;
  separatorOf(layout, &sep_keys, &sep_dims);
  // Into the marginal's own storage when it already holds one (a recycled clique's).
  HessianFactor* h = std::get_if<HessianFactor>(marginal);
  if (h == nullptr) h = &marginal->emplace<HessianFactor>();
  h->reset(sep_keys, sep_dims);
  Eigen::Map<Eigen::MatrixXd> info = h->augmentedInformation();
  copySymmetricFromLower(schur, &info);
  return Status::ok();
}

Status eliminateQr(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors,
                   GrowMatrix* conditional, CliqueMarginal* marginal) {
  const int n = layout.dim();
  const int nf = layout.frontalDim();
  const int ns = n - nf;
  int total_rows = 0;
  std::vector<JacobianFactor> converted(factors.size());
  std::vector<HessianFactor> from_schur(factors.size());
  std::vector<const HessianFactor*> hessian(factors.size(), nullptr);
  for (std::size_t i = 0; i < factors.size(); ++i) {
    if (const JacobianFactor* jf = factors[i].jacobian) {
      total_rows += jf->rows();
      continue;
    }
    hessian[i] = factors[i].hessian;
    if (factors[i].schur != nullptr) {
      factors[i].schur->toHessian(&from_schur[i]);
      hessian[i] = &from_schur[i];
    }
    hessian[i]->toJacobian(&converted[i]);
    total_rows += converted[i].rows();
  }
  Eigen::MatrixXd Ab = Eigen::MatrixXd::Zero(std::max(total_rows, n + 1), n + 1);
  std::vector<int> pos;
  int row = 0;
  for (std::size_t i = 0; i < factors.size(); ++i) {
    positionsOf(layout, factors[i].keys(), &pos);
    if (const JacobianFactor* jf = factors[i].jacobian) {
      for (int k = 0; k < jf->numKeys(); ++k) {
        Ab.block(row, layout.offsets[pos[k]], jf->rows(), jf->dim(k)) = jf->A(k);
      }
      Ab.block(row, n, jf->rows(), 1) = jf->b();
      row += jf->rows();
    } else {
      const HessianFactor& hf = *hessian[i];
      const Eigen::MatrixXd& R = converted[i].matrix();
      for (int k = 0; k < hf.numKeys(); ++k) {
        Ab.block(row, layout.offsets[pos[k]], R.rows(), hf.dim(k)) =
            R.middleCols(hf.offset(k), hf.dim(k));
      }
      Ab.block(row, n, R.rows(), 1) = R.col(hf.cols());
      row += static_cast<int>(R.rows());
    }
  }
  if (!Ab.allFinite()) {
    return Status(StatusCode::kNonFinite,
                  "non-finite Jacobian gathered on key " + layout.keys.front().toString());
  }
  const Eigen::VectorXd H_diag = Ab.leftCols(nf).colwise().squaredNorm().transpose();
  Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(Ab);
  const Eigen::MatrixXd R = Ab.topRows(n + 1).triangularView<Eigen::Upper>();
  for (int j = 0; j < nf; ++j) {
    if (!(R(j, j) * R(j, j) >= kPivotTolerance * H_diag[j]) || H_diag[j] == 0.0) {
      return notPositiveDefinite(layout, j);
    }
  }
  conditional->reshape(nf, n + 1);
  for (int j = 0; j < nf; ++j) {
    // Positive diagonal, as Cholesky gives: flip the sign of the whole row.
    conditional->matrix().row(j) = R(j, j) < 0.0 ? (-R.row(j)).eval() : R.row(j);
  }
  if (ns == 0) {
    *marginal = std::monostate();
    return Status::ok();
  }
  std::vector<Key> sep_keys;
  std::vector<int> sep_dims;
  separatorOf(layout, &sep_keys, &sep_dims);
  JacobianFactor jf;
  // Rows nf..n of R: the separator's block and the residual row (zero rows where fewer
  // measurements than unknowns were stacked, which is harmless).
  jf.reset(sep_keys, sep_dims, ns + 1);
  jf.matrix() = R.block(nf, nf, ns + 1, ns + 1);
  *marginal = std::move(jf);
  return Status::ok();
}

}  // namespace

Status eliminateClique(const CliqueLayout& layout, const std::vector<GatheredFactor>& factors,
                       Factorization factorization, GrowMatrix* conditional,
                       CliqueMarginal* marginal) {
  return factorization == Factorization::kCholesky
             ? eliminateCholesky(layout, factors, conditional, marginal)
             : eliminateQr(layout, factors, conditional, marginal);
}

}  // namespace canopy
