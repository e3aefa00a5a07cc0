// Batch nonlinear least squares over a whole factor graph: Gauss-Newton or
// Levenberg-Marquardt, with the normal equations solved by a supernodal sparse Cholesky
// (core/linear/sparse_cholesky.h) in a COLAMD (or given) variable ordering. The pattern of
// the normal equations and its symbolic factorization are built once per solve; each
// iteration and each λ trial then only refills values and refactors numerically. This is
// the reference that every incremental result in Canopy is checked against.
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

  // Levenberg-Marquardt solves (H + λ·D)·δ = g at each trial, D = I, or D = diag(H) clamped
  // to [min_diagonal, max_diagonal] (Marquardt's scaling) when diagonal_damping.
  //
  // The defaults are GTSAM's (LevenbergMarquardtParams::SetLegacyDefaults and tryLambda in
  // gtsam/nonlinear/LevenbergMarquardtOptimizer.cpp, 4.x): λ₀ = 1e-5, D = I, λ divided by
  // 10 after an accepted step and multiplied by 10 after a rejected one, a step accepted
  // only when ρ > 1e-3. On pose graphs they take far fewer iterations than Marquardt's
  // scaling with Nielsen's update (the defaults before issue 14: diagonal_damping = true,
  // kNielsen, min_model_fidelity = 0): λ·diag(H) is large against the smallest eigenvalues
  // of H (the soft, long-range modes of a pose graph), so even λ = 1e-5 slows those modes,
  // and Nielsen's update shrinks λ by at most 3x per step. Measured with the default
  // tolerances: sphere2500 5 iterations (was 7), M3500 embedded in 3D 5 (was 30), MIT 17
  // (was 159), the batch problems of the VIO e2e tests 3 (were 3-5), each to a lower error.
  double lambda_initial = 1e-5;
  double lambda_max = 1e10;  // give up (kNoFurtherDecrease) once λ exceeds this
  double lambda_min = 0.0;   // λ never falls below this
  bool diagonal_damping = false;
  double min_diagonal = 1e-6;
  double max_diagonal = 1e32;
  // How λ follows the gain ratio ρ = actual / predicted decrease of a trial step:
  //   kNielsen:     accepted: λ·max(1/3, 1 - (2ρ - 1)³), ν = 2; rejected: λ·ν, ν·2
  //                 (Nielsen 1999, "Damping parameter in Marquardt's method"; Madsen,
  //                 Nielsen & Tingleff 2004, §3.2; GTSAM's useFixedLambdaFactor = false).
  //   kFixedFactor: accepted: λ / lambda_factor; rejected: λ · lambda_factor
  //                 (GTSAM's default, useFixedLambdaFactor = true).
  enum class LambdaUpdate { kNielsen, kFixedFactor };
  LambdaUpdate lambda_update = LambdaUpdate::kFixedFactor;
  double lambda_factor = 10.0;
  // A step is accepted only when ρ > min_model_fidelity (GTSAM's minModelFidelity; Ceres's
  // min_relative_decrease): a step that decreases the error far less than the model
  // promised is retried with more damping. 0 accepts any decrease. A rejected step
  // whose error change is below relative_error_tol ends the solve as converged (GTSAM's
  // "stopSearchingLambda"; the step is taken if it decreased the error).
  double min_model_fidelity = 1e-3;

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
  int iterations = 0;         // accepted steps
  int linear_solves = 0;      // factorizations, rejected LM trials included
  int symbolic_analyses = 0;  // symbolic factorizations of the sparsity pattern (one per solve)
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
  double seconds_factorize = 0.0;  // damped factorizations and solves

  bool converged() const;
  // One line: "LM: 6 iterations, error 1.2e+04 -> 675.742, converged (relative decrease), 0.1 s".
  std::string toString() const;
};

BatchSummary optimizeBatch(const FactorGraph& graph, const BatchOptions& options, Values* values);

}  // namespace canopy
