#include "core/batch/batch_solver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>

#include "core/common/timing.h"
#include "core/inference/ordering.h"
#include "core/linear/sparse_cholesky.h"
#include "core/linear/sparse_normal_equations.h"

namespace canopy {
namespace {

using Clock = SteadyClock;

// The problem's structure: variables in elimination order and each factor's positions.
struct Problem {
  std::vector<FactorSlot> slots;            // live factors
  std::vector<std::vector<int>> positions;  // per live factor: positions of its keys
  std::vector<Key> keys;                    // by position (elimination order)
  std::vector<int> dims;                    // by position
};

Status buildProblem(const FactorGraph& graph, const Values& values,
                    const std::vector<Key>& given_ordering, Problem* p) {
  if (graph.empty()) return Status(StatusCode::kInvalidArgument, "the factor graph is empty");
  // Number the variables in order of first appearance.
  std::unordered_map<Key, int> index;
  std::vector<Key> keys;
  std::vector<std::vector<int>> factor_vars;
  for (FactorSlot s = 0; s < graph.numSlots(); ++s) {
    const NonlinearFactor* f = graph.at(s);
    if (f == nullptr) continue;
    std::vector<int> vars;
    for (Key k : f->keys()) {
      auto [it, inserted] = index.try_emplace(k, static_cast<int>(keys.size()));
      if (inserted) {
        if (!values.exists(k)) {
          return Status(StatusCode::kNotFound, "factor slot " + std::to_string(s) + " uses key " +
                                                   k.toString() + ", which has no value");
        }
        keys.push_back(k);
      }
      vars.push_back(it->second);
    }
    p->slots.push_back(s);
    factor_vars.push_back(std::move(vars));
  }
  const int n = static_cast<int>(keys.size());

  std::vector<int> order;
  if (given_ordering.empty()) {
    Expected<std::vector<int>> colamd = colamdOrdering(n, factor_vars);
    if (!colamd.isOk()) return colamd.status();
    order = std::move(colamd).value();
  } else {
    if (static_cast<int>(given_ordering.size()) != n) {
      return Status(StatusCode::kInvalidArgument,
                    "the given ordering has " + std::to_string(given_ordering.size()) +
                        " keys, the graph " + std::to_string(n) + " variables");
    }
    std::vector<bool> seen(n, false);
    for (Key k : given_ordering) {
      auto it = index.find(k);
      if (it == index.end()) {
        return Status(StatusCode::kInvalidArgument,
                      "the given ordering lists " + k.toString() + ", which no factor uses");
      }
      if (seen[it->second]) {
        return Status(StatusCode::kInvalidArgument,
                      "the given ordering lists " + k.toString() + " twice");
      }
      seen[it->second] = true;
      order.push_back(it->second);
    }
  }
  std::vector<int> position_of(n);
  for (int pos = 0; pos < n; ++pos) position_of[order[pos]] = pos;
  p->keys.resize(n);
  p->dims.resize(n);
  for (int v = 0; v < n; ++v) {
    p->keys[position_of[v]] = keys[v];
    p->dims[position_of[v]] = values.dim(keys[v]);
  }
  p->positions.resize(factor_vars.size());
  for (std::size_t f = 0; f < factor_vars.size(); ++f) {
    for (int v : factor_vars[f]) p->positions[f].push_back(position_of[v]);
  }
  return Status::ok();
}

class Solver {
 public:
  Solver(const FactorGraph& graph, const BatchOptions& options, Values* values,
         BatchSummary* summary)
      : graph_(graph), options_(options), values_(values), summary_(summary) {}

  Status run();

 private:
  // Linearizes every factor at *values_ into system_.
  Status linearize();
  Status solveDamped(double lambda, Eigen::VectorXd* delta);
  Values retract(const Eigen::VectorXd& delta) const;
  // Names the variable owning scalar column `s`.
  std::string variableAt(int s) const;

  const FactorGraph& graph_;
  const BatchOptions& options_;
  Values* values_;
  BatchSummary* summary_;
  Problem problem_;
  std::vector<JacobianFactor> linearized_;
  std::vector<HessianFactor> linearized_hessian_;  // for factors of LinearForm::kHessian
  SparseNormalEquations system_;
  SparseCholesky cholesky_;
  Eigen::VectorXd damping_;
};

Status Solver::linearize() {
  const auto t0 = Clock::now();
  system_.setZero();
  for (std::size_t f = 0; f < problem_.slots.size(); ++f) {
    const NonlinearFactor& factor = *graph_.at(problem_.slots[f]);
    const bool hessian = factor.linearForm() == NonlinearFactor::LinearForm::kHessian;
    const Status st = hessian ? factor.linearizeHessian(*values_, &linearized_hessian_[f])
                              : factor.linearize(*values_, &linearized_[f]);
    if (!st.isOk()) {
      return Status(st.code(),
                    "factor slot " + std::to_string(problem_.slots[f]) + ": " + st.message());
    }
    if (hessian) {
      system_.addHessianFactor(linearized_hessian_[f], problem_.positions[f].data());
    } else {
      system_.addJacobianFactor(linearized_[f], problem_.positions[f].data());
    }
  }
  summary_->seconds_linearize += secondsSince(t0);
  return Status::ok();
}

std::string Solver::variableAt(int s) const {
  return problem_.keys[system_.variableOfScalar(s)].toString();
}

Status Solver::solveDamped(double lambda, Eigen::VectorXd* delta) {
  const auto t0 = Clock::now();
  Status st;
  if (lambda > 0.0) {
    const int N = system_.dim();
    damping_.resize(N);
    for (int s = 0; s < N; ++s) {
      const double d = options_.diagonal_damping
                           ? std::clamp(system_.values()[system_.diagonalIndex(s)],
                                        options_.min_diagonal, options_.max_diagonal)
                           : 1.0;
      damping_[s] = lambda * d;
    }
    st = cholesky_.factorize(system_, &damping_);
  } else {
    st = cholesky_.factorize(system_);
  }
  ++summary_->linear_solves;
  if (st.code() == StatusCode::kNotPositiveDefinite) {
    st = Status(StatusCode::kNotPositiveDefinite,
                "the linearized system is singular or indefinite at variable " +
                    variableAt(cholesky_.failedColumn()) +
                    " (an unconstrained gauge or a variable no factor determines?)");
  }
  if (st.isOk()) st = cholesky_.solve(system_.rhs(), delta);
  summary_->seconds_factorize += secondsSince(t0);
  return st;
}

Values Solver::retract(const Eigen::VectorXd& delta) const {
  Values out = *values_;
  for (std::size_t pos = 0; pos < problem_.keys.size(); ++pos) {
    // The problem's keys are those of the values it was built from.
    (void)out.boxplusInPlace(problem_.keys[pos],
                             delta.data() + system_.scalarOffset(static_cast<int>(pos)));
  }
  return out;
}

Status Solver::run() {
  CANOPY_RETURN_IF_ERROR(buildProblem(graph_, *values_, options_.ordering, &problem_));
  summary_->num_variables = static_cast<int>(problem_.keys.size());
  summary_->num_factors = static_cast<int>(problem_.slots.size());
  system_.analyzePattern(problem_.dims, problem_.positions);
  summary_->scalar_dim = system_.dim();
  CANOPY_RETURN_IF_ERROR(cholesky_.analyze(system_));
  linearized_.resize(problem_.slots.size());
  linearized_hessian_.resize(problem_.slots.size());

  double error = 0.0;
  CANOPY_RETURN_IF_ERROR(graph_.error(*values_, &error));
  summary_->initial_error = summary_->final_error = error;
  summary_->error_history.push_back(error);
  CANOPY_RETURN_IF_ERROR(linearize());

  const bool lm = options_.method == BatchOptions::Method::kLevenbergMarquardt;
  double lambda = lm ? options_.lambda_initial : 0.0;
  double nu = 2.0;
  Eigen::VectorXd delta;
  summary_->termination = BatchTermination::kMaxIterations;
  while (summary_->iterations < options_.max_iterations) {
    summary_->final_gradient_max = system_.rhs().cwiseAbs().maxCoeff();
    if (summary_->final_gradient_max < options_.gradient_tol) {
      summary_->termination = BatchTermination::kGradientTolerance;
      break;
    }
    if (error <= options_.error_tol) {
      summary_->termination = BatchTermination::kErrorTolerance;
      break;
    }
    const Status solved = solveDamped(lambda, &delta);
    if (!solved.isOk() && (!lm || solved.code() != StatusCode::kNotPositiveDefinite)) return solved;
    // Evaluate the step.
    double new_error = std::numeric_limits<double>::infinity();
    Values candidate;
    Status evaluated = solved;
    if (solved.isOk()) {
      candidate = retract(delta);
      evaluated = graph_.error(candidate, &new_error);
      // A step into a region where a factor is undefined is a failed step for LM.
      if (!evaluated.isOk() && !lm) return evaluated;
    }
    const bool valid = evaluated.isOk() && std::isfinite(new_error);
    // Predicted decrease of the (damped) quadratic model, ½·δᵀ(g + λ·D·δ) (Madsen, Nielsen,
    // Tingleff 2004, eq. 3.14; D = 0 for Gauss-Newton).
    const double predicted =
        valid ? 0.5 * (lm ? delta.dot(system_.rhs() + damping_.cwiseProduct(delta))
                          : delta.dot(system_.rhs()))
              : 0.0;
    // Decreases below the floating-point resolution of the total error cannot be measured:
    // a step that predicts no more than that is taken (it is the model's best estimate) and
    // ends the iteration, instead of driving λ up against rounding noise.
    // (The second term keeps the test meaningful once the error has fallen to rounding
    // level, e.g. a graph whose factors are all satisfied exactly.)
    const double resolution = 1e-12 * error + 1e-20 * summary_->initial_error;
    const bool at_resolution = valid && predicted <= resolution && new_error <= error + resolution;
    if (!valid || (new_error >= error && !at_resolution)) {
      if (!lm) {
        return Status(StatusCode::kFailedPrecondition,
                      "Gauss-Newton step increased the error from " + std::to_string(error) +
                          " to " + std::to_string(new_error) + "; use Levenberg-Marquardt");
      }
      lambda *= nu;
      nu *= 2.0;
      if (lambda > options_.lambda_max) {
        summary_->termination = BatchTermination::kNoFurtherDecrease;
        break;
      }
      continue;
    }
    if (lm) {
      // Gain ratio ρ = actual / predicted decrease (Nielsen 1999).
      const double rho = predicted > 0.0 ? (error - new_error) / predicted : 0.0;
      lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
      nu = 2.0;
    }
    const double decrease = error - new_error;
    *values_ = std::move(candidate);
    error = new_error;
    ++summary_->iterations;
    summary_->error_history.push_back(error);
    summary_->final_error = error;
    CANOPY_RETURN_IF_ERROR(linearize());
    if (at_resolution) {
      summary_->termination = BatchTermination::kRelativeDecrease;
      break;
    }
    if (decrease < options_.absolute_error_tol) {
      summary_->termination = BatchTermination::kAbsoluteDecrease;
      break;
    }
    if (decrease < options_.relative_error_tol * (error + decrease)) {
      summary_->termination = BatchTermination::kRelativeDecrease;
      break;
    }
  }
  summary_->final_gradient_max = system_.rhs().cwiseAbs().maxCoeff();
  summary_->factor_nonzeros = cholesky_.factorNonZeros();
  return Status::ok();
}

}  // namespace

const char* toString(BatchTermination t) {
  switch (t) {
    case BatchTermination::kRelativeDecrease:
      return "relative decrease below tolerance";
    case BatchTermination::kAbsoluteDecrease:
      return "absolute decrease below tolerance";
    case BatchTermination::kErrorTolerance:
      return "error below tolerance";
    case BatchTermination::kGradientTolerance:
      return "gradient below tolerance";
    case BatchTermination::kNoFurtherDecrease:
      return "no step decreases the error";
    case BatchTermination::kMaxIterations:
      return "maximum iterations";
    case BatchTermination::kFailure:
      return "failure";
  }
  return "unknown";
}

bool BatchSummary::converged() const {
  return status.isOk() && termination != BatchTermination::kMaxIterations &&
         termination != BatchTermination::kFailure;
}

std::string BatchSummary::toString() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%d iterations, error %.6g -> %.10g, %s, %.3f s", iterations,
                initial_error, final_error,
                status.isOk() ? canopy::toString(termination) : status.toString().c_str(), seconds);
  return buf;
}

BatchSummary optimizeBatch(const FactorGraph& graph, const BatchOptions& options, Values* values) {
  const auto t0 = Clock::now();
  BatchSummary summary;
  Solver solver(graph, options, values, &summary);
  summary.status = solver.run();
  if (!summary.status.isOk()) summary.termination = BatchTermination::kFailure;
  summary.seconds = secondsSince(t0);
  return summary;
}

}  // namespace canopy
