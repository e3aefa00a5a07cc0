// How Isam2 linearizes a factor for its cliques (isam2.cc, isam2_marginalize.cc): under
// Cholesky, smart factors in their factored Schur form and other Hessian-form factors
// (Hessian marginals) in information form; else a JacobianFactor.
#pragma once

#include "core/bayes_tree/clique_elimination.h"
#include "core/graph/factor.h"
#include "core/graph/values.h"
#include "core/isam2/isam2.h"

namespace canopy::detail {

// The form linearizeFor() gives `factor`.
CachedLinearization::Form linearFormFor(const NonlinearFactor& factor, Factorization factorization);

// At θ; with first-estimate Jacobians (factor.h) when `first_estimates` is given and holds
// one of the factor's keys.
Status linearizeFor(const NonlinearFactor& factor, const Values& theta,
                    const Values* first_estimates, Factorization factorization,
                    CachedLinearization* out);

}  // namespace canopy::detail
