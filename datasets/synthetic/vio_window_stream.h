// A synthetic stream of keyframes shaped like fixed-lag VIO, for the smoother's tests and
// benchmark without cameras or IMUs: states X(k) (Pose3 T_w_b), V(k) (v_w), B(k) (ImuBias)
// on a smooth 3D trajectory, one 15-dim StateBetweenFactor between consecutive states, and
// a set of MultiPoseFactors (each on 2–10 recent poses, like smart factors) that is kept at
// a fixed size: a factor whose oldest pose is about to leave the window is removed in the
// same update and replaced by one on recent poses.
//
// Factors (right perturbation T ⊞ δ = T·Exp(δ), δ = (ω, ρ)):
//   StateBetweenFactor: r = [Log(Z⁻¹·T_i⁻¹·T_j); v_j - v_i - Δv; b_j - b_i]   (15)
//   MultiPoseFactor:    r_m = R_0ᵀ(t_m - t_0) - z_m for every pose m ≥ 1    (3 per pose)
#pragma once

#include <cstdint>
#include <deque>
#include <random>
#include <vector>

#include "core/graph/factor.h"
#include "core/graph/factor_graph.h"
#include "core/graph/fixed_size_factor.h"
#include "core/manifold/imu_bias.h"
#include "core/manifold/pose3.h"
#include "core/smoother/fixed_lag_smoother.h"

namespace canopy {

class StateBetweenFactor : public FixedSizeFactor<StateBetweenFactor, 15, Pose3, Eigen::Vector3d,
                                                  ImuBias, Pose3, Eigen::Vector3d, ImuBias> {
 public:
  using Jp = Jacobian<Pose3>;
  using Jv = Jacobian<Eigen::Vector3d>;
  using Jb = Jacobian<ImuBias>;
  // Keys X_i, V_i, B_i, X_j, V_j, B_j; measured relative pose and velocity change.
  StateBetweenFactor(const std::array<Key, 6>& keys, const Pose3& T_i_j, const Eigen::Vector3d& dv,
                     NoiseModel noise);
  bool evaluate(const Pose3& T_w_i, const Eigen::Vector3d& v_i, const ImuBias& b_i,
                const Pose3& T_w_j, const Eigen::Vector3d& v_j, const ImuBias& b_j, Residual* r,
                Jp* d_T_i, Jv* d_v_i, Jb* d_b_i, Jp* d_T_j, Jv* d_v_j, Jb* d_b_j) const;

 private:
  Pose3 T_i_j_;
  Eigen::Vector3d dv_;
};

class MultiPoseFactor : public NonlinearFactor {
 public:
  // poses[0] is the reference; measured[m - 1] is pose m's position in its frame.
  MultiPoseFactor(const std::vector<Key>& poses, const std::vector<Eigen::Vector3d>& measured,
                  double sigma);
  Status error(const Values& values, double* error) const override;
  Status linearize(const Values& values, JacobianFactor* out) const override;

 private:
  Status residual(const Values& values, Eigen::VectorXd* r, JacobianFactor* jac) const;
  std::vector<Eigen::Vector3d> measured_;
  double inv_sigma_;
};

struct VioWindowStreamOptions {
  int lag_keyframes = 25;  // keyframes kept in the window
  int multi_pose_factors = 100;
  int min_span = 2;  // poses per multi-pose factor
  int max_span = 10;
  std::int64_t keyframe_period_ns = 100'000'000;  // 10 Hz
  double sigma_rotation = 0.002;                  // rad, StateBetween rotation
  double sigma_translation = 0.01;                // m
  double sigma_velocity = 0.02;                   // m/s
  double sigma_bias = 1e-3;
  double sigma_multi = 0.02;  // m, multi-pose measurements
  double init_noise = 0.01;   // perturbation of the initial values of a new state
  std::uint32_t seed = 7;
};

// One keyframe's input to FixedLagSmoother::update.
struct VioWindowStep {
  FactorGraph factors;
  Values values;
  KeyTimestamps timestamps;
  std::vector<FactorSlot> remove;
};

class VioWindowStream {
 public:
  explicit VioWindowStream(const VioWindowStreamOptions& options);

  // The smoother lag that keeps options.lag_keyframes keyframes.
  std::int64_t lagNs() const;
  // The next keyframe. Call acknowledge() with the update's new_factor_slots before next().
  VioWindowStep next();
  void acknowledge(const std::vector<FactorSlot>& new_factor_slots);

  int keyframe() const { return k_; }  // of the last step
  // The true pose of keyframe k; only the last max(lag, max_span) + 1 keyframes are kept,
  // so that memory stays bounded however long the stream runs.
  const Pose3& truePose(int k) const { return truth_.at(static_cast<std::size_t>(k - base_)); }

 private:
  struct Live {
    int oldest;
    FactorSlot slot;
  };
  void extendTruth(int k);
  Pose3 trueAt(double t) const;
  std::unique_ptr<MultiPoseFactor> makeMultiPose(int first, int span);

  VioWindowStreamOptions options_;
  std::mt19937 rng_;
  int k_ = -1;
  std::deque<Pose3> truth_;  // keyframes base_, base_ + 1, ...
  std::deque<Eigen::Vector3d> truth_v_;
  int base_ = 0;
  std::vector<Live> live_;
  std::vector<int> pending_oldest_;  // oldest pose of each multi-pose factor in the last step
  std::vector<int> pending_index_;   // its index in the last step's factors
};

}  // namespace canopy
