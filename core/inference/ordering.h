// Fill-reducing elimination orderings of a factor graph's variables, by COLAMD and by the
// constrained CCOLAMD (SuiteSparse). Variables are numbered 0..n-1; the structure is given
// as one list of variables per factor (the columns of the factor-variable incidence matrix,
// as in GTSAM's Ordering::Colamd). The result lists the variables in elimination order:
// order[k] is the k-th variable eliminated.
#pragma once

#include <vector>

#include "core/common/expected.h"

namespace canopy {

// COLAMD ordering (Davis et al., ACM TOMS 30(3), 2004).
Expected<std::vector<int>> colamdOrdering(int num_variables,
                                          const std::vector<std::vector<int>>& factor_variables);

// CCOLAMD ordering with constraint groups: every variable of group g is eliminated before
// every variable of a group g' > g; within a group the order is fill-reducing. `groups` has
// num_variables entries, each in [0, num_variables). Used by iSAM2 to put recently touched
// variables last (near the root) and by the fixed-lag smoother to put the variables to
// marginalize first.
Expected<std::vector<int>> ccolamdOrdering(int num_variables,
                                           const std::vector<std::vector<int>>& factor_variables,
                                           const std::vector<int>& groups);

// The arrays of one ordering, kept by a caller that orders every update (Isam2) so that
// ordering allocates nothing once they have grown to the largest problem.
struct OrderingWorkspace {
  std::vector<int> count, p, i, next, work, cmember;
};
// ccolamdOrdering into *order, with the arrays of *ws.
Status ccolamdOrdering(int num_variables, const std::vector<std::vector<int>>& factor_variables,
                       const std::vector<int>& groups, OrderingWorkspace* ws,
                       std::vector<int>* order);

}  // namespace canopy
