// Batch nonlinear least squares over a whole factor graph: Gauss-Newton or
// Levenberg-Marquardt, with the normal equations solved by CHOLMOD's supernodal Cholesky
// in a COLAMD (or given) variable ordering. This is the reference that every incremental
// result in Canopy is checked against.
//
//   BatchOptions options;                      // Levenberg-Marquardt by default
//   BatchSummary s = optimizeBatch(graph, options, &values);
//   if (!s.status.isOk()) ... s.status.message() names the key or factor slot at fault.
//
// The objective is Σ factor errors (½‖r‖²_Σ, or ρ for robust factors). On failure `values`
// holds the last accepted estimate (the input, if no step was accepted).
#pragma once

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/graph/factor_graph.h"
#include "core/graph/values.h"

namespace canopy {

struct BatchOptions {
  enum class Method { kGaussNewton, kLevenbergMarquardt };
  Method method = Method::kLevenbergMarquardt;

  int max_iterations = 100;
  // Stop after an accepted step when the error decreased by less than this fraction...
  double relative_error_tol = 1e-5;
  // ...or by less than this amount...
  double absolute_error_tol = 1e-5;
  // ...or when the error is below this.
  double error_tol = 0.0;
  // Stop when the largest entry of the gradient Jᵀr is below this.
  double gradient_tol = 1e-12;

  // Levenberg-Marquardt: the damped system is (H + λ·D)·δ = g with D = diag(H) clamped to
  // [min_diagonal, max_diagonal] (Marquardt's scaling), or D = I when !diagonal_damping.
  // λ follows the gain ratio (Nielsen 1999, "Damping parameter in Marquardt's method").
  double lambda_initial = 1e-5;
  double lambda_max = 1e10;
  bool diagonal_damping = true;
  double min_diagonal = 1e-6;
  double max_diagonal = 1e32;

  // Elimination order; empty means COLAMD. When given it must list every variable that a
  // factor touches exactly once.
  std::vector<Key> ordering;
};

enum class BatchTermination {
  kRelativeDecrease,   // converged: small relative decrease
  kAbsoluteDecrease,   // converged: small absolute decrease
  kErrorTolerance,     // converged: error below error_tol
  kGradientTolerance,  // converged: gradient below gradient_tol
  kNoFurtherDecrease,  // converged: no step of any damping decreases the error (LM)
  kMaxIterations,
  kFailure,  // see BatchSummary::status
};

const char* toString(BatchTermination t);

struct BatchSummary {
  Status status;
  BatchTermination termination = BatchTermination::kFailure;
  int iterations = 0;     // accepted steps
  int linear_solves = 0;  // factorizations, rejected LM trials included
  double initial_error = 0.0;
  double final_error = 0.0;
  double final_gradient_max = 0.0;    // max |Jᵀr| at the final estimate
  std::vector<double> error_history;  // initial error, then the error after each accepted step
  int num_variables = 0;
  int num_factors = 0;
  int scalar_dim = 0;
  double factor_nonzeros = 0.0;  // of the Cholesky factor L
  double seconds = 0.0;          // total wall time
  double seconds_linearize = 0.0;
  double seconds_factorize = 0.0;

  bool converged() const;
  // One line: "LM: 6 iterations, error 1.2e+04 -> 675.742, converged (relative decrease), 0.1 s".
  std::string toString() const;
};

BatchSummary optimizeBatch(const FactorGraph& graph, const BatchOptions& options, Values* values);

}  // namespace canopy
