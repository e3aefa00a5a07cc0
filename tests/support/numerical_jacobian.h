// Numerical Jacobians for checking analytic ones, on Canopy's manifold types and on vectors.
//
// Convention (core/manifold/rot3.h): the Jacobian of y = f(x) is d (f(x ⊞ δ) ⊟ f(x)) / dδ at
// δ = 0, with ⊞/⊟ from ManifoldTraits for Rot3, Pose3, NavState and ImuBias. Any Eigen column
// vector of doubles (Eigen::Vector3d, Eigen::Matrix<double, N, 1>, Eigen::VectorXd) is treated
// as a vector space: ⊞ is +, ⊟ is -.
//
//   const Eigen::MatrixXd J_num = canopy::test::numericalJacobian<Pose3>(
//       [&](const Rot3& R) { return Pose3(R, t); }, R);
//   EXPECT_TRUE(canopy::test::jacobianNear(J_analytic, J_num, 1e-8));
//
// numericalJacobian: central differences, error O(h²) + O(ε/h), about 1e-9 for h = 1e-5 on
// well-scaled functions. numericalJacobianRidders: Ridders' extrapolation of central
// differences over shrinking steps, about 1e-10 or better for smooth functions; use it where
// a tight tolerance matters (series expansions, near-singular charts).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/manifold/manifold_traits.h"

namespace canopy::test {
namespace detail {

template <class T>
struct IsEigenColumnVector : std::false_type {};
template <int kRows, int kOptions, int kMaxRows>
struct IsEigenColumnVector<Eigen::Matrix<double, kRows, 1, kOptions, kMaxRows, 1>>
    : std::true_type {};

// ⊞, ⊟ and the tangent dimension of a value, with Eigen vectors as vector spaces and every
// other type through ManifoldTraits. Tangent vectors are passed as Eigen::VectorXd.
template <class T, class Enable = void>
struct Chart {
  using Traits = ManifoldTraits<T>;
  static int dim(const T&) { return Traits::kDim; }
  static T plus(const T& x, const Eigen::VectorXd& d) {
    const typename Traits::Tangent delta = d;
    return Traits::boxplus(x, delta);
  }
  static Eigen::VectorXd minus(const T& y, const T& x) { return Traits::boxminus(y, x); }
};

template <class T>
struct Chart<T, std::enable_if_t<IsEigenColumnVector<T>::value>> {
  static int dim(const T& x) { return static_cast<int>(x.size()); }
  static T plus(const T& x, const Eigen::VectorXd& d) { return T(x + d); }
  static Eigen::VectorXd minus(const T& y, const T& x) { return y - x; }
};

// g(h) = (f(x ⊞ h·e_i) ⊟ f(x) - f(x ⊞ -h·e_i) ⊟ f(x)) / 2h, a column of the central
// difference Jacobian.
template <class Y, class X, class F>
Eigen::VectorXd centralColumn(const F& f, const X& x, const Y& y0, int i, double h) {
  Eigen::VectorXd step = Eigen::VectorXd::Zero(Chart<X>::dim(x));
  step[i] = h;
  const Y y_plus = f(Chart<X>::plus(x, step));
  const Y y_minus = f(Chart<X>::plus(x, -step));
  return (Chart<Y>::minus(y_plus, y0) - Chart<Y>::minus(y_minus, y0)) / (2.0 * h);
}

}  // namespace detail

// Central-difference Jacobian of y = f(x), rows = dim(y), cols = dim(x).
template <class Y, class X, class F>
Eigen::MatrixXd numericalJacobian(F f, const X& x, double h = 1e-5) {
  const Y y0 = f(x);
  const int n = detail::Chart<X>::dim(x);
  const int m = detail::Chart<Y>::dim(y0);
  Eigen::MatrixXd J(m, n);
  for (int i = 0; i < n; ++i) J.col(i) = detail::centralColumn<Y>(f, x, y0, i, h);
  return J;
}

// Ridders' method: central differences D(h_k) for h_k = h0 / c^k, extrapolated to h → 0 with
// a Neville tableau (the error of D is a series in h², so each tableau column removes one
// more power). Per column, the entry of the tableau with the smallest error estimate wins;
// the search stops once the error grows (round-off has taken over). `h0` is the largest
// step and must keep x ⊞ h0·e_i inside the chart (well below π for rotations).
template <class Y, class X, class F>
Eigen::MatrixXd numericalJacobianRidders(F f, const X& x, double h0 = 1e-2) {
  constexpr int kTableau = 10;
  constexpr double kShrink = 1.4;
  constexpr double kShrink2 = kShrink * kShrink;
  constexpr double kSafe = 2.0;  // stop when the error grows by more than this
  const Y y0 = f(x);
  const int n = detail::Chart<X>::dim(x);
  const int m = detail::Chart<Y>::dim(y0);
  Eigen::MatrixXd J(m, n);
  // tableau[j] holds row k's column j of the extrapolation; prev is row k - 1.
  std::vector<Eigen::VectorXd> prev(kTableau), cur(kTableau);
  for (int i = 0; i < n; ++i) {
    double h = h0;
    double best_err = std::numeric_limits<double>::infinity();
    Eigen::VectorXd best = detail::centralColumn<Y>(f, x, y0, i, h);
    prev[0] = best;
    for (int k = 1; k < kTableau; ++k) {
      h /= kShrink;
      cur[0] = detail::centralColumn<Y>(f, x, y0, i, h);
      double factor = kShrink2;
      for (int j = 1; j <= k; ++j) {
        // Richardson step: eliminate the h^(2j) term.
        cur[j] = (factor * cur[j - 1] - prev[j - 1]) / (factor - 1.0);
        factor *= kShrink2;
        const double err = std::max((cur[j] - cur[j - 1]).cwiseAbs().maxCoeff(),
                                    (cur[j] - prev[j - 1]).cwiseAbs().maxCoeff());
        if (err <= best_err) {
          best_err = err;
          best = cur[j];
        }
      }
      // Higher order got worse than the best so far by a wide margin: stop refining.
      if ((cur[k] - prev[k - 1]).cwiseAbs().maxCoeff() >= kSafe * best_err) break;
      std::swap(prev, cur);
    }
    J.col(i) = best;
  }
  return J;
}

// Passes when the shapes agree and max |analytic - numeric| ≤ tol; otherwise prints both
// matrices, their difference and the largest absolute difference.
inline ::testing::AssertionResult jacobianNear(const Eigen::MatrixXd& analytic,
                                               const Eigen::MatrixXd& numeric, double tol) {
  const Eigen::IOFormat fmt(Eigen::FullPrecision, 0, ", ", "\n", "  [", "]");
  if (analytic.rows() != numeric.rows() || analytic.cols() != numeric.cols()) {
    return ::testing::AssertionFailure()
           << "Jacobian shapes differ: analytic " << analytic.rows() << "x" << analytic.cols()
           << ", numeric " << numeric.rows() << "x" << numeric.cols();
  }
  if (!analytic.allFinite() || !numeric.allFinite()) {
    return ::testing::AssertionFailure() << "Jacobian is not finite\nanalytic:\n"
                                         << analytic.format(fmt) << "\nnumeric:\n"
                                         << numeric.format(fmt);
  }
  const double max_diff = analytic.size() == 0 ? 0.0 : (analytic - numeric).cwiseAbs().maxCoeff();
  if (max_diff <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max |analytic - numeric| = " << max_diff << " > tol " << tol << "\nanalytic:\n"
         << analytic.format(fmt) << "\nnumeric:\n"
         << numeric.format(fmt) << "\nanalytic - numeric:\n"
         << (analytic - numeric).format(fmt);
}

// One call for the common case (STYLE.md §6 expectJacobianNear): compares `analytic` with
// the Ridders Jacobian of f at x.
//   EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(J, f, x, 1e-9));
template <class Y, class X, class F>
::testing::AssertionResult jacobianMatchesNumerical(const Eigen::MatrixXd& analytic, F f,
                                                    const X& x, double tol) {
  return jacobianNear(analytic, numericalJacobianRidders<Y>(f, x), tol);
}

}  // namespace canopy::test
