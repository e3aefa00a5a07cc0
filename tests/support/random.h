// Deterministic random test inputs. Every generator takes the test's own engine
// (`std::mt19937 rng(7);`, STYLE.md §6), so a failure reproduces exactly.
//
// Distributions are written here with the engine's raw output (not std::*_distribution,
// whose algorithms differ between standard libraries), so the samples are the same on every
// platform the tests run on, x86-64 and ARM alike.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>

#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "core/manifold/pose3.h"
#include "core/manifold/rot3.h"

namespace canopy::test {

constexpr double kPi = 3.14159265358979323846;

// Uniform in [0, 1), 53 random bits.
inline double uniform01(std::mt19937& rng) {
  const std::uint64_t hi = rng() >> 5;  // 27 bits
  const std::uint64_t lo = rng() >> 6;  // 26 bits
  return static_cast<double>((hi << 26) | lo) * (1.0 / 9007199254740992.0);
}

inline double uniform(std::mt19937& rng, double lo, double hi) {
  return lo + (hi - lo) * uniform01(rng);
}

// Log-uniform in [lo, hi], both positive: every decade equally likely.
inline double logUniform(std::mt19937& rng, double lo, double hi) {
  return std::exp(uniform(rng, std::log(lo), std::log(hi)));
}

// Standard normal (Box-Muller).
inline double gaussian(std::mt19937& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

// Entries uniform in [-scale, scale].
template <int N>
Eigen::Matrix<double, N, 1> randomVector(std::mt19937& rng, double scale = 1.0) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = uniform(rng, -scale, scale);
  return v;
}

inline Eigen::VectorXd randomVectorX(std::mt19937& rng, int n, double scale = 1.0) {
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = uniform(rng, -scale, scale);
  return v;
}

inline Eigen::MatrixXd randomMatrix(std::mt19937& rng, int rows, int cols, double scale = 1.0) {
  Eigen::MatrixXd M(rows, cols);
  for (int c = 0; c < cols; ++c)
    for (int r = 0; r < rows; ++r) M(r, c) = uniform(rng, -scale, scale);
  return M;
}

// Uniform on the unit sphere S².
inline Eigen::Vector3d randomUnitVector(std::mt19937& rng) {
  for (;;) {
    const Eigen::Vector3d v(gaussian(rng), gaussian(rng), gaussian(rng));
    const double n = v.norm();
    if (n > 1e-6) return v / n;
  }
}

// A tangent vector of SO(3) with the given angle |ω| and a random axis.
inline Eigen::Vector3d randomRotationVector(std::mt19937& rng, double angle) {
  return angle * randomUnitVector(rng);
}

// Uniform (Haar) on SO(3): a normalized 4D Gaussian is uniform on the unit quaternions.
inline Rot3 randomRot3(std::mt19937& rng) {
  for (;;) {
    Eigen::Quaterniond q(gaussian(rng), gaussian(rng), gaussian(rng), gaussian(rng));
    if (q.norm() > 1e-6) return Rot3(q);
  }
}

// Rotation angles in the delicate regions of Exp/Log and the Jacobians.
inline double angleNearZero(std::mt19937& rng) { return logUniform(rng, 1e-9, 1e-6); }
inline double angleNearPi(std::mt19937& rng) { return kPi - logUniform(rng, 1e-9, 1e-6); }

inline Rot3 randomRot3NearIdentity(std::mt19937& rng) {
  return Rot3::exp(randomRotationVector(rng, angleNearZero(rng)));
}
inline Rot3 randomRot3NearPi(std::mt19937& rng) {
  return Rot3::exp(randomRotationVector(rng, angleNearPi(rng)));
}
// A rotation by π about a random axis a: R = 2aaᵀ - I (the quaternion (0, a)), exactly
// symmetric, so its angle is π to the last bit (up to the rounding of a itself).
inline Rot3 randomRot3AtPi(std::mt19937& rng) {
  const Eigen::Vector3d a = randomUnitVector(rng);
  return Rot3(Eigen::Matrix3d(2.0 * a * a.transpose() - Eigen::Matrix3d::Identity()));
}

// Uniform rotation, translation with entries in [-translation_scale, translation_scale].
inline Pose3 randomPose3(std::mt19937& rng, double translation_scale = 5.0) {
  const Rot3 R = randomRot3(rng);
  return Pose3(R, randomVector<3>(rng, translation_scale));
}

inline NavState randomNavState(std::mt19937& rng, double position_scale = 5.0,
                               double velocity_scale = 3.0) {
  const Rot3 R = randomRot3(rng);
  const Eigen::Vector3d p = randomVector<3>(rng, position_scale);
  const Eigen::Vector3d v = randomVector<3>(rng, velocity_scale);
  return NavState(R, p, v);
}

inline ImuBias randomImuBias(std::mt19937& rng, double acc_scale = 0.2, double gyro_scale = 0.02) {
  const Eigen::Vector3d acc = randomVector<3>(rng, acc_scale);
  const Eigen::Vector3d gyro = randomVector<3>(rng, gyro_scale);
  return ImuBias(acc, gyro);
}

// A random tangent vector of norm < max_norm (direction uniform, norm uniform).
template <int N>
Eigen::Matrix<double, N, 1> randomTangent(std::mt19937& rng, double max_norm) {
  Eigen::Matrix<double, N, 1> v;
  for (;;) {
    for (int i = 0; i < N; ++i) v[i] = gaussian(rng);
    if (v.norm() > 1e-6) break;
  }
  return uniform(rng, 0.0, max_norm) * v.normalized();
}

// A random n×n orthogonal matrix: modified Gram-Schmidt on Gaussian columns (re-drawn in
// the vanishingly rare case of a nearly dependent column).
inline Eigen::MatrixXd randomOrthogonal(std::mt19937& rng, int n) {
  Eigen::MatrixXd Q(n, n);
  for (int c = 0; c < n; ++c) {
    for (;;) {
      Eigen::VectorXd v(n);
      for (int r = 0; r < n; ++r) v[r] = gaussian(rng);
      for (int j = 0; j < c; ++j) v -= Q.col(j).dot(v) * Q.col(j);
      for (int j = 0; j < c; ++j) v -= Q.col(j).dot(v) * Q.col(j);  // twice is enough
      const double norm = v.norm();
      if (norm > 1e-3) {
        Q.col(c) = v / norm;
        break;
      }
    }
  }
  return Q;
}

// Symmetric positive definite n×n: Q·diag(λ)·Qᵀ with Q a random orthogonal matrix and the
// eigenvalues λ log-uniform in [min_eigenvalue, max_eigenvalue]. Exactly symmetric.
inline Eigen::MatrixXd randomSpd(std::mt19937& rng, int n, double min_eigenvalue = 0.5,
                                 double max_eigenvalue = 2.0) {
  const Eigen::MatrixXd Q = randomOrthogonal(rng, n);
  Eigen::VectorXd lambda(n);
  for (int i = 0; i < n; ++i) lambda[i] = logUniform(rng, min_eigenvalue, max_eigenvalue);
  const Eigen::MatrixXd S = Q * lambda.asDiagonal() * Q.transpose();
  return 0.5 * (S + S.transpose());
}

}  // namespace canopy::test
