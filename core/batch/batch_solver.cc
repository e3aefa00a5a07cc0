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

// λ of Levenberg-Marquardt and its update after each trial (see BatchOptions::LambdaUpdate).
class Damping {
 public:
  explicit Damping(const BatchOptions& options)
      : options_(options), lambda_(std::max(options.lambda_initial, options.lambda_min)) {}

  double lambda() const { return lambda_; }
  // After an accepted step of gain ratio ρ.
  void accept(double rho) {
    if (options_.lambda_update == BatchOptions::LambdaUpdate::kFixedFactor) {
      lambda_ /= options_.lambda_factor;
    } else {
      lambda_ *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
      nu_ = 2.0;
    }
    lambda_ = std::max(lambda_, options_.lambda_min);
  }
  // After a rejected step; false once λ has passed lambda_max.
  bool reject() {
    if (options_.lambda_update == BatchOptions::LambdaUpdate::kFixedFactor) {
      lambda_ *= options_.lambda_factor;
    } else {
      lambda_ *= nu_;
      nu_ *= 2.0;
    }
    return lambda_ <= options_.lambda_max;
  }

 private:
  const BatchOptions& options_;
  double lambda_;
  double nu_ = 2.0;
};

// Options that no solve can work with.
Status validateOptions(const BatchOptions& o) {
  if (o.method != BatchOptions::Method::kLevenbergMarquardt) return Status::ok();
  // λ must be able to grow from its start, or a rejected step would be retried forever.
  if (!(o.lambda_initial > 0.0 && o.lambda_min >= 0.0 && o.lambda_max >= o.lambda_initial)) {
    return Status(StatusCode::kInvalidArgument,
                  "Levenberg-Marquardt needs 0 <= lambda_min, 0 < lambda_initial <= lambda_max");
  }
  if (o.lambda_update == BatchOptions::LambdaUpdate::kFixedFactor && !(o.lambda_factor > 1.0)) {
    return Status(StatusCode::kInvalidArgument, "lambda_factor must be greater than 1");
  }
  return Status::ok();
}

// The outcome of one trial step δ from the current estimate.
struct Trial {
  Status solved;     // of the damped linear solve
  Status evaluated;  // of the error at the retracted estimate
  double error = std::numeric_limits<double>::infinity();
  double predicted = 0.0;  // decrease of the quadratic model
  bool valid() const { return solved.isOk() && evaluated.isOk() && std::isfinite(error); }
};

class Solver {
 public:
  Solver(const FactorGraph& graph, const BatchOptions& options, Values* values,
         BatchSummary* summary)
      : graph_(graph), options_(options), values_(values), summary_(summary) {}

  Status run();

 private:
  bool lm() const { return options_.method == BatchOptions::Method::kLevenbergMarquardt; }
  // Structure, pattern, symbolic factorization and every per-iteration buffer.
  Status setUp();
  // Linearizes every factor at *values_ into system_.
  Status linearize();
  // δ = (H + λ·D)⁻¹·g into delta_; D into damping_ (LM only).
  Status solveDamped(double lambda);
  // Solves, retracts into candidate_ and evaluates the error there.
  Trial tryStep(double lambda);
  // The failures of a trial that more damping cannot cure: any for Gauss-Newton; for LM a
  // solve that failed other than by a singular damped system.
  Status incurable(const Trial& trial) const;
  // Makes candidate_ the estimate and re-linearizes there.
  Status acceptStep(double new_error);
  // After a rejected LM trial from an estimate of error `error`: more damping, or *stop when
  // the solve ends here (converged, or λ past lambda_max).
  Status rejectStep(const Trial& trial, double error, Damping* damping, bool* stop);
  // Stop test after an accepted step that decreased the error by `decrease`.
  bool convergedAfter(double decrease, double error, bool at_resolution);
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
  Eigen::VectorXd delta_;
  Values candidate_;  // the trial estimate; its storage is reused from trial to trial
};

Status Solver::setUp() {
  CANOPY_RETURN_IF_ERROR(validateOptions(options_));
  CANOPY_RETURN_IF_ERROR(buildProblem(graph_, *values_, options_.ordering, &problem_));
  summary_->num_variables = static_cast<int>(problem_.keys.size());
  summary_->num_factors = static_cast<int>(problem_.slots.size());
  system_.analyzePattern(problem_.dims, problem_.positions);
  summary_->scalar_dim = system_.dim();
  CANOPY_RETURN_IF_ERROR(cholesky_.analyze(system_));
  summary_->symbolic_analyses = cholesky_.numAnalyses();
  linearized_.resize(problem_.slots.size());
  linearized_hessian_.resize(problem_.slots.size());
  damping_.setZero(system_.dim());
  delta_.setZero(system_.dim());
  candidate_ = *values_;
  summary_->error_history.reserve(options_.max_iterations + 1);
  return Status::ok();
}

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

Status Solver::solveDamped(double lambda) {
  const auto t0 = Clock::now();
  if (lm()) {
    for (int s = 0; s < system_.dim(); ++s) {
      const double d = options_.diagonal_damping
                           ? std::clamp(system_.values()[system_.diagonalIndex(s)],
                                        options_.min_diagonal, options_.max_diagonal)
                           : 1.0;
      damping_[s] = lambda * d;
    }
  }
  Status st = cholesky_.factorize(system_, lm() ? &damping_ : nullptr);
  ++summary_->linear_solves;
  if (st.code() == StatusCode::kNotPositiveDefinite) {
    st = Status(StatusCode::kNotPositiveDefinite,
                "the linearized system is singular or indefinite at variable " +
                    variableAt(cholesky_.failedColumn()) +
                    " (an unconstrained gauge or a variable no factor determines?)");
  }
  if (st.isOk()) st = cholesky_.solve(system_.rhs(), &delta_);
  summary_->seconds_factorize += secondsSince(t0);
  return st;
}

Trial Solver::tryStep(double lambda) {
  Trial trial;
  trial.solved = solveDamped(lambda);
  if (!trial.solved.isOk()) return trial;
  candidate_ = *values_;  // copy-assignment reuses candidate_'s nodes: no allocation
  for (std::size_t pos = 0; pos < problem_.keys.size(); ++pos) {
    // The problem's keys are those of the values it was built from.
    (void)candidate_.boxplusInPlace(problem_.keys[pos],
                                    delta_.data() + system_.scalarOffset(static_cast<int>(pos)));
  }
  trial.evaluated = graph_.error(candidate_, &trial.error);
  // Decrease of the undamped quadratic model at the damped step, ½·δᵀ(g + λ·D·δ)
  // (Madsen, Nielsen & Tingleff 2004, eq. 3.14; D = 0 for Gauss-Newton).
  trial.predicted = lm() ? 0.5 * delta_.dot(system_.rhs() + damping_.cwiseProduct(delta_))
                         : 0.5 * delta_.dot(system_.rhs());
  return trial;
}

Status Solver::incurable(const Trial& trial) const {
  if (!lm()) return trial.solved.isOk() ? trial.evaluated : trial.solved;
  // A singular damped system, or a step into a region where a factor is undefined, is a
  // failed step for LM.
  if (trial.solved.code() == StatusCode::kNotPositiveDefinite) return Status::ok();
  return trial.solved;
}

Status Solver::acceptStep(double new_error) {
  std::swap(*values_, candidate_);
  ++summary_->iterations;
  summary_->error_history.push_back(new_error);
  summary_->final_error = new_error;
  return linearize();
}

Status Solver::rejectStep(const Trial& trial, double error, Damping* damping, bool* stop) {
  // A step whose error change is within the relative tolerance says the estimate has
  // converged: more damping would only shorten it (GTSAM's LevenbergMarquardtOptimizer::
  // tryLambda, "stopSearchingLambda"). It is still taken when it decreases the error.
  if (trial.valid() && std::abs(error - trial.error) < options_.relative_error_tol * error) {
    summary_->termination = BatchTermination::kRelativeDecrease;
    *stop = true;
    return trial.error < error ? acceptStep(trial.error) : Status::ok();
  }
  if (!damping->reject()) {
    summary_->termination = BatchTermination::kNoFurtherDecrease;
    *stop = true;
  }
  return Status::ok();
}

bool Solver::convergedAfter(double decrease, double error, bool at_resolution) {
  if (at_resolution || decrease < options_.relative_error_tol * (error + decrease)) {
    summary_->termination = BatchTermination::kRelativeDecrease;
    return true;
  }
  if (decrease < options_.absolute_error_tol) {
    summary_->termination = BatchTermination::kAbsoluteDecrease;
    return true;
  }
  return false;
}

Status Solver::run() {
  CANOPY_RETURN_IF_ERROR(setUp());
  double error = 0.0;
  CANOPY_RETURN_IF_ERROR(graph_.error(*values_, &error));
  summary_->initial_error = summary_->final_error = error;
  summary_->error_history.push_back(error);
  CANOPY_RETURN_IF_ERROR(linearize());

  Damping damping(options_);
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
    const Trial trial = tryStep(lm() ? damping.lambda() : 0.0);
    CANOPY_RETURN_IF_ERROR(incurable(trial));
    // Decreases below the floating-point resolution of the total error cannot be measured:
    // a step that predicts no more than that is taken (it is the model's best estimate) and
    // ends the iteration, instead of driving λ up against rounding noise.
    // (The second term keeps the test meaningful once the error has fallen to rounding
    // level, e.g. a graph whose factors are all satisfied exactly.)
    const double resolution = 1e-12 * error + 1e-20 * summary_->initial_error;
    const bool at_resolution =
        trial.valid() && trial.predicted <= resolution && trial.error <= error + resolution;
    const double rho = trial.predicted > 0.0 ? (error - trial.error) / trial.predicted : 0.0;
    const bool accepted =
        trial.valid() &&
        (at_resolution || (lm() ? rho > options_.min_model_fidelity : trial.error < error));
    if (!accepted) {
      if (!lm()) {
        return Status(StatusCode::kFailedPrecondition,
                      "Gauss-Newton step increased the error from " + std::to_string(error) +
                          " to " + std::to_string(trial.error) + "; use Levenberg-Marquardt");
      }
      bool stop = false;
      CANOPY_RETURN_IF_ERROR(rejectStep(trial, error, &damping, &stop));
      if (stop) break;
      continue;
    }
    if (lm()) damping.accept(rho);
    const double decrease = error - trial.error;
    error = trial.error;
    CANOPY_RETURN_IF_ERROR(acceptStep(error));
    if (convergedAfter(decrease, error, at_resolution)) break;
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
