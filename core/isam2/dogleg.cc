// Isam2::doglegStep: Powell's dogleg on the Bayes tree (isam2_options.h, DoglegOptions).
#include <algorithm>
#include <cmath>

#include "core/isam2/isam2.h"

namespace canopy {
namespace {

double squaredNorm(const BayesTree::DeltaMap& v) {
  double s = 0.0;
  for (const auto& [key, d] : v) s += d.squaredNorm();
  return s;
}

// a·x + b·y, key by key (x and y have the same keys).
BayesTree::DeltaMap combine(double a, const BayesTree::DeltaMap& x, double b,
                            const BayesTree::DeltaMap& y) {
  BayesTree::DeltaMap out;
  out.reserve(x.size());
  for (const auto& [key, d] : x) out.emplace(key, a * d + b * y.at(key));
  return out;
}

}  // namespace

void Isam2::doglegStep(Isam2Result* result) {
  // The linear model is M(δ) = ½ Σ_cliques ‖[R_FF R_FS]·δ_c - d_c‖². Its gradient at 0 is
  // -g with g = Σ Rᵀd, and the Cauchy point along g is α·g, α = ‖g‖²/‖R·g‖².
  const std::vector<const Clique*> cliques = tree_.cliquesTopDown();
  BayesTree::DeltaMap g;
  for (const auto& [key, d] : newton_) g[key] = Eigen::VectorXd::Zero(d.size());
  auto stacked = [](const Clique& c, const BayesTree::DeltaMap& v) {
    Eigen::VectorXd x(c.layout.dim());
    for (std::size_t k = 0; k < c.layout.keys.size(); ++k) {
      x.segment(c.layout.offsets[k], c.layout.offsets[k + 1] - c.layout.offsets[k]) =
          v.at(c.layout.keys[k]);
    }
    return x;
  };
  double m0 = 0.0;
  for (const Clique* c : cliques) {
    const int n = c->layout.dim();
    const auto C = c->conditional.matrix();
    const Eigen::VectorXd Rtd = C.leftCols(n).transpose() * C.col(n);
    for (std::size_t k = 0; k < c->layout.keys.size(); ++k) {
      g[c->layout.keys[k]] +=
          Rtd.segment(c->layout.offsets[k], c->layout.offsets[k + 1] - c->layout.offsets[k]);
    }
    m0 += 0.5 * C.col(n).squaredNorm();
  }
  double Rg2 = 0.0;
  for (const Clique* c : cliques) {
    Rg2 += (c->conditional.matrix().leftCols(c->layout.dim()) * stacked(*c, g)).squaredNorm();
  }
  const double g2 = squaredNorm(g);
  const BayesTree::DeltaMap sd = combine(Rg2 > 0.0 ? g2 / Rg2 : 0.0, g, 0.0, g);
  const double sd_norm = std::sqrt(squaredNorm(sd));
  const double gn_norm = std::sqrt(squaredNorm(newton_));
  auto model = [&](const BayesTree::DeltaMap& step) {
    double m = 0.0;
    for (const Clique* c : cliques) {
      const int n = c->layout.dim();
      const auto C = c->conditional.matrix();
      m += 0.5 * (C.leftCols(n) * stacked(*c, step) - C.col(n)).squaredNorm();
    }
    return m;
  };
  double error0 = 0.0;
  const bool have_error = graph_.error(theta_, &error0).isOk();
  BayesTree::DeltaMap step;
  bool accepted = !have_error;  // without an error to compare, the first step is taken
  int trials = 0;
  for (; trials < options_.dogleg.max_trials; ++trials) {
    const double radius = dogleg_delta_;
    double step_norm;
    if (gn_norm <= radius) {
      step = newton_;
      step_norm = gn_norm;
    } else if (sd_norm >= radius) {
      step = combine(radius / sd_norm, sd, 0.0, sd);
      step_norm = radius;
    } else {
      // δ = sd + τ(gn - sd) with ‖δ‖ = radius, τ ∈ [0, 1].
      const BayesTree::DeltaMap diff = combine(1.0, newton_, -1.0, sd);
      double a = squaredNorm(diff), b = 0.0;
      for (const auto& [key, d] : sd) b += d.dot(diff.at(key));
      const double c = sd_norm * sd_norm - radius * radius;
      const double tau = (-b + std::sqrt(std::max(0.0, b * b - a * c))) / a;
      step = combine(1.0, sd, tau, diff);
      step_norm = radius;
    }
    if (!have_error) break;
    Values moved = theta_;
    for (const auto& [key, d] : step) (void)moved.boxplusInPlace(key, d.data());  // keys of θ
    double error1 = 0.0;
    const bool ok = graph_.error(moved, &error1).isOk();
    const double predicted = m0 - model(step);
    const double rho = ok && predicted > 0.0 ? (error0 - error1) / predicted : -1.0;
    if (rho > 0.75) {
      dogleg_delta_ = std::max(dogleg_delta_, 3.0 * step_norm);
    } else if (rho < 0.25) {
      dogleg_delta_ = 0.5 * dogleg_delta_;
    }
    if (ok && error1 <= error0) {
      accepted = true;
      break;
    }
    if (dogleg_delta_ < 1e-12) break;
  }
  if (!accepted) step = combine(0.0, newton_, 0.0, newton_);  // stay at θ
  delta_ = std::move(step);
  result->dogleg_delta = dogleg_delta_;
  result->dogleg_trials = trials + 1;
}

}  // namespace canopy
