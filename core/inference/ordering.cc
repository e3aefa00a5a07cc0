#include "core/inference/ordering.h"

#include <ccolamd.h>
#include <colamd.h>

#include <string>

namespace canopy {
namespace {

// Compressed-column incidence matrix: column j lists the factors (rows) on variable j.
struct Incidence {
  int n_row = 0;
  std::vector<int>& p;  // n_col + 1
  std::vector<int>& i;  // row indices, size >= nnz (COLAMD needs elbow room)
  int nnz = 0;
};

// `count` and `next` are scratch.
Status buildIncidence(int n, const std::vector<std::vector<int>>& factors, Incidence* out,
                      std::vector<int>* count_ws, std::vector<int>* next_ws) {
  out->n_row = static_cast<int>(factors.size());
  std::vector<int>& count = *count_ws;
  count.assign(n, 0);
  for (std::size_t f = 0; f < factors.size(); ++f) {
    for (int v : factors[f]) {
      if (v < 0 || v >= n) {
        return Status(StatusCode::kInvalidArgument, "factor " + std::to_string(f) +
                                                        " refers to variable " + std::to_string(v) +
                                                        " of " + std::to_string(n));
      }
      ++count[v];
    }
  }
  out->p.assign(n + 1, 0);
  for (int j = 0; j < n; ++j) out->p[j + 1] = out->p[j] + count[j];
  out->nnz = out->p[n];
  out->i.resize(out->nnz);
  std::vector<int>& next = *next_ws;
  next.assign(out->p.begin(), out->p.end() - 1);
  for (std::size_t f = 0; f < factors.size(); ++f) {
    for (int v : factors[f]) out->i[next[v]++] = static_cast<int>(f);
  }
  return Status::ok();
}

}  // namespace

Expected<std::vector<int>> colamdOrdering(int n, const std::vector<std::vector<int>>& factors) {
  if (n == 0) return std::vector<int>{};
  std::vector<int> A_p, A_i, count, next;
  Incidence A{0, A_p, A_i, 0};
  CANOPY_RETURN_IF_ERROR(buildIncidence(n, factors, &A, &count, &next));
  const std::size_t alen = colamd_recommended(A.nnz, A.n_row, n);
  std::vector<int> work(alen);
  std::copy(A.i.begin(), A.i.end(), work.begin());
  std::vector<int> p = A.p;
  double knobs[COLAMD_KNOBS];
  int stats[COLAMD_STATS];
  colamd_set_defaults(knobs);
  if (colamd(A.n_row, n, static_cast<int>(alen), work.data(), p.data(), knobs, stats) == 0) {
    return Status(StatusCode::kInvalidArgument,
                  "COLAMD failed with status " + std::to_string(stats[COLAMD_STATUS]));
  }
  p.resize(n);
  return p;
}

Expected<std::vector<int>> ccolamdOrdering(int n, const std::vector<std::vector<int>>& factors,
                                           const std::vector<int>& groups) {
  OrderingWorkspace ws;
  std::vector<int> order;
  CANOPY_RETURN_IF_ERROR(ccolamdOrdering(n, factors, groups, &ws, &order));
  return order;
}

Status ccolamdOrdering(int n, const std::vector<std::vector<int>>& factors,
                       const std::vector<int>& groups, OrderingWorkspace* ws,
                       std::vector<int>* order) {
  order->clear();
  if (static_cast<int>(groups.size()) != n) {
    return Status(StatusCode::kInvalidArgument, "CCOLAMD: " + std::to_string(groups.size()) +
                                                    " groups for " + std::to_string(n) +
                                                    " variables");
  }
  for (int j = 0; j < n; ++j) {
    if (groups[j] < 0 || groups[j] >= n) {
      return Status(StatusCode::kInvalidArgument, "CCOLAMD: variable " + std::to_string(j) +
                                                      " has group " + std::to_string(groups[j]) +
                                                      ", outside [0, " + std::to_string(n) + ")");
    }
  }
  if (n == 0) return Status::ok();
  Incidence A{0, ws->p, ws->i, 0};
  CANOPY_RETURN_IF_ERROR(buildIncidence(n, factors, &A, &ws->count, &ws->next));
  const std::size_t alen = ccolamd_recommended(A.nnz, A.n_row, n);
  std::vector<int>& work = ws->work;
  work.assign(alen, 0);
  std::copy(A.i.begin(), A.i.end(), work.begin());
  std::vector<int>& p = *order;  // CCOLAMD leaves the ordering in its column pointers
  p.assign(A.p.begin(), A.p.end());
  std::vector<int>& cmember = ws->cmember;
  cmember.assign(groups.begin(), groups.end());
  double knobs[CCOLAMD_KNOBS];
  int stats[CCOLAMD_STATS];
  ccolamd_set_defaults(knobs);
  if (ccolamd(A.n_row, n, static_cast<int>(alen), work.data(), p.data(), knobs, stats,
              cmember.data()) == 0) {
    return Status(StatusCode::kInvalidArgument,
                  "CCOLAMD failed with status " + std::to_string(stats[CCOLAMD_STATUS]));
  }
  p.resize(n);
  return Status::ok();
}

}  // namespace canopy
